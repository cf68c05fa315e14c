# 3D Gresho-Chan vortex (SWIFT's GreshoVortex_3D): the 2D vortex (v_phi
# peak 1 at r = 0.2, Mach 0.33, held by its pressure gradient), uniform along z, in a periodic unit
# cube of rho = 1 gas, on a 32^3 glass (SWIFT: glassCube_64; relaxed by this code on first use and
# cached, see sphcore/problems/glass.py). Nothing should change; sph plot shows v_phi(r) over the exact one.
Scheme:
  name: traditional

InternalUnitSystem:
  UnitMass_in_cgs:     1
  UnitLength_in_cgs:   1
  UnitVelocity_in_cgs: 1
  UnitCurrent_in_cgs:  1
  UnitTemp_in_cgs:     1

TimeIntegration:
  time_begin: 0.
  time_end:   1.
  dt_min:     1e-7
  dt_max:     1e-2

Snapshots:
  basename:   gresho
  time_first: 0.
  delta_time: 0.1

Statistics:
  delta_time: 1e-2

SPH:
  resolution_eta: 1.2348
  CFL_condition:  0.1
  kernel:         quartic_spline

InitialConditions:
  generator:  gresho_chan
  dimension:  3
  resolution: 32
  layout:     glass

# the run's output folder (SWIFT writes into the current folder)
Output:
  folder: output/gresho_3d

# 2D Gresho-Chan vortex: a steady, subsonic vortex (v_phi peak 1 at
# r = 0.2, Mach 0.33) in a periodic unit box of rho = 1 gas, held by its pressure gradient. Nothing
# should change; viscosity triggered by the shear decays the peak. Lattice ICs (SWIFT uses a glass).
# Run: sph run configs/gresho_2d.yml   (sph plot on the last snapshot shows v_phi(r) over the exact one)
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
  dimension:  2
  resolution: 64

# the run's output folder (SWIFT writes into the current folder)
Output:
  folder: output/gresho_2d

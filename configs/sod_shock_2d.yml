# 2D Sod shock tube: SWIFT's 2 x 0.5 box, square lattices with rho_R = 9/64.
# Run: sph run configs/sod_shock_2d.yml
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
  time_end:   0.2
  dt_min:     1e-7
  dt_max:     1e-2

Snapshots:
  basename:   sodShock
  time_first: 0.
  delta_time: 0.2

Statistics:
  delta_time: 1e-2

SPH:
  resolution_eta: 1.2348
  CFL_condition:  0.1
  kernel:         quartic_spline

InitialConditions:
  generator:  sod_shock
  dimension:  2
  resolution: 64

# the run's output folder (SWIFT writes into the current folder)
Output:
  folder: output/sod_shock_2d

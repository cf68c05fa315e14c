# 2D square test (Saitoh & Makino 2013, SWIFT SquareTest_2D): a dense
# square (rho 4) in pressure equilibrium (P 2.5) with its surroundings (rho 1), all at rest. Nothing
# should happen; spurious surface tension rounds the corners. Compare: sph run configs/square_test_2d.yml
# --scheme anarchy-pe (holds the corners) and --scheme traditional (rounds them).
Scheme:
  name: anarchy-pe

InternalUnitSystem:
  UnitMass_in_cgs:     1
  UnitLength_in_cgs:   1
  UnitVelocity_in_cgs: 1
  UnitCurrent_in_cgs:  1
  UnitTemp_in_cgs:     1

TimeIntegration:
  time_begin: 0.
  time_end:   4.
  dt_min:     1e-7
  dt_max:     1e-2

Snapshots:
  basename:   square
  time_first: 0.
  delta_time: 0.1

Statistics:
  delta_time: 1e-2

SPH:
  resolution_eta: 1.2348
  CFL_condition:  0.1
  kernel:         quartic_spline

InitialConditions:
  generator:  square_test
  dimension:  2
  resolution: 64
  masses:     equal

# the run's output folder (SWIFT writes into the current folder)
Output:
  folder: output/square_test_2d

# Cooling under multiple time-steps (variant "single"): a
# periodic unit box at rest (BCC 2 x 16^3, rho 1, u 1) whose central particle starts at u = 100;
# constant-rate cooling (Lambda_u = 9.9e4 above the floor u = 1) brings it back to the floor within
# about one of its own steps (~1e-3) while its neighbours sit on ~10x longer steps. Density-based
# schemes (SPHENIX, traditional) must agree with a global-step run (--set
# TimeIntegration:global_timestep=1); ANARCHY-PE's smoothed pressure of inactive neighbours keeps the
# hot energy (the failure the test shows). InitialConditions:variant=many heats 1 per cent (82
# particles); variant=static is part 1's set-up (u 10 / 1000; no cooling scene needed).
# The floor: minimal_temperature is u = 1 in K (cgs units, neutral mu 1.2285 for X = 0.752), given
# 1e-12 high so that the background (u = 1, raised to the floor at start-up) never counts as cooling.
Scheme:
  name: sphenix

InternalUnitSystem:
  UnitMass_in_cgs:     1
  UnitLength_in_cgs:   1
  UnitVelocity_in_cgs: 1
  UnitCurrent_in_cgs:  1
  UnitTemp_in_cgs:     1

TimeIntegration:
  time_begin:        0.
  time_end:          0.1
  dt_min:            1e-9
  dt_max:            1e-2
  time_step_limiter: 1

Snapshots:
  basename:   cooling_multidt
  time_first: 0.
  delta_time: 0.01

Statistics:
  delta_time: 1e-3

SPH:
  resolution_eta: 1.2348
  CFL_condition:  0.1
  kernel:         quartic_spline

Cooling:
  model:               constant
  cooling_rate:        9.9e4
  minimal_temperature: 9.9219912319e-09    # u = 1 + 1e-12
  timestep_factor:     0.1

InitialConditions:
  generator:  cooling_multidt
  dimension:  3
  variant:    single
  resolution: 32
  seed:       42

# the run's output folder (SWIFT writes into the current folder)
Output:
  folder: output/cooling_multidt_3d

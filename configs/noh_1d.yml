# 1D Noh implosion (SWIFT's Noh_1D): 1001 particles of cold gas (rho 1, P 1e-6)
# on the cell centres of a periodic [0, 2] line, moving at v = +1 (x < 1) and -1 (x > 1); two shocks
# move out from x = 1 at t/3 with rho = 4, P = 4/3 between them. Exact solution: sph plot SNAPSHOT
Scheme:
  name: sphenix

InternalUnitSystem:
  UnitMass_in_cgs:     1
  UnitLength_in_cgs:   1
  UnitVelocity_in_cgs: 1
  UnitCurrent_in_cgs:  1
  UnitTemp_in_cgs:     1

TimeIntegration:
  time_begin: 0.
  time_end:   0.6
  dt_min:     1e-7
  dt_max:     1e-2

Snapshots:
  basename:   noh
  time_first: 0.
  delta_time: 0.05

Statistics:
  delta_time: 1e-2

SPH:
  resolution_eta: 1.2348
  CFL_condition:  0.1
  kernel:         quartic_spline

InitialConditions:
  generator:  noh
  dimension:  1
  resolution: 1001
  layout:     cubic

# the run's output folder (SWIFT writes into the current folder)
Output:
  folder: output/noh_1d

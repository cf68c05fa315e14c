# 1D Sedov-Taylor blast wave (SWIFT's SedovBlast_1D): E0 = 1 (per unit
# area, both sides) in the 3 particles nearest the centre of a periodic [0, 1] line of 1001 particles
# of cold gas (rho 1, P 1e-6). Shock at r_s = 0.1607 by t = 0.05. Exact similarity solution: sph plot.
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
  time_end:   0.05
  dt_min:     1e-9
  dt_max:     1e-2

Snapshots:
  basename:   sedov
  time_first: 0.
  delta_time: 0.01

Statistics:
  delta_time: 1e-3

SPH:
  resolution_eta: 1.2348
  CFL_condition:  0.1
  kernel:         quartic_spline

InitialConditions:
  generator:  sedov_blast
  dimension:  1
  resolution: 1001
  layout:     cubic

# the run's output folder (SWIFT writes into the current folder)
Output:
  folder: output/sedov_1d

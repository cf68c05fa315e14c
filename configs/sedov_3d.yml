# 3D Sedov-Taylor blast wave: E0 = 1 in the 15 particles nearest the
# centre of a periodic unit box of cold gas (rho 1, P 1e-6). Exact similarity solution: sph plot.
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
  dimension:  3
  resolution: 32
  layout:     bcc

# the run's output folder (SWIFT writes into the current folder)
Output:
  folder: output/sedov_3d

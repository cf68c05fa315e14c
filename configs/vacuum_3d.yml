# 3D expansion into vacuum: a slab of gas (rho 1, P 1, at rest, |x - 1| < 0.25) between empty
# regions of a periodic [0, 2] box; each edge is a rarefaction against vacuum whose front moves
# out at 2 c0/(gamma - 1) = 3.87. As SWIFT's Vacuum_3D example (t = 0.1), with a glass.
# Run: sph run configs/vacuum_3d.yml --scheme sphenix; exact solution and metrics: sph plot SNAPSHOT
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
  time_end:   0.1
  dt_min:     1e-9
  dt_max:     1e-2

Snapshots:
  basename:   vacuum
  time_first: 0.
  delta_time: 0.05

Statistics:
  delta_time: 1e-3

SPH:
  resolution_eta: 1.2348
  CFL_condition:  0.1
  kernel:         quartic_spline

InitialConditions:
  generator:  vacuum
  dimension:  3
  resolution: 64
  layout:     glass

# SPHENIX: 3D Sod shock tube: SWIFT's SodShock_3D set-up on BCC lattices.
# Run: sph run configs/sod_shock_3d_sphenix.yml   (--set InitialConditions:resolution=64 for ~1.5e5 particles)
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
  kernel:         quintic_spline   # SWIFT's SPHENIX builds use the quintic spline

InitialConditions:
  generator:  sod_shock
  dimension:  3
  resolution: 32
  layout:     bcc

# the run's output folder (SWIFT writes into the current folder)
Output:
  folder: output/sod_shock_3d_sphenix

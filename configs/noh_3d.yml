# 3D Noh implosion: cold gas (rho 1, P 1e-6) falling at |v| = 1 onto the
# centre of a periodic [0, 2]^3 box; an infinitely strong shock moves out at r_sh = t/3 with
# rho = 64, P = 64/3 behind it. SWIFT's Noh_3D uses a 64^3 glass; here a BCC lattice of 2 x 32^3
# (65536 particles; resolution 128 gives 2 x 64^3). Run: sph run configs/noh_3d.yml --scheme sphenix
# Exact solution and metrics: sph plot SNAPSHOT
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
  dimension:  3
  resolution: 64
  layout:     bcc

# the run's output folder (SWIFT writes into the current folder)
Output:
  folder: output/noh_3d

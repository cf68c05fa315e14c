# 2D Noh implosion: cold gas (rho 1, P 1e-6) falling at |v| = 1 onto the
# centre of a periodic [0, 2]^2 box; an infinitely strong shock moves out at r_sh = t/3 with
# rho = 16, P = 16/3 behind it. SWIFT's Noh_2D uses a 128^2 glass; here a 128^2 square lattice.
# Run: sph run configs/noh_2d.yml --scheme sphenix; exact solution and metrics: sph plot SNAPSHOT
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
  dimension:  2
  resolution: 128
  layout:     cubic

# the run's output folder (SWIFT writes into the current folder)
Output:
  folder: output/noh_2d

# Interacting blast waves (Woodward & Colella 1984), 1D: gas at rest (rho 1, gamma 1.4) between
# reflecting walls at x = 0 and 1, P = 1000 / 0.01 / 100 left of 0.1 / between / right of 0.9. The
# walls are mirror planes of a periodic [0, 2] box holding the gas and its mirror image.
# Run: sph run configs/interacting_blast_waves_1d.yml --scheme sphenix; reference and metrics: sph plot SNAPSHOT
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
  time_end:   0.038
  dt_min:     1e-10
  dt_max:     1e-3

Snapshots:
  basename:   interactingBlastWaves
  time_first: 0.
  delta_time: 0.038

Statistics:
  delta_time: 1e-3

SPH:
  resolution_eta: 1.2348
  CFL_condition:  0.1
  kernel:         quartic_spline
  adiabatic_index: 1.4

InitialConditions:
  generator:  interacting_blast_waves
  dimension:  1
  resolution: 800

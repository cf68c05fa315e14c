# ANARCHY-PE with the EAGLE-like preset (alpha_V,min 0.1, viscosity length 0.1, Wendland C2, 58 neighbours, mass-weighted count): 3D Sod shock tube: SWIFT's SodShock_3D set-up on BCC lattices.
# Run: sph run configs/sod_shock_3d_anarchy_eagle.yml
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
  resolution_eta: 1.2400
  CFL_condition:  0.1
  kernel:         wendland_c2
  use_mass_weighted_num_ngb: 1
  viscosity_alpha_min: 0.1
  viscosity_length: 0.1

InitialConditions:
  generator:  sod_shock
  dimension:  3
  resolution: 32
  layout:     bcc

# the run's output folder (SWIFT writes into the current folder)
Output:
  folder: output/sod_shock_3d_anarchy_eagle

# 3D blob (cloud-crushing) test (SWIFT's BlobTest_3D lattices): a cloud of
# radius 0.1, 9.6 times denser than the wind, at rest in pressure equilibrium in a v_x = 1, Mach 2.7
# wind; periodic 4 x 1 x 1 box. Smoke size by default (resolution 32: ~33k particles, only ~330 in
# the cloud); resolution 64 (~264k) is the meaningful run, tens of minutes. Runs to 8 cloud-crushing
# times (t_cc = 0.31); SWIFT's blob.yml runs to t = 10. sph plot SNAPSHOT gives the surviving fraction.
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
  time_end:   2.5
  dt_min:     1e-7
  dt_max:     1e-2

Snapshots:
  basename:   blob
  time_first: 0.
  delta_time: 0.1

Statistics:
  delta_time: 1e-2

SPH:
  resolution_eta: 1.2348
  CFL_condition:  0.1
  kernel:         quartic_spline

InitialConditions:
  generator:        blob_test
  dimension:        3
  resolution:       32
  density_contrast: 10.0
  mach:             2.7
  pressure:         equilibrium
  mach_definition:  adiabatic

# the run's output folder (SWIFT writes into the current folder)
Output:
  folder: output/blob_test_3d

# 3D Kelvin-Helmholtz growth-rate test (SWIFT's
# KelvinHelmholtzGrowthRate_3D, which uses a 64^3 glass): the 2D shear ramps and v_y seed, uniform
# along z, in a periodic unit cube; here a BCC lattice of 2 x 16^3 particles (resolution 32) so that
# the run to t = 4 stays in minutes (--set InitialConditions:layout=glass --set
# InitialConditions:resolution=64 for SWIFT's set-up). E_y = sum m v_y^2/2 grows as exp(6.35 t).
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
  time_end:   4.0
  dt_min:     1e-6
  dt_max:     1e-2

Snapshots:
  basename:   kelvinHelmholtzGrowthRate
  time_first: 0.
  delta_time: 0.04

Statistics:
  delta_time: 1e-2

SPH:
  resolution_eta: 1.2348
  CFL_condition:  0.1
  kernel:         quartic_spline

InitialConditions:
  generator:      kelvin_helmholtz
  dimension:      3
  resolution:     32
  layout:         bcc
  seed_amplitude: 5e-4

# the run's output folder (SWIFT writes into the current folder)
Output:
  folder: output/kelvin_helmholtz_3d

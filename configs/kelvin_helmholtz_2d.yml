# 2D Kelvin-Helmholtz growth-rate test (SWIFT's
# KelvinHelmholtzGrowthRate_2D on its regular 128^2 grid): uniform rho = 1, P = 2.5, two linear shear
# ramps of half-width 0.0317 between v_x = -0.5 and +0.5, seed v_y = 5e-4 sin(4 pi x) near the layers.
# Linear theory: E_y = sum m v_y^2/2 grows as exp(2 sigma t), sigma = 3.17. Snapshots every 0.04 as
# SWIFT; sphcore.problems.kelvin_helmholtz.growth_rate fits the series. sph plot SNAPSHOT shows v_x, v_y.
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
  dimension:      2
  resolution:     128
  layout:         cubic
  seed_amplitude: 5e-4

# the run's output folder (SWIFT writes into the current folder)
Output:
  folder: output/kelvin_helmholtz_2d

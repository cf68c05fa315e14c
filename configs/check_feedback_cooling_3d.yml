# `sph check` feedback event next to a cooling region: the FeedbackEvent_3D medium (0.1 m_H cm^-3,
# 1e6 M_sun particles) at 100 K, the cooling floor, except a slab beside the heated central particle
# that starts at 10^4 K and cools (Lambda/n_H^2 = 1e-22 erg cm^3/s, SWIFT's LambdaCooling value, so
# in ~0.03 Myr) on short steps, while the particle heated to 10^7.5 K sends its blast into it.
# drivers/check.py builds the temperatures from the feedback_event generator's particles. mu = 0.5
# everywhere (H_mass_fraction 1, ionisation temperature below every gas temperature); the SPH floor
# (10 K) is below the cooling floor.
Scheme:
  name: sphenix

InternalUnitSystem:
  UnitMass_in_cgs:     1.98841586e43
  UnitLength_in_cgs:   3.08567758e24
  UnitVelocity_in_cgs: 1e5
  UnitCurrent_in_cgs:  1
  UnitTemp_in_cgs:     1

TimeIntegration:
  time_begin: 0.
  time_end:   1e-4
  dt_min:     1e-13
  dt_max:     1e-6

Snapshots:
  basename:   feedback_cooling
  time_first: 0.
  delta_time: 1e-4

Statistics:
  delta_time: 1e-6

SPH:
  resolution_eta:           1.2348
  CFL_condition:            0.1
  kernel:                   quartic_spline
  H_mass_fraction:          1.0
  H_ionization_temperature: 1.
  minimal_temperature:      10.

Cooling:
  model:               lambda
  lambda_cgs:          1e-22
  minimal_temperature: 100.
  timestep_factor:     1.0

Feedback:
  delta_T:      31622676.6          # 10^7.5 K - 100 K: the heated particle ends at 10^7.5 K
  time_first:   0.
  particle_ids: "1"                 # the generator puts particle 1 at the box centre

InitialConditions:
  generator:   feedback_event
  dimension:   3
  resolution:  32
  heat_in_ics: false

# the run's output folder (SWIFT writes into the current folder)
Output:
  folder: output/check_feedback_cooling_3d

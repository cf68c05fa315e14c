# `sph check` feedback events without cooling: SWIFT's FeedbackEvent_3D set-up (a 0.1 m_H cm^-3
# medium of 1e6 M_sun particles, the central particle heated to 10^7.5 K) with the background
# temperature chosen by the driver (10^2 - 10^4 K; drivers/check.py rewrites u of the
# feedback_event generator's particles). H_mass_fraction 1 with an ionisation temperature below
# every gas temperature makes mu = 0.5 everywhere (the generator's T <-> u conversion); the SPH floor
# (10 K) sits below all the gas so that it never acts. The driver sets delta_T, the times and
# the number of events with --set overrides.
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
  basename:   feedback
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

Feedback:
  delta_T:      31619589.1          # 10^7.5 K - 3187.5 K (the driver sets it for its background)
  time_first:   0.
  particle_ids: "1"                 # the generator puts particle 1 at the box centre

InitialConditions:
  generator:   feedback_event
  dimension:   3
  resolution:  32
  heat_in_ics: false

# the run's output folder (SWIFT writes into the current folder)
Output:
  folder: output/check_feedback_3d

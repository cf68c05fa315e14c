# 3D feedback event (SWIFT's examples/Cooling/FeedbackEvent_3D): a
# uniform 0.1 m_H cm^-3 medium at 3187.5 K of 1e6 M_sun particles (BCC lattice, 2 x 16^3, box 14.9 kpc)
# whose central particle (id 1) the Feedback section heats to 10^7.5 K at t = 0: 1.557e55 erg. Lambda
# cooling (Lambda/n_H^2 = 1e-22 erg cm^3/s) above the 3187.5 K floor, as SWIFT's LambdaCooling run.
# Internal units are SWIFT's (1e10 M_sun, Mpc, km/s; time unit 977.8 Gyr): t_end 1e-4 = 97.8 Myr.
# H_mass_fraction 1 and an ionisation temperature below 3187.5 K make mu = 0.5 everywhere (the spec's
# T <-> u conversion, so the cooling floor is exactly the background u); n_H = 0.1 cm^-3.
# Conduction-limiter study: --set SPH:diffusion_alpha_max=0 (no conduction, the reference) and
# --set SPH:diffusion_limiter=0 and --set SPH:diffusion_pair_weight=mean (SPHENIX's ablation switches;
# both: the original conduction). Energy budget: statistics.txt (E_rad, E_inj, E_floor).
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
  dt_min:     1e-12
  dt_max:     1e-5

Snapshots:
  basename:   feedback
  time_first: 0.
  delta_time: 1e-5

Statistics:
  delta_time: 1e-6

SPH:
  resolution_eta:           1.2348
  CFL_condition:            0.1
  kernel:                   quartic_spline
  H_mass_fraction:          1.0
  H_ionization_temperature: 1000.
  minimal_temperature:      100.

Cooling:
  model:               lambda
  lambda_cgs:          1e-22
  minimal_temperature: 3187.5
  timestep_factor:     1.0          # SWIFT LambdaCooling cooling_tstep_mult of this example

Feedback:
  delta_T:      31619589.1          # 10^7.5 K - 3187.5 K: the heated particle ends at 10^7.5 K
  time_first:   0.
  particle_ids: "1"                 # the generator puts particle 1 at the box centre

InitialConditions:
  generator:   feedback_event
  dimension:   3
  resolution:  32
  heat_in_ics: false

# the run's output folder (SWIFT writes into the current folder)
Output:
  folder: output/feedback_event_3d

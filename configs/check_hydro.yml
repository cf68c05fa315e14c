# Stress cases of `sph check` whose initial conditions drivers/check.py builds (dense blob in a
# near-vacuum, expansion into a void with open boundaries, time-step hierarchy, colliding flows).
# Dimensionless units. The driver passes the particles to the run directly and sets the times with
# --set overrides, so this file is not runnable on its own: rerun a case with
#   sph check --cases NAME --schemes SCHEME --output-dir DIR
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
  time_end:   0.1
  dt_min:     1e-10
  dt_max:     1e-2

Snapshots:
  basename:   check
  time_first: 0.
  delta_time: 0.1

Statistics:
  delta_time: 1e-3

SPH:
  resolution_eta: 1.2348
  CFL_condition:  0.1
  kernel:         quartic_spline

InitialConditions:
  file_name: built_by_sph_check.hdf5   # placeholder: drivers/check.py builds the particles
  periodic:  1

# the run's output folder (SWIFT writes into the current folder)
Output:
  folder: output/check_hydro

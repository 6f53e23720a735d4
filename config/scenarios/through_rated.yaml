# A step of the wind through rated and back: 9 m/s, 14 m/s from 10 s, 9 m/s again from
# 70 s (config/scenarios/through_rated.csv, linear interpolation over 10 ms at each step),
# for the full-range laws (swtc_pi, qft_full, smc_full, qsmc_full; docs/controllers_full_range.md).
# 9 m/s is below the rated wind (10.75 m/s), 14 m/s above it: each law switches from its
# Region II law to its Region III law and back.
#
# Run from the repository root (the CSV path is relative to the working directory), with
# the corrected variant of the sub-laws:
#   vswt run --scenario config/scenarios/through_rated.yaml --controller smc_full \
#            --variant corrected
/**:
  ros__parameters:
    control_period: 0.01        # [s] lockstep and zero-order-hold period
    uncertainty: false          # friction (19) and d(t) in the plant
    region: 2                   # not read by the full-range laws (they switch themselves)

vswt:                           # read by the launcher only
  ros__parameters:
    controller: swtc_pi
    description: "Wind step through rated: 9 -> 14 m/s at 10 s -> 9 m/s at 70 s"
    wind_measurement: "true"           # quoted: a string, not the YAML boolean

clock:
  ros__parameters:
    horizon: 140.0              # [s]

wind:
  ros__parameters:
    profile: csv
    csv:
      file: config/scenarios/through_rated.csv

plant:
  ros__parameters:
    # Rotor at the rated speed with the generator turning with it (N_g omega_r), as in the
    # turbulent scenario; reports exclude the first 10 s all the same.
    initial_state: [1.26, 122.22, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    substeps: 4                 # RK4 steps per control period

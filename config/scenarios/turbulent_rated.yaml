# Turbulent wind around rated: IEC 61400-1 normal turbulence, class B, 11 m/s mean, seed 1,
# 300 s, for the full-range laws (swtc_pi, qft_full, smc_full, qsmc_full;
# docs/controllers_full_range.md). The mean is just above the rated wind (10.75 m/s) and
# the standard deviation is 1.9 m/s: the wind crosses rated all the time.
#
# Run:  vswt run --engine core --scenario config/scenarios/turbulent_rated.yaml \
#                --controller qsmc_full --variant corrected
/**:
  ros__parameters:
    control_period: 0.01        # [s] lockstep and zero-order-hold period
    uncertainty: false          # friction (19) and d(t) in the plant
    region: 3                   # the region the campaign gives the single-region laws at 11 m/s

vswt:                           # read by the launcher only
  ros__parameters:
    controller: swtc_pi
    description: "IEC NTM class B turbulence, 11 m/s mean, seed 1, 300 s"
    wind_measurement: "true"           # quoted: a string, not the YAML boolean

clock:
  ros__parameters:
    horizon: 300.0              # [s]

wind:
  ros__parameters:
    profile: turbulence
    turbulence:
      mean_speed: 11.0          # [m/s] V_hub
      turbulence_class: B       # I_ref = 0.14: sigma_1 = 0.14 (0.75 V_hub + 5.6)
      seed: 1
      duration: 600.0           # [s] generated record (sigma_1 is a 10-minute value)
      time_step: 0.01           # [s]
      hub_height: 90.0          # [m] as config/turbine.yaml

plant:
  ros__parameters:
    initial_state: [1.26, 122.22, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    substeps: 4                 # RK4 steps per control period

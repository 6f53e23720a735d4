# Turbulent wind: IEC 61400-1 normal turbulence model (Kaimal spectrum), class B
# (I_ref = 0.14), hub-height series seeded for reproducibility (docs/wind.md). This file is
# the base case of `vswt compare --set turbulent` (config/campaigns/turbulent.yaml), which
# overrides the mean speed, the seed and the region per run.
#
# Run:  vswt run --scenario config/scenarios/turbulent.yaml [--controller rosco]
/**:
  ros__parameters:
    control_period: 0.01        # [s] lockstep and zero-order-hold period
    uncertainty: false          # friction (19) and d(t) in the plant
    region: 3                   # region of the paper's laws; ROSCO covers both

vswt:                           # read by the launcher only
  ros__parameters:
    controller: rosco
    description: "IEC NTM class B turbulence, 14 m/s mean, seed 1"
    # true: the control side gets the true wind (an idealisation; the README's turbulent
    # table was made with it). `vswt run --wind-measurement anemometer | estimator` or
    # `vswt compare --wind-measurement ...` give it a measured wind.
    wind_measurement: "true"           # quoted: a string, not the YAML boolean

clock:
  ros__parameters:
    horizon: 600.0              # [s] a 10-minute record, the IEC averaging period

wind:
  ros__parameters:
    profile: turbulence
    turbulence:
      mean_speed: 14.0          # [m/s] V_hub
      turbulence_class: B       # I_ref = 0.14: sigma_1 = 0.14 (0.75 V_hub + 5.6)
      seed: 1
      duration: 600.0           # [s] generated record (sigma_1 is a 10-minute value)
      time_step: 0.01           # [s]
      hub_height: 90.0          # [m] as config/turbine.yaml

plant:
  ros__parameters:
    # Rotor at the rated speed with the generator turning with it (N_g omega_r), unlike the
    # paper's generator-at-rest start: no spin-up shock in the loads. Reports exclude the
    # first 10 s all the same.
    initial_state: [1.26, 122.22, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    substeps: 4                 # RK4 steps per control period

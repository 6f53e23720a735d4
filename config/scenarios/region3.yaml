# Region III (pitch control): the paper's wind 7 sin(0.1 t) + 18 m/s, reference the rated
# rotor speed 1.26 rad/s, generator torque demand held at the rated
# P_e,nom / omega_g,nom = 40680.17 N m, pitch theta_ref the control input.
#
# At 1.26 rad/s the rated torque is reachable within the 0-25 deg pitch range only for
# winds of 10.75-21.0 m/s; this wind spans 11-25 m/s and is above 21.0 m/s for 45 % of
# the first 100 s, where no pitch in range holds the rated speed (docs/model.md,
# docs/controllers_linear.md).
#
# Run:  vswt run --scenario config/scenarios/region3.yaml [--controller pi]
# Nodes: --ros-args --params-file config/turbine.yaml --params-file <this file>
/**:
  ros__parameters:
    control_period: 0.01        # [s] lockstep and zero-order-hold period
    uncertainty: false          # friction (19) and d(t) in the plant
    region: 3

vswt:                           # read by the launcher only
  ros__parameters:
    controller: pi
    description: "Region III pitch control, wind 7 sin(0.1 t) + 18 m/s"
    # The control side gets the true wind, as in the paper: an idealisation (no turbine
    # measures the free wind); anemometer | estimator give it a measured one.
    wind_measurement: "true"           # quoted: a string, not the YAML boolean

clock:
  ros__parameters:
    horizon: 100.0              # [s] simulated time (the paper does not state it)

wind:
  ros__parameters:
    profile: sinusoid
    sinusoid:
      mean: 18.0                # [m/s]
      amplitude: 7.0            # [m/s]
      frequency: 0.1            # [rad/s]
      phase: 0.0                # [rad]

plant:
  ros__parameters:
    # The paper's plant initial condition [1.26 0 0 0 0 0 0 0] (rotor at the rated speed,
    # generator at rest, pitch 0 deg): the shaft spins the generator up in the first
    # ~0.1 s (a start-up transient, reported separately from t > 10 s).
    initial_state: [1.26, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    substeps: 4                 # RK4 steps per control period

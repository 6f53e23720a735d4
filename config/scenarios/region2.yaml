# Region II (torque control): the paper's wind 4 sin(0.1 t) + 7 m/s, reference
# omega_r,opt = (9.5 / 63) v_w (eq. 24), pitch held at 0 deg.
#
# Run:  vswt run --scenario config/scenarios/region2.yaml [--controller swtc]
# Nodes: --ros-args --params-file config/turbine.yaml --params-file <this file>
/**:
  ros__parameters:
    control_period: 0.01        # [s] lockstep and zero-order-hold period
    uncertainty: false          # friction (19) and d(t) in the plant
    region: 2

vswt:                           # read by the launcher only
  ros__parameters:
    controller: swtc
    description: "Region II torque control, wind 4 sin(0.1 t) + 7 m/s"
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
      mean: 7.0                 # [m/s]
      amplitude: 4.0            # [m/s]
      frequency: 0.1            # [rad/s]
      phase: 0.0                # [rad]

plant:
  ros__parameters:
    # The paper's plant initial condition [1.26 0 0 0 0 0 0 0]: the generator starts at
    # rest while the rotor turns at 1.26 rad/s, so the shaft spins the generator up in the
    # first ~0.1 s (a start-up transient, reported separately from t > 10 s).
    initial_state: [1.26, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    substeps: 4                 # RK4 steps per control period

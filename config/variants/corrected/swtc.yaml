# SWTC of eq. (84), "corrected" variant (also the node's default).
swtc:
  ros__parameters:
    # K_opt omega_r^2 is the rotor-side aerodynamic torque at lambda_opt; the generator
    # torque T_g of eqs (9), (15) is generator-side, T_g = T_r / N_g in steady state.
    # Read literally, (84) asks 1.94e6 N m at 1.26 rad/s, 27 times the 7.13e4 N m limit:
    # the torque sits at the limit and the rotor is braked to a stop (literal RMS 1.0
    # rad/s without uncertainty). Dividing by N_g: RMS 0.33 rad/s (paper 0.3735).
    # Measured through the graph: docs/controllers_linear.md.
    torque_side: generator
    efficiency: 1.0                   # unchanged
    drivetrain_damping: 0.0           # unchanged

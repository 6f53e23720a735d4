# SWTC of eq. (84), "literal" variant: T_g,ref = (K_opt omega_r^2 - D_t omega_r) / eta_g
# exactly as printed, i.e. the rotor-side torque K_opt omega_r^2 demanded of the
# generator (no division by the gear ratio N_g).
swtc:
  ros__parameters:
    torque_side: rotor                # (84) as printed
    efficiency: 1.0                   # eta_g: lossless transmission (eq. 16)
    drivetrain_damping: 0.0           # D_t of (84): no drive-train loss in the model

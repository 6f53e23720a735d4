# QFT comparators of eqs (86a)/(86b), "literal" variant: the printed transfer functions,
# filtering the error with the paper's printed convention e = omega_r - omega_ref
# (eqs 59, 85, Figs 21-22). These are also the node's defaults
# (QftParameters, vswt_controller/qft.py); they are restated here so that the variant is explicit.
qft:
  ros__parameters:
    region2:                          # (86a): T_g,ref [N m] per rad/s
      numerator: [-9598.0, -4.804e+5, -250.2]
      denominator: [1.0, 1.468, 0.0]
    region3:                          # (86b): theta_ref per rad/s
      numerator: [-2.497e+5, -2.971e+6, -7855.0]
      denominator: [1.0, 1.118, 0.0]
    error: measured_minus_reference   # e = omega_r - omega_ref (the paper's convention)
    error_side: rotor                 # rotor-shaft speed
    pitch_units: deg                  # the paper's pitch unit
    discretization: zoh               # not in the paper; step-invariant at the control period
    anti_windup: clamp                # not in the paper; actuator limits apply to every law

# QFT comparators of eqs (86a)/(86b), "corrected" variant. Only the error sign differs
# from the literal variant; reason and effect in docs/controllers_linear.md.
qft:
  ros__parameters:
    region2:                          # (86a) unchanged
      numerator: [-9598.0, -4.804e+5, -250.2]
      denominator: [1.0, 1.468, 0.0]
    region3:                          # (86b) unchanged
      numerator: [-2.497e+5, -2.971e+6, -7855.0]
      denominator: [1.0, 1.118, 0.0]
    # Both filters have negative gains. With e = omega_r - omega_ref an overspeed lowers
    # the generator torque (86a) or the pitch (86b), both of which speed the rotor up:
    # positive feedback (literal RMS 6.3 rad/s in Region II, 3.2 rad/s in Region III).
    # With e = omega_ref - omega_r (u = G(s)(r - y), the loop-shaping convention) both
    # loops are negative feedback: RMS 0.106 (Region II) and 0.244 rad/s (Region III).
    error: reference_minus_measured
    error_side: rotor                 # unchanged (see the docs for the generator-side reading)
    pitch_units: deg                  # unchanged: (86b) saturates either way
    discretization: zoh               # unchanged
    anti_windup: clamp                # unchanged

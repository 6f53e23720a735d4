# PI comparator of eq. (85), "corrected" variant. Keys marked "unchanged" equal the
# literal variant; each other key is a correction, with its reason and measured effect
# (100 s, no uncertainty, in process and through the graph: docs/controllers_linear.md).
pi:
  ros__parameters:
    kp: -1.024                        # unchanged
    ki: -1.01                         # unchanged
    # Sign of e1. In eq. (3) more pitch means less aerodynamic torque over all of Region
    # III, so an overspeed needs more pitch. With e1 = omega_r - omega_rated and negative
    # gains an overspeed lowers the pitch demand: positive feedback, the pitch stays at 0
    # and the rotor runs away to 5.7 rad/s (literal RMS 3.24 rad/s). e1 = omega_rated -
    # omega_r with the printed gains is negative feedback.
    error: reference_minus_measured
    error_side: rotor                 # unchanged
    # Pitch unit of the gains. Read in degrees, K_p = 1.024 deg per rad/s gives a loop
    # crossover of 0.08 rad/s, slower than the 0.1 rad/s wind: the rotor overspeeds to
    # 3.4 rad/s (RMS 0.93 rad/s). Read in radians (58.7 deg per rad/s) the RMS is 0.25
    # rad/s, against the paper's 0.2618.
    output_units: rad
    anti_windup: clamp                # unchanged

# PI comparator of eq. (85), "literal" variant: the paper's printed values, and the
# paper's own conventions where it is silent. These are also the node's defaults
# (PiParameters, vswt_controller/pi.py); they are restated here so that the variant is explicit.
pi:
  ros__parameters:
    kp: -1.024                        # K_p as printed
    ki: -1.01                         # K_i as printed
    error: measured_minus_reference   # e1 = omega_r - omega_rated as printed with (85)
    error_side: rotor                 # rotor-shaft speed, as printed
    output_units: deg                 # the paper's pitch unit (0 < theta_ref <= 25 deg)
    anti_windup: clamp                # not in the paper; actuator limits apply to every law

# SMC of eq. (63), "corrected" variant, Region II. Every key not listed keeps the literal
# value (config/variants/literal/smc.yaml). Region III: smc_region3.yaml on top.
# Figures: in-process, 100 s, x0 = [1.26 0 ... 0], no uncertainty (docs/controllers_sliding.md).
smc:
  ros__parameters:
    # Reaching. S = e'' + 2 lambda e' + lambda^2 e starts at 350 rad/s^3 and falls at only
    # K_r = 15 rad/s^4 (dS/dt = -K_r sgn S): ~23 s to reach the surface (literal RMS over
    # 100 s 0.0236, t > 10 s 0.0061 rad/s). The proportional term dS/dt = -k S - K_r sgn S
    # reaches in ~1/k s with the printed lambda and K_r: RMS over 100 s 0.0073, t > 10 s
    # 4e-5 rad/s. k = 5 as for QSMC. The switching term itself, K_r / |a_bar| = 5.2e4 N m,
    # is left as it is: the chattering torque is the SMC behaviour the paper compares
    # QSMC against.
    reaching_gain: 5.0
    # The normal form with the wind's time derivatives (node default; literal: false).
    wind_rate_terms: true

# QSMC of eq. (68), "corrected" variant, Region III (pitch control), on top of qsmc.yaml.
# Figures: in-process, 100 s, x0 = [1.26 0 ... 0], no uncertainty (docs/controllers_sliding.md).
qsmc:
  ros__parameters:
    # Switching gain. The switching term moves theta_ref by T K_bar_r / |a_bar| per period;
    # a_bar = (dT_r/dtheta) omega_n^2 / J_r is only -0.002 .. -0.011 rad/s^4 per deg over
    # Region III, so the printed K_bar_r = 81 moves it by 70-400 deg per 10 ms step: the
    # pitch demand bangs between 0 and 25 deg (literal: at a limit 75 s of 100, RMS 0.333
    # rad/s). 0.1 moves it by at most 0.5 deg per step.
    switching_gain: 0.1
    # Surface gains. The pitch actuator (17) has omega_n = 0.88 rad/s; closed-loop poles at
    # -80/-75 ask for pitch accelerations no 0-25 deg demand can give, and the demand sits
    # at a limit whatever the error (lambda = lambda_bar = 8: at a limit 82 % of 100 s;
    # 4: 68 %, the 45 % of the run with wind above 21 m/s, where no pitch can hold the
    # rated speed, plus the recovery after it). RMS is the same for 1 .. 8 (0.191-0.199
    # rad/s, set by the wind above 21 m/s); with 4 the error is 3.6e-4 rad/s RMS over
    # 40-65 s, where the wind is below 21 m/s again and the overspeed has been recovered.
    lambda: 4.0
    lambda_bar: 4.0
    # Reaching: with K_bar_r = 0.1 the constant-rate reaching alone takes minutes; the
    # proportional term (as in Region II) makes it ~1/k s.
    reaching_gain: 4.0
    # With these small gains the wind's time derivatives (node default, on in qsmc.yaml)
    # matter: wind 12-18 m/s, RMS t > 10 s 1.3e-5 rad/s with them, 6.4e-4 without.
    # Result (100 s, paper's wind): RMS 0.191 rad/s, the physical floor of this wind (the
    # quasi-static floor is 0.209 rad/s; literal: 0.333 rad/s).

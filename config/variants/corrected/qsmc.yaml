# QSMC of eq. (68), "corrected" variant, Region II (torque control). Every key not listed
# keeps the literal value (config/variants/literal/qsmc.yaml = the node's defaults).
# Region III: qsmc_region3.yaml on top. Figures: in-process, 100 s, the paper's start
# x0 = [1.26 0 ... 0], no uncertainty (docs/controllers_sliding.md, command there).
qsmc:
  ros__parameters:
    # Reaching. With the printed gains S_bar = S' + lambda_bar S starts at 1.5e4 rad/s^4
    # (S_bar ~ lambda_bar lambda^2 e = 1.25e5 e for an error e = 0.2 rad/s) and, with
    # dS_bar/dt = -K_bar_r sgn(S_bar) = -15 rad/s^5, needs |S_bar(0)| / K_bar_r ~ 1000 s
    # to reach the surface: the error shrinks by only 1.2e-4 rad/s per second and is still
    # 0.094 rad/s at 30 s (literal RMS t > 10 s: 0.09 rad/s). A proportional reaching term
    # dS_bar/dt = -k S_bar - K_bar_r sgn(S_bar) reaches in ~1/k s and keeps the printed
    # lambda, lambda_bar and K_bar_r: converged within 1.4 s, RMS 0.0071 rad/s over 100 s
    # (t > 10 s: 3e-6 rad/s), set by the torque-limited start. k = 5: mean |dT_g,ref| per
    # step 2.8e3 N m; k = 1: RMS 0.0089, 1.9e3 N m; k = 20: 0.0067, 9.1e3 N m; k = 50: the
    # demand chatters between the limits (7.4e4 N m per step).
    reaching_gain: 5.0
    # The normal form with the wind's time derivatives (the node default; the literal
    # variant holds the wind constant as eq. (53) does). No measurable effect here (RMS
    # t > 10 s 3e-6 vs 2e-5 rad/s); see qsmc_region3.yaml for where it matters.
    wind_rate_terms: true

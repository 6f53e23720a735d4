# SMC of eq. (63), "corrected" variant, Region III, on top of smc.yaml.
# Figures: in-process, 100 s, x0 = [1.26 0 ... 0], no uncertainty (docs/controllers_sliding.md).
smc:
  ros__parameters:
    # Switching gain. The switching term moves theta_ref by K_r / |a_bar| (|a_bar| = 0.002
    # .. 0.011 rad/s^4 per deg): 81 gives 7e3-4e4 deg, the demand bangs between 0 and 25
    # deg. 0.01 gives 1-5 deg per sgn flip (mean 1.6 deg per step) around the equivalent
    # control.
    switching_gain: 0.01
    # Surface gain: as for QSMC, poles at -80 ask for far more than the pitch actuator
    # (omega_n = 0.88 rad/s) can give; with 4 the demand is off its limits wherever the
    # rated speed can be held (at a limit 70 % of 100 s, 45 % being wind above 21 m/s).
    lambda: 4.0
    # Reaching as in Region II (dS/dt = -k S - K_r sgn S).
    reaching_gain: 4.0
    # Result (100 s, paper's wind): RMS 0.193 rad/s, the physical floor of this wind
    # (literal: 0.208 rad/s); wind 12-18 m/s: RMS t > 10 s 7.6e-6 rad/s.

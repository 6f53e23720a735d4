# SMC of eq. (63), "literal" variant, Region III: the QSMC's printed Region III lambda
# and switching gain (the paper prints none for SMC), on top of smc.yaml.
smc:
  ros__parameters:
    lambda: 80.0                  # lambda of S, eq. (59)
    switching_gain: 81.0          # K_r [rad/s^4]

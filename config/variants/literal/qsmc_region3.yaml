# QSMC of eq. (68), "literal" variant, Region III (pitch control): the paper's printed
# Region III gains, on top of qsmc.yaml.
qsmc:
  ros__parameters:
    lambda: 80.0                  # lambda of S, eq. (59)
    lambda_bar: 75.0              # lambda_bar of S_bar, eq. (65)
    switching_gain: 81.0          # K_bar_r [rad/s^5]

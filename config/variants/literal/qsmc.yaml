# QSMC of eq. (68), "literal" variant, Region II (torque control): the paper's printed
# design parameters ("Robust observer based adaptive controller" in its simulation
# section), which are also the node's defaults (QsmcParameters, vswt_controller/qsmc.py), restated
# so that the variant is explicit, and the normal form as the paper derives it (wind held
# constant). Region III: qsmc_region3.yaml on top. Choices the paper does not make are
# the node's defaults (docs/controllers_sliding.md).
qsmc:
  ros__parameters:
    lambda: 50.0                  # lambda of S, eq. (59)
    lambda_bar: 50.0              # lambda_bar of S_bar, eq. (65)
    switching_gain: 15.0          # K_bar_r [rad/s^5]
    reaching_gain: 0.0            # none in the paper: S_bar reaches 0 at the rate K_bar_r only
    wind_rate_terms: false        # normal form (53) as derived: Lie derivatives with v_w held
    rbfnn:
      eta_a: 0.001                # eta_1 of eq. (72)
      eta_b: 0.001                # eta_2
      eta_c: 0.001                # eta_3
      rho: 0.1                    # rho of eq. (72)
      neurons_a: 5                # RBFNN-1: inputs x1, x1_hat, x5_hat, x6_hat, v_w
      neurons_b: 10               # RBFNN-2: x1, x1_hat..x8_hat, v_w
      neurons_c: 11               # RBFNN-3: x1, x1_hat..x8_hat, v_w, u_c
      initial_weights: [0.1, 0.2] # "selected randomly 0.1 or 0.2"

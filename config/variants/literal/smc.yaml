# SMC of eq. (63), "literal" variant, Region II. The paper prints no SMC parameters; the
# literal reading takes the QSMC's lambda and switching gain of the region (these are
# also the node's defaults) and the normal form as the paper derives it (wind held
# constant). Region III: smc_region3.yaml on top.
smc:
  ros__parameters:
    lambda: 50.0                  # lambda of S, eq. (59) (QSMC's Region II value)
    switching_gain: 15.0          # K_r [rad/s^4] (QSMC's K_bar_r of Region II)
    reaching_gain: 0.0            # none in the paper
    wind_rate_terms: false        # normal form (53) as derived: Lie derivatives with v_w held
    rbfnn:
      eta_a: 0.001                # as QSMC's eta_1
      eta_b: 0.001                # as QSMC's eta_2
      rho: 0.1
      neurons_a: 5
      neurons_b: 10
      initial_weights: [0.1, 0.2]

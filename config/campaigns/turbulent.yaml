# `vswt campaign turbulent` and `vswt compare --set turbulent` (the same file: a scenario set
# is a campaign file): every controller under IEC turbulence at four mean speeds, seeds 1,
# 2 and 3 (the README's turbulent table), 600 s per case (60 cases), judged by tracking,
# loads and energy, with the AEP and 20-year DELs of wind class I (docs/campaigns.md).
# Not a ROS parameter file.
name: turbulent
description: "IEC NTM class B, 8/11/14/18 m/s, seeds 1, 2, 3 x 600 s, every controller"
scenario: scenarios/turbulent.yaml
# The paper's laws are single-region: a mean speed below the rated wind (10.75 m/s) runs
# the Region II laws, the others the Region III laws. ROSCO runs in every case.
controllers:
  region2: [swtc, qft, smc, qsmc, rosco]
  region3: [pi, qft, smc, qsmc, rosco]
mean_speeds: [8.0, 11.0, 14.0, 18.0]   # [m/s] bin centres (edges: midpoints, +-half a step)
seeds: [1, 2, 3]                       # the turbulence seeds of every speed (or
                                       # seeds_per_speed: N, derived from a campaign seed)
turbulence_class: B                    # I_ref = 0.14
wind_class: I                          # AEP and lifetime DELs: Weibull k = 2, mean 10 m/s
horizon: 600.0                         # [s] a 10-minute record, the IEC averaging period
transient: 10.0                        # [s] left out of every statistic
variant: corrected
uncertainty: false
lifetime_years: 20
# wind_measurements: [true, anemometer, estimator]   # default: the scenario's (true)

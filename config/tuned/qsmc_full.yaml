# The full-range QSMC tuned by `vswt tune config/tuning/qsmc_full.yaml` (200 trials, seed 1):
# no trial met max omega_r <= 1.2 omega_rated on the training cases; this is trial 193, the
# nearest (1.208), written by `vswt tune --report DIR --trial 193`. The corrected variant's
# values with the tuned ones on top: `vswt run --controller qsmc_full --params` this file.
# Judged on the held-out seeds of DLC 1.1: docs/results.md (config/campaigns/dlc11_tuned.yaml).
# objectives on the training cases: tracking_rms = 0.0767603 rad/s, lifetime_tower_del = 2.36299e+07 N m
qsmc_full:
  ros__parameters:
    region2.lambda: 66.90466514012542
    region2.lambda_bar: 23.60216796264478
    region2.reaching_gain: 0.6595106718419997
    region2.switching_gain: 0.21879117582329893
    region2.wind_rate_terms: true
    region3.lambda: 168.06671341292545
    region3.lambda_bar: 9.360493034075303
    region3.reaching_gain: 12.799980793034797
    region3.switching_gain: 0.45000328905410425
    region3.wind_rate_terms: true
    switch.rated_wind: 9.003145047664619

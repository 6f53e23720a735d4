# `vswt campaign dlc11_tuned`: the tuned laws judged on DLC 1.1's seeds, which no trial of
# their studies saw (the studies trained on seeds 201 and 202): the full-range QSMC of
# config/tuned/qsmc_full.yaml (config/tuning/qsmc_full.yaml, trial 193) and ROSCO
# with the loops of config/tuned/rosco/DISCON.IN (config/tuning/rosco_full.yaml),
# under the true control-side wind. Everything else is config/campaigns/dlc11.yaml's: the
# same bins, seeds (campaign seed 611), horizon and transient, so each case pairs with the
# corrected QSMC's and the default ROSCO's case of dlc11 (docs/results.md). Not a ROS
# parameter file.
name: dlc11_tuned
description: "DLC 1.1 of the tuned full-range QSMC and the tuned ROSCO, true wind, dlc11's seeds"
scenario: scenarios/turbulent.yaml
controllers: [qsmc_full, rosco]
mean_speeds: [4.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 18.0, 20.0, 22.0, 24.0]
cut_in: 3.0
cut_out: 25.0
seeds_per_speed: 6
seed: 611                              # dlc11's: the same turbulence seeds
turbulence_class: B
wind_classes: [I, II, III]
weibull_shape: 2.0
lifetime_years: 20
horizon: 720.0
transient: 120.0
variant: corrected                     # the values not tuned
uncertainty: false
wind_measurements: [true]
engine: core
overrides:
  wind: {turbulence.duration: 720.0}
  qsmc_full:                           # config/tuned/qsmc_full.yaml's tuned values
    region2.lambda: 66.90466514012542
    region2.lambda_bar: 23.60216796264478
    region2.switching_gain: 0.21879117582329893
    region2.reaching_gain: 0.6595106718419997
    region3.lambda: 168.06671341292545
    region3.lambda_bar: 9.360493034075303
    region3.switching_gain: 0.45000328905410425
    region3.reaching_gain: 12.799980793034797
    switch.rated_wind: 9.003145047664619
  rosco:
    discon_file: config/tuned/rosco/DISCON.IN

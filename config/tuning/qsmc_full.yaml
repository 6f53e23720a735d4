# `vswt tune qsmc_full`: the full-range QSMC (the paper's Region II and Region III QSMC of
# eqs 65-73, switched about the rated wind; docs/controllers_full_range.md) retuned under
# IEC turbulence across rated, for tracking and tower fatigue, with the rotor kept below
# 1.2 x its rated speed (docs/tuning.md). Both regions' sliding gains are free, and so is
# the wind at which the law switches. Paired with config/tuning/rosco_full.yaml: the same
# cases, goals and budget. The training seeds (201, 202) are not the DLC 1.1 table's.
# Not a ROS parameter file.
name: qsmc_full
description: "full-range QSMC under NTM class B at 7, 11, 15 m/s: tracking against tower DEL"
controller: qsmc_full
variant: corrected             # the values of the parameters not freed here
parameters:                    # corrected values: region2 50 / 50 / 15 / 5, region3 4 / 4 / 0.1 / 4
  region2.lambda: {low: 2.0, high: 200.0, log: true}          # S = e' + lambda e, eq. (59)
  region2.lambda_bar: {low: 2.0, high: 200.0, log: true}      # S_bar = S' + lambda_bar S, eq. (65)
  region2.switching_gain: {low: 0.05, high: 100.0, log: true} # K_bar_r of eq. (68)
  region2.reaching_gain: {low: 0.5, high: 20.0, log: true}    # proportional reaching term
  region3.lambda: {low: 2.0, high: 200.0, log: true}
  region3.lambda_bar: {low: 2.0, high: 200.0, log: true}
  region3.switching_gain: {low: 0.05, high: 100.0, log: true}
  region3.reaching_gain: {low: 0.5, high: 20.0, log: true}
  switch.rated_wind: {low: 9.0, high: 12.0}                   # [m/s] the switch's centre
cases:                         # a campaign file's keys (docs/campaigns.md)
  scenario: scenarios/turbulent.yaml
  mean_speeds: [7.0, 11.0, 15.0]
  seeds: [201, 202]
  horizon: 200.0
  transient: 20.0
  turbulence_class: B
  wind_class: I
objectives:
  - tracking_rms: minimize
  - lifetime_tower_del: minimize
constraints:
  max_rotor_speed_ratio: 1.2     # max omega_r <= 1.2 omega_rated in every case
sampler: tpe                     # multi-objective TPE
seed: 1
trials: 200

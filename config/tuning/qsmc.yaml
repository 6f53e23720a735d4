# `vswt tune qsmc`: the paper's Region II QSMC (eqs 65-73, the corrected variant's other
# values) retuned under IEC turbulence for tracking and tower fatigue (docs/tuning.md).
# Not a ROS parameter file. The training seeds are not those of the evaluation tables.
name: qsmc
description: "QSMC Region II under NTM class B at 6, 8, 10 m/s: tracking against tower DEL"
controller: qsmc
region: 2                      # the law tuned is the Region II one; cases below rated
variant: corrected             # the values of the parameters not freed here
parameters:                    # ranges: the declaration's, narrowed where it has none
  lambda: {low: 5.0, high: 200.0, log: true}           # S = e' + lambda e, eq. (59)
  lambda_bar: {low: 5.0, high: 200.0, log: true}       # S_bar = S' + lambda_bar S, eq. (65)
  switching_gain: {low: 1.0, high: 100.0, log: true}   # K_bar_r of eq. (68) [rad/s^5]
  boundary_layer: {low: 0.1, high: 10.0, log: true}    # of sgn(S_bar) [rad/s^4]
  reaching_gain: {low: 0.0, high: 20.0}                # proportional reaching term
cases:                         # a campaign file's keys (docs/campaigns.md)
  scenario: scenarios/turbulent.yaml
  mean_speeds: [6.0, 8.0, 10.0]
  seeds: [101, 102]
  horizon: 200.0
  transient: 20.0
  turbulence_class: B
  wind_class: I
objectives:
  - tracking_rms: minimize
  - lifetime_tower_del: minimize
constraints:
  max_rotor_speed_ratio: 1.2     # max omega_r <= 1.2 omega_rated in every case
sampler: tpe                     # multi-objective TPE; nsga2 also fits
seed: 1
trials: 200

# `vswt tune rosco_full`: ROSCO's own knobs (the natural frequency and damping of its
# torque and pitch loops, through ROSCO's tuning: `vswt rosco-tune`) with the same cases,
# goals, constraint and budget as config/tuning/qsmc_full.yaml, so that the two are
# compared on equal terms (docs/tuning.md). Not a ROS parameter file.
name: rosco_full
description: "ROSCO's loops under NTM class B at 7, 11, 15 m/s: tracking against tower DEL"
controller: rosco
parameters:                      # config/rosco/tuning.yaml controller_params
  omega_vs: {low: 0.03, high: 0.5, log: true}    # torque loop natural frequency [rad/s]
  zeta_vs: {low: 0.3, high: 1.5}                 # torque loop damping [-]
  omega_pc: {low: 0.05, high: 0.6, log: true}    # pitch loop natural frequency [rad/s]
  zeta_pc: {low: 0.3, high: 1.5}                 # pitch loop damping [-]
cases:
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
  max_rotor_speed_ratio: 1.2
sampler: tpe
seed: 1
trials: 200

# ROSCO tuned by `vswt tune config/tuning/rosco_full.yaml` (200 trials, seed 1; chosen trial
# 129 of its Pareto front): its torque loop at omega_vs = 0.393 rad/s, zeta_vs = 1.369 and
# its pitch loop at omega_pc = 0.140 rad/s, zeta_pc = 0.836 (config/rosco/tuning.yaml's
# defaults: 0.15 / 0.7 and 0.2 / 1.0), through ROSCO's own tuning into rosco/DISCON.IN.
# Run from the repository root (the path is relative to it):
# `vswt run --controller rosco --params config/tuned/rosco.yaml`.
# Judged on the held-out seeds of DLC 1.1: docs/results.md (config/campaigns/dlc11_tuned.yaml).
# objectives on the training cases: tracking_rms = 0.039605 rad/s, lifetime_tower_del = 8.44638e+06 N m
rosco:
  ros__parameters:
    discon_file: config/tuned/rosco/DISCON.IN

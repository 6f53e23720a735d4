# `vswt compare --set turbulent`: every controller under IEC turbulence, judged by
# tracking, loads and energy. Not a ROS parameter file: the compare command reads it and
# runs config/scenarios/turbulent.yaml once per (mean speed, seed, controller).
scenario: scenarios/turbulent.yaml
horizon: 600.0                  # [s] per run
mean_speeds: [8.0, 11.0, 14.0, 18.0]   # [m/s] V_hub of the turbulence
seeds: [1, 2, 3]
variant: corrected              # parameter variant of the paper's laws (config/variants/)
uncertainty: false
# The paper's laws are single-region: a mean speed below the rated wind (where eq. (3)
# gives the rated torque at the rated speed and minimum pitch, 10.75 m/s) runs the
# Region II laws, the others the Region III laws. ROSCO runs in every case.
controllers:
  region2: [swtc, qft, smc, qsmc, rosco]
  region3: [pi, qft, smc, qsmc, rosco]

# `vswt campaign smoke`: the smallest campaign (2 controllers x 2 mean speeds x 1 seed,
# 20 s each), for the tests and a first try (docs/campaigns.md). Not a ROS parameter file.
name: smoke
description: "2 controllers x 2 mean speeds x 1 seed, 20 s per case"
scenario: scenarios/turbulent.yaml   # base scenario (IEC NTM turbulence, docs/wind.md)
controllers: [rosco, qft]            # each runs at every speed (Region II / III by speed)
mean_speeds: [8.0, 14.0]             # [m/s] bin centres, V_hub of the turbulence
seeds_per_speed: 1
seed: 2026                           # campaign seed: turbulence seeds derive from it
turbulence_class: B                  # IEC NTM category (I_ref = 0.14)
wind_class: I                        # Weibull of the AEP: annual mean 10 m/s, k = 2
horizon: 20.0                        # [s] per case
transient: 5.0                       # [s] left out of the statistics
variant: corrected                   # parameter variant of the paper's laws
uncertainty: false

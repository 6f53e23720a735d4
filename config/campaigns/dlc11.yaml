# `vswt campaign dlc11`: IEC 61400-1 ed. 3 DLC 1.1 (power production, normal turbulence)
# over the whole operating range: 2 m/s bins from 4 to 24 m/s (edges 3..25 m/s, cut-in to
# cut-out), 6 seeds of 600 s per bin analysed after a 120 s start-up transient that is
# discarded (720 s per case, as WEIS's DLC generator does), every full-range law and ROSCO
# under each control-side wind: 11 x 6 x 5 x 3 = 990 cases (docs/campaigns.md). The
# lifetime tables are given for wind classes I, II and III (Rayleigh, V_ave 10, 8.5 and
# 7.5 m/s; 20 years). Not a ROS parameter file.
name: dlc11
description: "DLC 1.1: NTM class B, 4-24 m/s in 2 m/s bins, 6 seeds x 600 s after 120 s, full-range laws and ROSCO, three control-side winds"
scenario: scenarios/turbulent.yaml     # IEC NTM turbulence; the plant feels the rotor-effective wind
controllers: [swtc_pi, qft_full, smc_full, qsmc_full, rosco]   # each runs at every speed
mean_speeds: [4.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 18.0, 20.0, 22.0, 24.0]   # [m/s] bin centres
cut_in: 3.0                            # [m/s] outer bin edges: cut-in and cut-out
cut_out: 25.0
seeds_per_speed: 6                     # the IEC minimum count of 10-minute records per bin
seed: 611                              # campaign seed: the turbulence seeds derive from it
turbulence_class: B                    # I_ref = 0.14 (the NREL 5 MW's class IB)
wind_classes: [I, II, III]             # AEP and lifetime DELs: Weibull k = 2, 20 years
weibull_shape: 2.0                     # k = 2: the Rayleigh distribution of IEC 61400-1
lifetime_years: 20
horizon: 720.0                         # [s] 120 s transient + the 600 s analysed
transient: 120.0                       # [s] left out of every statistic
overrides:
  wind: {turbulence.duration: 720.0}   # the generated record covers the whole case
variant: corrected
uncertainty: false
wind_measurements: [true, anemometer, estimator]
engine: core

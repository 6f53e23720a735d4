# The wind the control side measures instead of the true wind: the single source of the
# nacelle anemometer's and the wind-speed estimator's numbers (docs/wind_measurement.md).
# A scenario picks one with `wind_measurement: true | anemometer | estimator`.
#
# Every float is written with a decimal point so that the ROS 2 parameter parser types it as
# a double. Load in a node with:  --ros-args --params-file config/wind_measurement.yaml
anemometer:
  ros__parameters:
    anemometer:
      # Where the cups sit: behind the rotor plane by the rotor overhang of the NREL 5-MW
      # turbine (5 m, Jonkman et al. 2009, NREL/TP-500-38060, Table 1-1), i.e. above the
      # tower axis; on the axis of the actuator disc the deficit there is k a v, k = 1.079.
      distance_downstream: 5.0          # x [m]
      # Axial induction a from the rotor's power coefficient, eq. (3), through C_P = 4a(1-a)^2
      # (actuator-disc momentum theory); `thrust_coefficient` uses eq. (6)'s C_t instead,
      # which is a torque coefficient and gives a deficit of 1.6 %, against 26 % (see the docs).
      induction_from: power_coefficient
      # Cup lag tau = l_0 / v. 3 m is a choice in the range of cup anemometers used on
      # nacelles (the classic met-mast cups have 2-5 m); tau = 0.27 s at 11 m/s.
      distance_constant: 3.0            # l_0 [m]
      min_speed: 0.5                    # [m/s] below it tau stays l_0 / 0.5 m/s (stalled cups)
      # Reading error: the deviation a class-1 cup may have at 10 m/s under IEC 61400-12-1
      # (class index k = 100 eps / (U/2 + 5 m/s) gives eps = 0.1 m/s), taken as a random
      # error per reading. It leaves out the blade-passage turbulence a real nacelle sees.
      noise_std: 0.1                    # [m/s]
      # Reading rate: a class-1 cup anemometer for wind energy (Thies First Class Advanced X)
      # is scanned 4 times a second; the reading is held in between.
      sample_rate: 4.0                  # [Hz], 1 / sample_rate a whole number of periods
      seed: 0                           # numpy.random.default_rng seed of the reading error

wind_estimator:
  ros__parameters:
    wind_estimator:
      # Extended Kalman filter of ROSCO's wind speed estimator (WE_Mode 2,
      # ControllerBlocks.f90 WindSpeedEstimator): states omega_r, turbulent v_t, mean v_m.
      # The numbers below are ROSCO's own constants; the Cp surface is eq. (3) and the
      # inertia J_r + N_g^2 J_g comes from config/turbine.yaml.
      turbulence_length_scale_radii: 6.0   # L = 6 R [m / R] (ROSCO: L = 6.0 * WE_BladeRadius)
      turbulence_intensity: 0.18           # Ti [-] (ROSCO)
      rotor_speed_process_noise: 1.0e-5    # Q11 [(rad/s)^2 / s] (ROSCO)
      mean_wind_process_noise: 6.6666667e-3  # Q33 = 2^2 / 600 [(m/s)^2 / s] (ROSCO)
      # R_m [(rad/s)^2]. ROSCO's 0.02 (a rotor-speed error of 0.14 rad/s, 11 % of rated) is
      # for a flexible OpenFAST rotor and a noisy speed signal; the plant's /rotor_speed is
      # exact and its rotor nearly rigid; 1e-5 cuts the turbulent error by about 40 % (sweep in
      # docs/wind_measurement.md).
      measurement_noise: 1.0e-5
      initial_variances: [0.01, 0.01, 1.0]   # P(0) diagonal (ROSCO)
      # Start of the mean wind v_m(0) [m/s]. ROSCO starts at the filtered anemometer wind;
      # the estimator has no wind input, so it starts at the rated wind of eq. (3) and
      # converges from there (docs/wind_measurement.md gives the time).
      initial_wind_speed: 10.77
      min_wind_speed: 3.0                  # [m/s] floor of the model's wind (ROSCO: v_m >= 3 at start)
      # Pitch and torque: the actuator models of eqs (15) and (17) run on the saturated
      # commands (the plant measures neither); false takes the commands as they are, as
      # ROSCO takes its own pitch command.
      actuator_model: true

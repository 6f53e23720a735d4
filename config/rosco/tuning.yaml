# ROSCO tuning choices for the vswt plant: the input of `vswt rosco-tune`, in the layout of
# ROSCO's own tuning files (Examples/Tune_Cases/NREL5MW.yaml). Not a ROS parameter file.
#
# Every turbine number (inertias, gear ratio, rotor radius, air density, rated speed, power
# and torque, torque and pitch limits, minimum generator speed, optimal tip speed ratio) is
# read from config/turbine.yaml; the rated wind speed is where eq. (3) gives rated power at
# rated speed and minimum pitch. Only what the paper does not define is set here.
# After a change: `vswt rosco-tune` rewrites config/rosco/DISCON.IN and its table (a unit
# test fails while the committed files differ from a fresh tuning).
turbine_params:
  v_min: 3.0                # cut-in [m/s] (the NREL-5MW value; the paper gives none)
  v_max: 25.0               # cut-out [m/s] (as the NREL-5MW; the paper's Region III wind reaches 25)
  max_pitch_rate: 0.1745    # pitch command rate limit [rad/s] (10 deg/s, NREL-5MW; the paper's actuator (17) has none)
  max_torque_rate: 40000.0  # torque command rate limit [N m/s] (NREL-5MW tuning example)
  bld_edgewise_freq: 6.2831853  # [rad/s]: ROSCO sets its generator speed low-pass corner to a quarter of it
  bld_flapwise_freq: 0.0
controller_params:
  LoggingLevel: 0           # no .dbg files from runs (the node can ask for them, see rosco_node)
  F_LPFType: 1              # first-order low-pass on the generator speed
  F_NotchType: 0
  IPC_ControlMode: 0
  VS_ControlMode: 2         # below rated: TSR tracking PI on the estimated wind (ROSCO's default for the NREL-5MW)
  VS_ConstPower: 0          # above rated: constant torque, as the paper's Region III laws hold T_g,ref at rated
  PC_ControlMode: 1         # gain-scheduled PI pitch control
  Y_ControlMode: 0
  SS_Mode: 1                # set-point smoother between the torque and pitch loops
  WE_Mode: 2                # extended Kalman filter wind speed estimator on the eq. (3) table
  PS_Mode: 0                # no peak shaving: the plant's thrust (eq. 5 with C_t = C_p/lambda) is not a real rotor's
  SD_Mode: 0
  Fl_Mode: 0
  Flp_Mode: 0
  # Pitch loop: ROSCO's NREL-5MW values (0.6 rad/s, 0.7) ignore the actuator; with the paper's
  # slow pitch actuator (eq. 17: omega_n = 0.88 rad/s, zeta = 0.9) they give a limit cycle of
  # about 20 s at constant wind. 0.2 rad/s with damping 1.0 is the fastest setting of the sweep
  # in docs/rosco.md that settles (pitch within 0.08 deg 25 s after a 14 -> 16 m/s step).
  zeta_pc: 1.0              # pitch loop damping [-]
  omega_pc: 0.2             # pitch loop natural frequency [rad/s]
  zeta_vs: 0.7              # torque loop damping [-] (NREL-5MW)
  omega_vs: 0.15            # torque loop natural frequency [rad/s] (NREL-5MW)
  twr_freq: 1.978           # sqrt(K_t / M_t) of eq. (13) [rad/s] (used by floating feedback only, off)
  ptfm_freq: 0.2325

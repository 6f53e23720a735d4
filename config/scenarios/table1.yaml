# The paper's SMO/NFDO test (simulation section, "Sliding mode observer", "Nonlinear
# friction and disturbance observer", Table 1, Figs 7-12): open loop with
# u1 = u2 = 0.5 sin(0.5 t), plant from [0.05, 0, ...], observer from [0.06, 0.01, 0, ...],
# K = alpha = 0.1 on every state, Gamma(x_hat) = 2 x_hat + 0.5.
#
# Run one case:   vswt run --scenario config/scenarios/table1.yaml
# Both cases:     vswt table1 [--out DIR] [--horizon S]   (sets /** uncertainty for the second)
#
# Choices the paper leaves open (see docs/observers.md):
# * Wind: not stated for this test. A constant 7 m/s, the mean of the paper's own Region II
#   wind 4 sin(0.1 t) + 7. With the tiny open-loop torque (0.5 N m) the rotor is unloaded
#   and accelerates from 0.05 to about 1.34 rad/s in 50 s, i.e. the tip speed ratio sweeps
#   0.45 -> 12, inside the range where the C_p fit of eq. (3) is meaningful. The sinusoidal
#   wind drops to 3 m/s at t = 47 s with the rotor at 1.66 rad/s (lambda = 34.6, far
#   outside the fit). The estimation errors hardly depend on the wind (docs/observers.md).
# * Horizon: not stated. 50 s: about four periods of the 0.5 rad/s excitation (12.6 s each),
#   with 40 s after the t = 10 s start-up transient (the drive-train transient of the
#   inconsistent initial states is over within ~3 s).
/**:
  ros__parameters:
    control_period: 0.01        # [s] lockstep and zero-order-hold period
    uncertainty: false          # friction (19) and d(t) in the plant; `vswt table1` runs both
    region: 2                   # pitch held near 0: the torque-control region's aerodynamics

vswt:                           # read by the launcher only
  ros__parameters:
    controller: openloop
    observers: [smo, nfdo]
    description: "Table 1: SMO and NFDO, open loop u1 = u2 = 0.5 sin(0.5 t), wind 7 m/s"
    # The control side gets the true wind, as in the paper: an idealisation (no turbine
    # measures the free wind); anemometer | estimator give it a measured one.
    wind_measurement: "true"           # quoted: a string, not the YAML boolean

clock:
  ros__parameters:
    horizon: 50.0               # [s] simulated time (the paper does not state it)

wind:
  ros__parameters:
    profile: constant
    constant:
      speed: 7.0                # [m/s] (the paper does not state the wind of this test)

plant:
  ros__parameters:
    initial_state: [0.05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    substeps: 4
    # Uncertainty (used when /** uncertainty is true): the plant defaults are the paper's
    # friction F_c = F_s = F_v = v_s = 0.001 and d(t) = 0.1 sin(0.5 t) on all 8 channels.

openloop:
  ros__parameters:
    pitch:                      # u1 = 0.5 sin(0.5 t) [deg]
      amplitude: 0.5
      frequency: 0.5
    torque:                     # u2 = 0.5 sin(0.5 t) [N m]
      amplitude: 0.5
      frequency: 0.5

smo:
  ros__parameters:
    initial_state: [0.06, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    alpha: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
    switching_gain: [0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
    switching: sign             # the paper's sgn; "saturation" for a boundary layer
    injection: held             # sigma_1 and sgn held over each period from y(t_{k-1})
    substeps: 4                 # RK4 steps per period (the plant's grid)
    wind_input: relative        # aerodynamics at v_w - x_hat5
    disturbance_feedback: false # the paper does not feed T_hat_Fd back

nfdo:
  ros__parameters:
    gamma_gain: 2.0             # Gamma(x_hat) = 2 x_hat + 0.5, D_f = 2 I
    gamma_offset: 0.5
    initial_estimate: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    substeps: 4
    wind_input: relative

"""Declared parameters of the observer nodes (see :mod:`.schemas`).

``smo`` is the sliding mode observer of eq. (25), ``nfdo`` the nonlinear friction and
disturbance observer of eqs (41)-(42); docs/observers.md explains every choice. Defaults
are the paper's SMO test (simulation section): x_hat(0) = [0.06, 0.01, 0, ...],
K = alpha = 0.1 on every state, Gamma(x_hat) = 2 x_hat + 0.5.
"""

from .config import Param

STATE_UNITS_TEXT = ('omega_r [rad/s], omega_g [rad/s], delta [rad], xi [m], xi_dot [m/s], '
                    'theta [deg], theta_dot [deg/s], T_g [N m]')

SMO = [
    Param('initial_state', 'float_list', [0.06, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
          'x_hat(0) of eq. (25) (the paper\'s SMO test: [0.06, 0.01, 0, ...]): '
          + STATE_UNITS_TEXT, length=8),
    Param('alpha', 'float_list', [0.1] * 8, 'linear innovation gains alpha_1..alpha_8 of '
          'eq. (25): alpha_i sigma_1 is added to the derivative of x_hat_i (the paper: 0.1)',
          '(state i units)/s per rad/s', minimum=0.0, length=8),
    Param('switching_gain', 'float_list', [0.1] * 8, 'switching gains K_1..K_8 of eq. (25): '
          'K_i s(sigma_1) is added to the derivative of x_hat_i (the paper: 0.1)',
          'state-derivative units', minimum=0.0, length=8),
    Param('switching', 'str', 'sign', 's(sigma_1) replacing sgn in eq. (25): "sign" is the '
          'paper\'s sgn, "saturation" is sat(sigma_1 / boundary_layer)',
          choices=('sign', 'saturation')),
    Param('boundary_layer', 'float', 0.01, 'phi of switching = "saturation"; must exceed '
          'K_1 T / (2 - alpha_1 T) for the layer to be stable at period T', 'rad/s',
          minimum=0.0, exclusive_minimum=True),
    Param('injection', 'str', 'held', 'how sigma_1 enters over a period: "held" = sigma_1 '
          'and s(sigma_1) from y(t_{k-1}) held (smooth over the period), "interpolated" = '
          'y interpolated linearly between y(t_{k-1}) and y(t_k), sigma_1 re-evaluated at '
          'every RK4 stage', choices=('held', 'interpolated')),
    Param('substeps', 'int', 4, 'RK4 steps per control period', minimum=1, maximum=1000),
    Param('wind_input', 'str', 'relative', 'wind of the observer\'s aerodynamics: '
          '"relative" = v_w - x_hat5 (eq. 14), "free" = v_w', choices=('relative', 'free')),
    Param('disturbance_feedback', 'bool', False, 'add the NFDO estimate T_hat_Fd(t_{k-1}) to '
          'f_hat over [t_{k-1}, t_k) (not in the paper; needs the nfdo node in the graph)'),
]

NFDO = [
    Param('gamma_gain', 'float', 2.0, 'c of Gamma(x_hat) = c x_hat + b (the paper: 2), so '
          'D_f = dGamma/dx = c I; Theorem 1 needs 2 lambda_min(D_f) - 1 > 0', '1/s',
          minimum=0.5, exclusive_minimum=True),
    Param('gamma_offset', 'float', 0.5, 'b of Gamma(x_hat) = c x_hat + b (the paper: 0.5); '
          'it cancels out of T_hat = X + Gamma'),
    Param('initial_estimate', 'float_list', [0.0] * 8, 'T_hat_Fd(0) of eq. (41); '
          'X(0) = T_hat_Fd(0) - Gamma(x_hat(0))', 'state-derivative units', length=8),
    Param('substeps', 'int', 4, 'RK4 steps per control period for X of eq. (42)',
          minimum=1, maximum=1000),
    Param('wind_input', 'str', 'relative', 'wind of f in eq. (42): "relative" = v_w - '
          'x_hat5 (eq. 14), "free" = v_w; use the smo node\'s choice',
          choices=('relative', 'free')),
]

#: node name -> list of Param (smo, nfdo)
OBSERVER_SCHEMAS: dict = {'smo': SMO, 'nfdo': NFDO}

r"""Sliding mode observer (SMO) of the turbine, eqs (25)-(39).

The observer of eq. (25) runs the *nominal* model of the plant (eq. 22 without T_Fd)
and corrects it with the only measurement, y = omega_r = x1:

.. math::

    \dot{\hat x} = \hat f(\hat x, v_w^r) + g u + \alpha \sigma_1
                   + K \,\mathrm{sgn}(\sigma_1), \qquad
    \sigma_1 = y - \hat x_1 ,

with one gain per state in each of alpha and K (the paper's test: all 0.1).

Sampled implementation
----------------------
The plant is sampled every control period T (y_k = omega_r(t_k)); the command u_{k-1}
and the wind v_{k-1} are held over [t_{k-1}, t_k) as in the plant. One call of
:meth:`SlidingModeObserver.advance` integrates x_hat from t_{k-1} to t_k with
``substeps`` classic RK4 steps. How sigma_1 enters over the period is the ``injection``
choice (the paper, a continuous-time design, does not say):

``'held'`` (default)
    sigma_1 = y_{k-1} - x_hat1(t_{k-1}) and the switching term K s(sigma_1) are held
    over the period (sample and hold, like the command). The right-hand side is then
    smooth over the period, so RK4 is accurate for it. This is what a causal discrete
    implementation does: x_hat(t_k) is a prediction that uses the samples up to t_{k-1}.
    With ``switching='sign'`` it gives a discrete *quasi*-sliding mode: once reached,
    |sigma_1(t_k)| stays below (K_1 + rho) T, rho being the bound on the rest of
    sigma_1's derivative (see :func:`quasi_sliding_band`).
``'interpolated'``
    y is interpolated linearly between the samples y_{k-1} and y_k, and sigma_1 and
    s(sigma_1) are re-evaluated at every RK4 stage from it and the stage's x_hat1. This
    approaches the continuous-time observer as ``substeps`` grows (the chattering band
    shrinks with the sub-step, not the period), at the price of using y_k for x_hat(t_k)
    and of a discontinuous right-hand side inside the RK4 step.

The period is one call of the compiled kernel ``_smo_advance`` (numba, see
:mod:`vswt_common.jit`) on the observer's float64 buffer; it evaluates f_hat + g u with
:func:`vswt_observers.integration.nominal_rhs` and uses the RK4 pieces shared with the
NFDO, in the operation order of the former pure-Python loop (same bits, checked by
tests/unit/test_kernels_observers.py).

Switching function s (``switching``): ``'sign'`` is the paper's sgn (sgn(0) = 0);
``'saturation'`` is sat(sigma_1 / phi) with a boundary layer phi (``boundary_layer``),
a linear gain K/phi inside the layer (discrete-time stable only if K_1 T / phi < 2,
checked).

Wind seen by the observer (``wind_input``): ``'relative'`` (default) evaluates the
aerodynamics of f_hat at v_w - x_hat5, the observer's own relative wind (eq. 14, and
what the plant does with x5); ``'free'`` at the free-stream v_w (the v_w printed in
eqs 2 and 5), i.e. without the tower-velocity feedback on the estimate.

Optional disturbance feedback (``disturbance``): adding an estimate T_hat_Fd (from the
NFDO, eqs 41-42) to f_hat turns the NFDO into an integral action on the injection; the
paper does not do this (eq. 25 has no such term), so it is off by default.

Error analysis
--------------
With sigma = x - x_hat, subtracting (25) from (22) gives eq. (26)/(27),
sigma_dot = A0 sigma + f~~(x, x_hat) - K sgn(sigma_1) with A0 = A - alpha e1^T
(:func:`error_matrix_a0`). On the sliding surface sigma_1 = 0 the equivalent injection
(eq. 31) reduces the other seven errors to sigma_bar_dot = A_bar sigma_bar + delta_bar
(eq. 32), A_bar given by :func:`reduced_error_matrix`; it depends on the gains only
through the ratios K_i / K_1 (all 1 in the paper). For Table A1 and K_i = K_1 its
eigenvalues are -10, -1.496 +- 13.550j (drive train), -0.792 +- 0.384j (pitch) and
-0.00239 +- 1.978j (tower): Hurwitz, but the tower error is only structurally damped
(time constant 418 s), because the measurement does not see the tower.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from vswt_common.jit import kernel
from vswt_common.parameters import param

from .integration import (
    NOMINAL_SIZE,
    nominal_constants,
    nominal_rhs,
    rk4_sizes,
    rk4_stage,
    rk4_update,
)

__all__ = ['SWITCHING_FUNCTIONS', 'INJECTION_MODES', 'WIND_INPUTS', 'switching_function',
           'error_matrix_a0', 'reduced_error_matrix', 'lyapunov_certificate',
           'quasi_sliding_band', 'SlidingModeObserver', 'SmoParameters']

#: Forms of the switching function s(sigma_1) replacing sgn in eq. (25).
SWITCHING_FUNCTIONS = ('sign', 'saturation')
#: How sigma_1 enters over one control period (see the module docstring).
INJECTION_MODES = ('held', 'interpolated')
#: Which wind the observer's aerodynamics see.
WIND_INPUTS = ('relative', 'free')

NSTATES = 8


def switching_function(sigma1: float, kind: str = 'sign', boundary_layer: float = 0.0) -> float:
    """Return the switching term s(sigma_1) of eq. (25).

    Parameters
    ----------
    sigma1 : float
        Rotor-speed innovation y - x_hat1 [rad/s].
    kind : {'sign', 'saturation'}
        ``'sign'``: sgn(sigma_1) with sgn(0) = 0 (the paper). ``'saturation'``:
        sigma_1 / phi clipped to [-1, 1].
    boundary_layer : float
        phi [rad/s] of the saturation (> 0); unused by ``'sign'``.

    Returns
    -------
    float
        In [-1, 1].
    """
    if kind not in SWITCHING_FUNCTIONS:
        raise ValueError(f'switching = {kind!r} is unknown; use one of {SWITCHING_FUNCTIONS}')
    return switching_term(float(sigma1), SWITCHING_FUNCTIONS.index(kind), float(boundary_layer))


@kernel(inline='always')
def switching_term(sigma1: float, kind: int, boundary_layer: float) -> float:
    """s(sigma_1) of eq. (25) as a kernel: ``kind`` 0 = sgn (sgn(0) = 0), 1 = saturation."""
    if kind == 0:
        return 1.0 if sigma1 > 0.0 else (-1.0 if sigma1 < 0.0 else 0.0)
    z = sigma1 / boundary_layer
    return 1.0 if z > 1.0 else (-1.0 if z < -1.0 else z)


def _gain_vector(value, name: str) -> np.ndarray:
    vec = np.broadcast_to(np.asarray(value, dtype=float), (NSTATES,)).copy()
    if not np.all(np.isfinite(vec)):
        raise ValueError(f'{name} must be 8 finite numbers, got {vec.tolist()}')
    return vec


def error_matrix_a0(model, alpha) -> np.ndarray:
    """Matrix A0 of eq. (27): the linear part of the error dynamics off the surface.

    Parameters
    ----------
    model : vswt_plant.model.TurbineModel
        Supplies the constant matrix A of eq. (26) (``model.state_matrix``).
    alpha : array_like, shape (8,) or scalar
        Linear innovation gains alpha_1..alpha_8.

    Returns
    -------
    ndarray, shape (8, 8)
        ``A - alpha e1^T`` (alpha subtracted from the first column).
    """
    a0 = np.array(model.state_matrix, dtype=float)
    a0[:, 0] -= _gain_vector(alpha, 'alpha')
    return a0


def reduced_error_matrix(model, k) -> np.ndarray:
    """Matrix A_bar of eq. (32): the dynamics of sigma_2..sigma_8 while sigma_1 = 0.

    Substituting the equivalent injection sgn_eq = K_1^-1 (A12 sigma_2 + A13 sigma_3 +
    f~_1) (eq. 31) into rows 2..8 of eq. (27) gives, for i, j = 2..8,
    ``A_bar[i, j] = A[i, j] - (K_i / K_1) A[1, j]`` (only j = 2, 3 are non-zero in row 1
    of A, as eq. 32 prints).

    Parameters
    ----------
    model : vswt_plant.model.TurbineModel
    k : array_like, shape (8,) or scalar
        Switching gains K_1..K_8; K_1 must not be 0.

    Returns
    -------
    ndarray, shape (7, 7)
    """
    k = _gain_vector(k, 'K')
    if k[0] == 0.0:
        raise ValueError('K_1 = 0: the equivalent injection of eq. (31) needs K_1 != 0')
    a = np.array(model.state_matrix, dtype=float)
    ratio = k[1:] / k[0]
    return a[1:, 1:] - np.outer(ratio, a[0, 1:])


def lyapunov_certificate(a_bar, q=None):
    """P_bar of eq. (34), A_bar^T P + P A_bar = -Q, and the rate of eq. (39).

    Parameters
    ----------
    a_bar : ndarray, shape (n, n)
        A Hurwitz matrix (e.g. :func:`reduced_error_matrix`).
    q : ndarray, shape (n, n), optional
        Symmetric positive definite Q_bar; identity by default.

    Returns
    -------
    p : ndarray, shape (n, n)
        Symmetric P_bar (positive definite iff ``a_bar`` is Hurwitz).
    gamma_max : float
        Largest gamma of the assumption ||delta_bar|| <= gamma ||sigma_bar|| for which
        eq. (38) still gives V_dot < 0: lambda_min(Q) / (2 lambda_max(P)).
    """
    a_bar = np.asarray(a_bar, dtype=float)
    q = np.eye(a_bar.shape[0]) if q is None else np.asarray(q, dtype=float)
    p = linalg.solve_continuous_lyapunov(a_bar.T, -q)
    p = 0.5 * (p + p.T)
    gamma_max = float(np.min(np.linalg.eigvalsh(q)) / (2.0 * np.max(np.linalg.eigvalsh(p))))
    return p, gamma_max


def quasi_sliding_band(k1: float, drift_bound: float, period: float) -> float:
    """Bound on |sigma_1(t_k)| of the sampled SMO with held sign injection, once reached.

    Write sigma_1_dot = phi(t) - K_1 sgn(sigma_1(t_{k-1})) over each period, phi holding
    everything else of eq. (28) (A11 - alpha_1) sigma_1 + A12 sigma_2 + A13 sigma_3 + f~_1
    + T_Fd1. If |phi| <= rho < K_1, then over one period sigma_1 moves by at most
    (K_1 + rho) T and, while |sigma_1| > (K_1 + rho) T, towards zero by at least
    (K_1 - rho) T. So |sigma_1(t_0)| reaches the band [-(K_1 + rho) T, (K_1 + rho) T]
    within |sigma_1(t_0)| / ((K_1 - rho) T) periods and never leaves it.

    Parameters
    ----------
    k1 : float
        K_1 [rad/s^2].
    drift_bound : float
        rho [rad/s^2], must be < K_1.
    period : float
        T [s].

    Returns
    -------
    float
        (K_1 + rho) T [rad/s].
    """
    if not 0.0 <= drift_bound < k1:
        raise ValueError(f'the band exists only for 0 <= rho < K_1 (rho = {drift_bound}, '
                         f'K_1 = {k1})')
    return (k1 + drift_bound) * period


# The SMO's float64 buffer, one array handed to the kernel: row _PRM holds the nominal
# model's constants, alpha, K, phi and the options as numbers; row _X holds x_hat; the
# other rows are the RK4 stages k1..k4, the stage state, the held injection and T_hat_Fd.
_ALPHA = NOMINAL_SIZE
_GAIN_K = _ALPHA + NSTATES
_PHI = _GAIN_K + NSTATES
_KIND, _HELD, _FREE, _SUBSTEPS = _PHI + 1, _PHI + 2, _PHI + 3, _PHI + 4
_PARAMS_SIZE = _PHI + 5
_PRM, _X, _K1, _K2, _K3, _K4, _STAGE, _INJ, _DIST = range(9)
_ROWS = 9


@kernel(inline='always')
def _smo_rhs(tau, x, prm, inj, dist, u0, u1, v, y0, y1, period, has_dist, out):
    """Right-hand side of eq. (25) at ``tau`` into ``out`` (module notes: injection modes)."""
    ve = v + x[4] if prm[_FREE] != 0.0 else v        # 'free': the aerodynamics see v
    nominal_rhs(prm, x, u0, u1, ve, out)      # f_hat(x_hat) + g u (prm starts with its c)
    if prm[_HELD] != 0.0:
        for i in range(NSTATES):
            out[i] = out[i] + inj[i]
        return
    # 'interpolated': y(tau) linear between the samples, sigma_1 re-evaluated
    sigma = y0 + (y1 - y0) * (tau / period) - x[0]
    s = switching_term(sigma, int(prm[_KIND]), prm[_PHI])
    for i in range(NSTATES):
        out[i] = out[i] + prm[_ALPHA + i] * sigma + prm[_GAIN_K + i] * s   # eq. (25)
    if has_dist:
        for i in range(NSTATES):
            out[i] = out[i] + dist[i]


@kernel
def _smo_advance(buf, u0, u1, v, y0, y1, period, has_dist):
    """Integrate eq. (25) over one period in place (``substeps`` RK4 steps).

    Parameters
    ----------
    buf : ndarray, shape (_ROWS, _PARAMS_SIZE)
        The observer's buffer (layout above): x_hat(t_{k-1}) in row _X on entry,
        x_hat(t_k) on return; row _DIST holds T_hat_Fd when ``has_dist``.
    u0, u1 : float
        Command held over the period [deg, N m].
    v : float
        Free-stream wind held over the period [m/s].
    y0, y1 : float
        y(t_{k-1}), y(t_k) [rad/s].
    period : float
        T [s].
    has_dist : bool
        Add T_hat_Fd to f_hat.

    Returns
    -------
    float
        The innovation y(t_k) - x_hat1(t_k).
    """
    prm = buf[_PRM]
    x = buf[_X, :NSTATES]
    inj, dist = buf[_INJ, :NSTATES], buf[_DIST, :NSTATES]
    if prm[_HELD] != 0.0:
        # sigma_1(t_{k-1}) and K s(sigma_1) held over the period
        sigma = y0 - x[0]
        s = switching_term(sigma, int(prm[_KIND]), prm[_PHI])
        for i in range(NSTATES):
            inj[i] = prm[_ALPHA + i] * sigma + prm[_GAIN_K + i] * s       # eq. (25)
        if has_dist:
            for i in range(NSTATES):
                inj[i] = inj[i] + dist[i]
    n = int(prm[_SUBSTEPS])
    h, hh, h6 = rk4_sizes(period, n)
    k1, k2 = buf[_K1, :NSTATES], buf[_K2, :NSTATES]
    k3, k4, xs = buf[_K3, :NSTATES], buf[_K4, :NSTATES], buf[_STAGE, :NSTATES]
    for i in range(n):
        tau = i * h                      # time since the start of the period
        _smo_rhs(tau, x, prm, inj, dist, u0, u1, v, y0, y1, period, has_dist, k1)
        rk4_stage(x, k1, hh, xs)
        _smo_rhs(tau + hh, xs, prm, inj, dist, u0, u1, v, y0, y1, period, has_dist, k2)
        rk4_stage(x, k2, hh, xs)
        _smo_rhs(tau + hh, xs, prm, inj, dist, u0, u1, v, y0, y1, period, has_dist, k3)
        rk4_stage(x, k3, h, xs)
        _smo_rhs(tau + h, xs, prm, inj, dist, u0, u1, v, y0, y1, period, has_dist, k4)
        rk4_update(x, k1, k2, k3, k4, h6)
    return y1 - x[0]


#: The kernel of :meth:`SlidingModeObserver.advance` on :attr:`SlidingModeObserver.buffer`,
#: and the rows of x_hat and of T_hat_Fd in that buffer (the core engine's compiled loop
#: calls it as the observer does).
smo_advance = _smo_advance
STATE_ROW, DISTURBANCE_ROW = _X, _DIST


class SlidingModeObserver:
    """The SMO of eq. (25), advanced one control period at a time.

    Parameters
    ----------
    model : vswt_plant.model.TurbineModel
        The nominal model f_hat, g (its constants A11..A88, g7, g8; never the plant's
        friction or disturbance).
    x0 : array_like, shape (8,)
        x_hat(0) in the units of the plant state (pitch in deg).
    alpha : array_like, shape (8,) or scalar
        Linear innovation gains alpha of eq. (25).
    k : array_like, shape (8,) or scalar
        Switching gains K of eq. (25).
    switching : {'sign', 'saturation'}, optional
    boundary_layer : float, optional
        phi [rad/s] of ``switching='saturation'``.
    injection : {'held', 'interpolated'}, optional
        How sigma_1 enters over a period (module docstring).
    substeps : int, optional
        RK4 steps per period.
    wind_input : {'relative', 'free'}, optional
        Wind of f_hat's aerodynamics: v_w - x_hat5 or v_w.

    Attributes
    ----------
    time : float
        Time of :attr:`state` [s].
    innovation : float
        sigma_1 = y(time) - x_hat1(time) [rad/s] (NaN before :meth:`start`).

    Examples
    --------
    >>> obs = SlidingModeObserver(model, [0.06, 0.01, 0, 0, 0, 0, 0, 0], 0.1, 0.1)
    >>> obs.start(y0)                                  # t_0: sigma_1 = y0 - 0.06
    >>> x_hat = obs.advance(u_prev, v_prev, y_k, 0.01)  # t_{k-1} -> t_k
    """

    def __init__(self, model, x0, alpha, k, switching='sign', boundary_layer=0.01,
                 injection='held', substeps=4, wind_input='relative'):
        if switching not in SWITCHING_FUNCTIONS:
            raise ValueError(f'switching = {switching!r} is unknown; use one of '
                             f'{SWITCHING_FUNCTIONS}')
        if injection not in INJECTION_MODES:
            raise ValueError(f'injection = {injection!r} is unknown; use one of '
                             f'{INJECTION_MODES}')
        if wind_input not in WIND_INPUTS:
            raise ValueError(f'wind_input = {wind_input!r} is unknown; use one of '
                             f'{WIND_INPUTS}')
        if int(substeps) != substeps or substeps < 1:
            raise ValueError(f'substeps = {substeps!r} must be a positive integer')
        if switching == 'saturation' and not boundary_layer > 0.0:
            raise ValueError(f'boundary_layer = {boundary_layer!r} must be > 0 [rad/s]')
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (NSTATES,) or not np.all(np.isfinite(x0)):
            raise ValueError(f'x0 must be 8 finite numbers, got {x0.tolist()}')
        self.model = model
        self.alpha = _gain_vector(alpha, 'alpha')
        self.k = _gain_vector(k, 'K')
        self.switching = switching
        self.boundary_layer = float(boundary_layer)
        self.injection = injection
        self.substeps = int(substeps)
        self.wind_input = wind_input
        self._buf = np.zeros((_ROWS, _PARAMS_SIZE))
        self._params = prm = self._buf[_PRM]
        self._x = self._buf[_X, :NSTATES]         # views of the buffer
        prm[:NOMINAL_SIZE] = nominal_constants(model)      # nominal f + g u
        prm[_ALPHA:_GAIN_K] = self.alpha
        prm[_GAIN_K:_PHI] = self.k
        prm[_PHI] = self.boundary_layer
        prm[_KIND] = SWITCHING_FUNCTIONS.index(switching)
        prm[_HELD] = injection == 'held'
        prm[_FREE] = wind_input == 'free'
        prm[_SUBSTEPS] = self.substeps
        self._x[:] = x0
        self._y = math.nan
        self.time = 0.0
        self.innovation = math.nan

    # -- state ----------------------------------------------------------------------------
    @property
    def state(self) -> np.ndarray:
        """x_hat at :attr:`time`, a new array of shape (8,)."""
        return self._x.copy()

    @property
    def buffer(self) -> np.ndarray:
        """Buffer :func:`smo_advance` integrates in place: the observer's own, not a copy.

        x_hat is in row :data:`STATE_ROW`, T_hat_Fd in :data:`DISTURBANCE_ROW`.
        """
        return self._buf

    @property
    def last_measurement(self) -> float:
        """y(t_k) of the last sample (NaN before :meth:`start`)."""
        return self._y

    @last_measurement.setter
    def last_measurement(self, value: float) -> None:
        self._y = float(value)

    def check_period(self, period: float) -> None:
        """Raise ValueError if the saturation layer is discrete-time unstable at ``period``.

        Inside the layer the innovation loop is sigma_1 <- (1 - (alpha_1 + K_1/phi) T)
        sigma_1 (plus drift), stable for (alpha_1 + K_1 / phi) T < 2.
        """
        if self.switching == 'saturation':
            alpha1, k1 = float(self.alpha[0]), float(self.k[0])
            gain = (alpha1 + k1 / self.boundary_layer) * period
            if gain >= 2.0:
                least = k1 * period / (2.0 - alpha1 * period)
                raise ValueError(
                    f'boundary_layer = {self.boundary_layer:g} rad/s is too thin for the '
                    f'period {period:g} s: (alpha_1 + K_1/phi) T = {gain:.3g} >= 2 makes the '
                    f'layer unstable; use phi > {least:.3g}')

    def start(self, y0: float, t0: float = 0.0) -> np.ndarray:
        """Take the first sample y(t_0): sets sigma_1 = y0 - x_hat1(t_0); x_hat is unchanged."""
        self._y = float(y0)
        self.time = float(t0)
        self.innovation = self._y - float(self._x[0])
        return self.state

    # -- dynamics -------------------------------------------------------------------------
    def injection_term(self, sigma1: float) -> np.ndarray:
        """alpha sigma_1 + K s(sigma_1), the correction of eq. (25), shape (8,)."""
        s = switching_function(sigma1, self.switching, self.boundary_layer)
        return self.alpha * sigma1 + self.k * s

    def dynamics(self, t, x_hat, u, wind_speed, y, disturbance=None) -> np.ndarray:
        """Right-hand side of eq. (25) for a measurement y (continuous-time form).

        Parameters
        ----------
        t : float
            Time [s] (the nominal model does not depend on it).
        x_hat : array_like, shape (8,)
        u : array_like, shape (2,)
            ``[theta_ref (deg), T_g,ref (N m)]``.
        wind_speed : float
            Free-stream wind v_w [m/s].
        y : float
            Measured omega_r [rad/s].
        disturbance : array_like, shape (8,), optional
            An estimate of T_Fd added to f_hat (the NFDO feedback option).

        Returns
        -------
        ndarray, shape (8,)
        """
        x_hat = np.array(x_hat, dtype=float).reshape(NSTATES)
        v = float(wind_speed) + (float(x_hat[4]) if self.wind_input == 'free' else 0.0)
        dx = np.empty(NSTATES)
        nominal_rhs(self._params[:NOMINAL_SIZE], x_hat, float(u[0]), float(u[1]), v, dx)
        dx += self.injection_term(float(y) - float(x_hat[0]))
        if disturbance is not None:
            dx += np.asarray(disturbance, dtype=float)
        return dx

    def advance(self, u, wind_speed, y_next, period, disturbance=None) -> np.ndarray:
        """Integrate x_hat over one period [t, t + T] and take the sample y(t + T).

        Parameters
        ----------
        u : array_like, shape (2,)
            Command held over the period (the one the plant applied).
        wind_speed : float
            Free-stream wind v_w [m/s] held over the period.
        y_next : float
            Measurement at the end of the period, y(t + T) [rad/s]. ``'held'`` uses it
            only for the innovation it returns; ``'interpolated'`` also for y(t) inside.
        period : float
            T [s], > 0.
        disturbance : array_like, shape (8,), optional
            T_hat_Fd held over the period, added to f_hat (off in the paper).

        Returns
        -------
        ndarray, shape (8,)
            x_hat(t + T). :attr:`innovation` becomes y(t + T) - x_hat1(t + T).
        """
        if math.isnan(self._y):
            raise RuntimeError('call start(y0) with the first measurement before advance()')
        period = float(period)
        if not period > 0.0:
            raise ValueError(f'period = {period!r} must be > 0')
        y1 = float(y_next)
        has_dist = disturbance is not None
        if has_dist:
            self._buf[_DIST, :NSTATES] = np.asarray(disturbance, dtype=float).reshape(NSTATES)
        self.innovation = _smo_advance(self._buf, float(u[0]), float(u[1]),
                                       float(wind_speed), self._y, y1, period, has_dist)
        self._y = y1
        self.time += period
        return self._x.copy()


#: The 8 states of eq. (22) with their units, in order (docs of the state parameters).
STATE_UNITS_TEXT = ('omega_r [rad/s], omega_g [rad/s], delta [rad], xi [m], xi_dot [m/s], '
                    'theta [deg], theta_dot [deg/s], T_g [N m]')


@dataclass(frozen=True)
class SmoParameters:
    """Settings of the ``smo`` node: the arguments of :class:`SlidingModeObserver`.

    Each field is a ROS parameter of the node; its doc, unit and range are given by
    :func:`~vswt_common.parameters.param` (the one definition). Defaults are the paper's
    SMO test (simulation section): x_hat(0) = [0.06, 0.01, 0, ...], K = alpha = 0.1 on
    every state; docs/observers.md explains every choice.
    """

    initial_state: tuple = param(
        (0.06, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), 'x_hat(0) of eq. (25) (the paper\'s SMO '
        'test: [0.06, 0.01, 0, ...]): ' + STATE_UNITS_TEXT, length=NSTATES)
    alpha: tuple = param(
        (0.1,) * NSTATES, 'linear innovation gains alpha_1..alpha_8 of eq. (25): alpha_i '
        'sigma_1 is added to the derivative of x_hat_i (the paper: 0.1)',
        unit='(state i units)/s per rad/s', minimum=0.0, length=NSTATES)
    switching_gain: tuple = param(
        (0.1,) * NSTATES, 'switching gains K_1..K_8 of eq. (25): K_i s(sigma_1) is added to '
        'the derivative of x_hat_i (the paper: 0.1)', unit='state-derivative units',
        minimum=0.0, length=NSTATES)
    switching: str = param(
        'sign', 's(sigma_1) replacing sgn in eq. (25): "sign" is the paper\'s sgn, '
        '"saturation" is sat(sigma_1 / boundary_layer)', choices=SWITCHING_FUNCTIONS)
    boundary_layer: float = param(
        0.01, 'phi of switching = "saturation"; must exceed K_1 T / (2 - alpha_1 T) for the '
        'layer to be stable at period T', unit='rad/s', minimum=0.0, exclusive_minimum=True)
    injection: str = param(
        'held', 'how sigma_1 enters over a period: "held" = sigma_1 and s(sigma_1) from '
        'y(t_{k-1}) held (smooth over the period), "interpolated" = y interpolated linearly '
        'between y(t_{k-1}) and y(t_k), sigma_1 re-evaluated at every RK4 stage',
        choices=INJECTION_MODES)
    substeps: int = param(4, 'RK4 steps per control period', minimum=1, maximum=1000)
    wind_input: str = param(
        'relative', 'wind of the observer\'s aerodynamics: "relative" = v_w - x_hat5 '
        '(eq. 14), "free" = v_w', choices=WIND_INPUTS)
    disturbance_feedback: bool = param(
        False, 'add the NFDO estimate T_hat_Fd(t_{k-1}) to f_hat over [t_{k-1}, t_k) (not in '
        'the paper; needs the nfdo node in the graph)')

    def observer(self, model) -> SlidingModeObserver:
        """Return the :class:`SlidingModeObserver` these settings describe on ``model``."""
        return SlidingModeObserver(
            model, self.initial_state, self.alpha, self.switching_gain,
            switching=self.switching, boundary_layer=self.boundary_layer,
            injection=self.injection, substeps=self.substeps, wind_input=self.wind_input)

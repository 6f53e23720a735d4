r"""Nonlinear friction and disturbance observer (NFDO) of the turbine, eqs (40)-(52).

For the plant x_dot = f(x, v_w^r) + g u + T_Fd(x, t) (eq. 40) the NFDO of eqs (41)-(42)
estimates the lumped friction and disturbance T_Fd:

.. math::

    \hat T_{Fd} = X + \Gamma(x), \qquad
    \dot X = -D_f \,[X + \Gamma(x) + f(x, v_w^r) + g u], \qquad
    D_f = \partial\Gamma / \partial x ,

with the simulation section's Gamma(x) = 2 x + 0.5 (every component), so D_f = 2 I.
Here Gamma(x) = c x + b with c = ``gamma_gain`` and b = ``gamma_offset``: D_f = c I is
constant, so (eq. 44) d/dt T_hat = D_f (x_dot - f - g u - T_hat) and, along the true
state, the error obeys eq. (46), T~_dot = T_Fd_dot - D_f T~: a first-order filter of
bandwidth c (2 rad/s) on T_Fd. The offset b cancels out of T_hat altogether (it only
shifts the internal state X); it is kept for fidelity to the paper.

What the NFDO sees: x_hat, not x
--------------------------------
Eq. (42) needs x, and d/dt Gamma(x) = D_f x_dot is where the unknown T_Fd enters. The
plant exposes only y = omega_r, so the NFDO runs on the SMO's estimate x_hat. Along
x_hat the SMO's eq. (25) gives x_hat_dot - f(x_hat) - g u = alpha sigma_1 + K sgn(sigma_1),
so the NFDO estimate becomes

.. math::

    \dot{\hat T}_{Fd} = D_f\,[\alpha\sigma_1 + K\,\mathrm{sgn}(\sigma_1)
                                - \hat T_{Fd}] ,

a low-pass filter (bandwidth c) of the SMO's output injection: the classic
equivalent-output-injection estimate. In sliding (sigma_1 = 0, eq. 31) the injection in
channel 1 equals A12 sigma_2 + A13 sigma_3 + f~_1 + T_Fd1, i.e. T_Fd1 plus the other
estimation errors, and channel i carries K_i / K_1 times it. With the paper's equal gains
all eight components of T_hat are therefore the same filtered signal; this matches the
paper's test, whose d(t) is the same on all channels, but it is not an estimate of an
arbitrary T_Fd (a disturbance on a channel other than omega_r is seen only through its
effect on omega_r). When x_hat has the SMO's own f (same ``wind_input``), the NFDO model
term cancels the SMO's model term exactly (up to discretisation).

Sampled implementation
----------------------
The NFDO receives x_hat only at the samples t_k. :meth:`FrictionDisturbanceObserver.advance`
integrates X from t_{k-1} to t_k with ``substeps`` RK4 steps, x_hat interpolated linearly
between x_hat(t_{k-1}) and x_hat(t_k), u and v held (the values the plant held), and
then sets T_hat(t_k) = X(t_k) + Gamma(x_hat(t_k)). The D_f x_hat_dot part is therefore
captured exactly, as D_f (x_hat(t_k) - x_hat(t_{k-1})); only f(x_hat(t)) is approximated.

The period is one call of the compiled kernel ``_nfdo_advance`` (numba, see
:mod:`vswt_common.jit`) on the observer's float64 buffer, with f + g u from
:func:`vswt_observers.integration.nominal_rhs` and the RK4 pieces shared with the SMO, in
the operation order of the former pure-Python loop (same bits, checked by
tests/unit/test_kernels_observers.py). The stages k2 and k3 are at the same time, so they
share one evaluation of x_hat(t) and f.

Initial value: X(0) = T_hat_0 - Gamma(x_hat(0)) with T_hat_0 = ``initial_estimate``
(default 0: no prior knowledge). X(0) = 0, the other natural reading, would start the
estimate at Gamma(x_hat(0)) = 2 x_hat(0) + 0.5, a meaningless value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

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

__all__ = ['FrictionDisturbanceObserver', 'NfdoParameters', 'theorem1_bound',
           'theorem1_sup_bound']

NSTATES = 8


def _theorem1_constants(gamma_gain: float, beta: float):
    kappa = 2.0 * gamma_gain - 1.0          # K of eq. (50): 2 lambda_min(D_f) - 1
    if not kappa > 0.0:
        raise ValueError(f'Theorem 1 needs 2 lambda_min(D_f) - 1 > 0, i.e. gamma_gain > 0.5 '
                         f'(got {gamma_gain})')
    return kappa, 0.5 * beta * beta        # M of eq. (51): beta^2 / 2


def theorem1_bound(t, gamma_gain: float, beta: float, initial_error: float):
    """Time-varying bound on ||T~_Fd(t)|| from eqs (50)-(51).

    With V = 1/2 ||T~||^2 (eq. 47), ||T_Fd_dot|| <= beta and D_f = gamma_gain I, eq. (50)
    reads V_dot <= -kappa V + M, kappa = 2 gamma_gain - 1, M = beta^2 / 2, so
    V(t) <= M/kappa + (V(0) - M/kappa) e^{-kappa t} (eq. 51) and ||T~(t)|| <= sqrt(2 V(t)).

    Parameters
    ----------
    t : float or ndarray
        Time since the start [s], >= 0.
    gamma_gain : float
        c of Gamma(x) = c x + b (D_f = c I); must be > 0.5.
    beta : float
        Bound on ||dT_Fd/dt|| [state-derivative units per s].
    initial_error : float
        ||T~_Fd(0)||.

    Returns
    -------
    float or ndarray
    """
    kappa, m = _theorem1_constants(gamma_gain, beta)
    v0 = 0.5 * initial_error ** 2
    v = m / kappa + (v0 - m / kappa) * np.exp(-kappa * np.asarray(t, dtype=float))
    return np.sqrt(2.0 * np.maximum(v, 0.0))


def theorem1_sup_bound(gamma_gain: float, beta: float, initial_error: float) -> float:
    """Return the uniform bound of eq. (52): sqrt(2 (M/kappa + |V(0) - M/kappa|))."""
    kappa, m = _theorem1_constants(gamma_gain, beta)
    v0 = 0.5 * initial_error ** 2
    return math.sqrt(2.0 * (m / kappa + abs(v0 - m / kappa)))


# The NFDO's float64 buffer, one array handed to the kernel: row _PRM holds the nominal
# model's constants, then c, b of Gamma(x) = c x + b, the wind option and the RK4 steps per
# period; rows _XX, _XS, _EST hold X of eq. (42), the last sample x_hat(t_{k-1}) and
# T_hat_Fd; the others are the RK4 stages k1..k4, the stage X, x_hat(t_k) - x_hat(t_{k-1}),
# the interpolated x_hat(tau) and f(x_hat(tau)) + g u.
_GAIN = NOMINAL_SIZE
_OFFSET, _FREE, _SUBSTEPS = _GAIN + 1, _GAIN + 2, _GAIN + 3
_PARAMS_SIZE = _GAIN + 4
_PRM, _XX, _XS, _EST, _K1, _K2, _K3, _K4, _STAGE, _DX, _XT, _FX = range(12)
_ROWS = 12
_FLOAT64 = np.dtype(np.float64)


@kernel(inline='always')
def _nfdo_estimate(X, x, gain, offset, out):
    """T_hat_Fd = X + Gamma(x) = X + c x + b, eq. (41), into ``out``."""
    for i in range(NSTATES):
        out[i] = X[i] + gain * x[i] + offset


@kernel(inline='always')
def _nfdo_model(tau, prm, x0, dx, xt, fx, u0, u1, v, period):
    """x_hat(tau) interpolated over the period into ``xt``, f(x_hat(tau)) + g u into ``fx``."""
    r = tau / period
    for i in range(NSTATES):
        xt[i] = x0[i] + r * dx[i]
    ve = v + xt[4] if prm[_FREE] != 0.0 else v       # 'free': the aerodynamics see v
    nominal_rhs(prm, xt, u0, u1, ve, fx)     # f + g u (prm starts with its constants)


@kernel(inline='always')
def _nfdo_rhs(X, c, b, xt, fx, out):
    """dX/dt = -D_f [X + Gamma(x) + f(x) + g u] of eq. (42), D_f = c I, into ``out``."""
    for i in range(NSTATES):
        out[i] = -c * (X[i] + c * xt[i] + b + fx[i])                      # eq. (42)


@kernel
def _nfdo_advance(buf, x1, u0, u1, v, period):
    """Integrate X of eq. (42) over one period in place and take the sample x_hat(t_k).

    Parameters
    ----------
    buf : ndarray, shape (_ROWS, _PARAMS_SIZE)
        The observer's buffer (layout above): X and x_hat(t_{k-1}) on entry; X(t_k),
        x_hat(t_k) (a copy of ``x1``) and T_hat_Fd(t_k) (eq. 41) on return.
    x1 : ndarray, shape (8,)
        x_hat(t_k).
    u0, u1 : float
        Command held over the period [deg, N m].
    v : float
        Free-stream wind held over the period [m/s].
    period : float
        T [s].

    Returns
    -------
    bool
        False (and nothing changed) if ``x1`` is not 8 finite numbers.
    """
    if x1.size != NSTATES:
        return False
    for i in range(NSTATES):
        if not math.isfinite(x1[i]):
            return False
    prm = buf[_PRM]
    c, b = prm[_GAIN], prm[_OFFSET]
    X, x0 = buf[_XX, :NSTATES], buf[_XS, :NSTATES]
    dx, xt, fx = buf[_DX, :NSTATES], buf[_XT, :NSTATES], buf[_FX, :NSTATES]
    k1, k2 = buf[_K1, :NSTATES], buf[_K2, :NSTATES]
    k3, k4, Xs = buf[_K3, :NSTATES], buf[_K4, :NSTATES], buf[_STAGE, :NSTATES]
    for i in range(NSTATES):
        dx[i] = x1[i] - x0[i]
    n = int(prm[_SUBSTEPS])
    h, hh, h6 = rk4_sizes(period, n)
    for i in range(n):
        tau = i * h
        _nfdo_model(tau, prm, x0, dx, xt, fx, u0, u1, v, period)
        _nfdo_rhs(X, c, b, xt, fx, k1)
        # k2 and k3 are at the same time, so share x_hat(tau + h/2) and f there
        _nfdo_model(tau + hh, prm, x0, dx, xt, fx, u0, u1, v, period)
        rk4_stage(X, k1, hh, Xs)
        _nfdo_rhs(Xs, c, b, xt, fx, k2)
        rk4_stage(X, k2, hh, Xs)
        _nfdo_rhs(Xs, c, b, xt, fx, k3)
        _nfdo_model(tau + h, prm, x0, dx, xt, fx, u0, u1, v, period)
        rk4_stage(X, k3, h, Xs)
        _nfdo_rhs(Xs, c, b, xt, fx, k4)
        rk4_update(X, k1, k2, k3, k4, h6)
    for i in range(NSTATES):
        x0[i] = x1[i]
    _nfdo_estimate(X, x0, c, b, buf[_EST, :NSTATES])
    return True


#: The kernel of :meth:`FrictionDisturbanceObserver.advance` on
#: :attr:`FrictionDisturbanceObserver.buffer`, and the row of T_hat_Fd in that buffer.
nfdo_advance = _nfdo_advance
ESTIMATE_ROW = _EST


class FrictionDisturbanceObserver:
    """The NFDO of eqs (41)-(42) on a sampled state, advanced one control period at a time.

    Parameters
    ----------
    model : vswt_plant.model.TurbineModel
        Supplies the nominal f(x, v) + g u (no friction, no disturbance).
    gamma_gain : float, optional
        c of Gamma(x) = c x + b; D_f = c I (the paper: 2). Theorem 1 needs c > 0.5; any
        c > 0 gives a stable filter.
    gamma_offset : float, optional
        b of Gamma (the paper: 0.5); it does not affect T_hat.
    initial_estimate : array_like, shape (8,), optional
        T_hat(0); zeros by default.
    substeps : int, optional
        RK4 steps per period.
    wind_input : {'relative', 'free'}, optional
        Wind of f's aerodynamics: v_w - x5 (eq. 14) or the free-stream v_w. Use the
        SMO's choice so that the model terms cancel.

    Attributes
    ----------
    time : float
        Time of :attr:`estimate` [s].
    """

    def __init__(self, model, gamma_gain=2.0, gamma_offset=0.5, initial_estimate=None,
                 substeps=4, wind_input='relative'):
        if not (math.isfinite(gamma_gain) and gamma_gain > 0.0):
            raise ValueError(f'gamma_gain = {gamma_gain!r} must be > 0')
        if not math.isfinite(gamma_offset):
            raise ValueError(f'gamma_offset = {gamma_offset!r} must be finite')
        if int(substeps) != substeps or substeps < 1:
            raise ValueError(f'substeps = {substeps!r} must be a positive integer')
        if wind_input not in ('relative', 'free'):
            raise ValueError(f"wind_input = {wind_input!r} is unknown; use 'relative' or 'free'")
        t0 = np.zeros(NSTATES) if initial_estimate is None else \
            np.asarray(initial_estimate, dtype=float).reshape(-1)
        if t0.shape != (NSTATES,) or not np.all(np.isfinite(t0)):
            raise ValueError(f'initial_estimate must be 8 finite numbers, got {t0.tolist()}')
        self.model = model
        self.gamma_gain = float(gamma_gain)
        self.gamma_offset = float(gamma_offset)
        self.initial_estimate = t0
        self.substeps = int(substeps)
        self.wind_input = wind_input
        self._buf = np.zeros((_ROWS, _PARAMS_SIZE))
        self._params = prm = self._buf[_PRM]
        prm[:NOMINAL_SIZE] = nominal_constants(model)      # nominal f + g u
        prm[_GAIN] = self.gamma_gain
        prm[_OFFSET] = self.gamma_offset
        prm[_FREE] = wind_input == 'free'
        prm[_SUBSTEPS] = self.substeps
        # Views of the buffer: X of eq. (42), the last sample x_hat, T_hat_Fd
        self._X = self._buf[_XX, :NSTATES]
        self._x = self._buf[_XS, :NSTATES]
        self._estimate = self._buf[_EST, :NSTATES]
        self._started = False
        self.time = 0.0

    # -- the design function of eq. (41) ---------------------------------------------------
    def gamma(self, x) -> np.ndarray:
        """Gamma(x) = c x + b, componentwise (the paper: 2 x + 0.5)."""
        return self.gamma_gain * np.asarray(x, dtype=float) + self.gamma_offset

    @property
    def gain_matrix(self) -> np.ndarray:
        """D_f = dGamma/dx = c I, shape (8, 8)."""
        return self.gamma_gain * np.eye(NSTATES)

    # -- state ------------------------------------------------------------------------------
    @property
    def internal_state(self) -> np.ndarray:
        """X of eq. (42)."""
        self._require_started()
        return np.array(self._X)

    @property
    def buffer(self) -> np.ndarray:
        """Buffer :func:`nfdo_advance` integrates in place: the observer's own, not a copy.

        T_hat_Fd is in row :data:`ESTIMATE_ROW`.
        """
        return self._buf

    @property
    def estimate(self) -> np.ndarray:
        """T_hat_Fd = X + Gamma(x) at :attr:`time`, shape (8,) (eq. 41)."""
        self._require_started()
        return self._estimate.copy()

    def _require_started(self):
        if not self._started:
            raise RuntimeError('call start(x0) with the first state sample first')

    def start(self, x0, t0: float = 0.0) -> np.ndarray:
        """Take the first state sample: X(0) = T_hat_0 - Gamma(x0). Returns T_hat(0)."""
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (NSTATES,) or not np.all(np.isfinite(x0)):
            raise ValueError(f'x0 must be 8 finite numbers, got {x0.tolist()}')
        self._x[:] = x0
        self._X[:] = self.initial_estimate - self.gamma(x0)
        _nfdo_estimate(self._X, self._x, self.gamma_gain, self.gamma_offset, self._estimate)
        self._started = True
        self.time = float(t0)
        return self.estimate

    def advance(self, x_next, u, wind_speed, period) -> np.ndarray:
        """Integrate eq. (42) over one period and take the sample x(t + T).

        Parameters
        ----------
        x_next : array_like, shape (8,)
            State (estimate) at the end of the period.
        u : array_like, shape (2,)
            Command held over the period.
        wind_speed : float
            Free-stream wind v_w [m/s] held over the period.
        period : float
            T [s], > 0.

        Returns
        -------
        ndarray, shape (8,)
            T_hat_Fd(t + T).
        """
        if not self._started:
            self._require_started()
        period = float(period)
        if not period > 0.0:
            raise ValueError(f'period = {period!r} must be > 0')
        x1 = x_next
        if not (type(x1) is np.ndarray and x1.dtype is _FLOAT64 and x1.ndim == 1):
            x1 = np.asarray(x_next, dtype=float).reshape(-1)
        if not _nfdo_advance(self._buf, x1, float(u[0]), float(u[1]), float(wind_speed),
                             period):
            raise ValueError(f'x_next must be 8 finite numbers, got {x1.tolist()}')
        self.time += period
        return self._estimate.copy()


@dataclass(frozen=True)
class NfdoParameters:
    """Settings of the ``nfdo`` node: the arguments of :class:`FrictionDisturbanceObserver`.

    Each field is a ROS parameter of the node; its doc, unit and range are given by
    :func:`~vswt_common.parameters.param` (the one definition). Defaults are the paper's
    (Gamma(x_hat) = 2 x_hat + 0.5); docs/observers.md explains every choice.
    """

    gamma_gain: float = param(
        2.0, 'c of Gamma(x_hat) = c x_hat + b (the paper: 2), so D_f = dGamma/dx = c I; '
        'Theorem 1 needs 2 lambda_min(D_f) - 1 > 0', unit='1/s', minimum=0.5,
        exclusive_minimum=True)
    gamma_offset: float = param(
        0.5, 'b of Gamma(x_hat) = c x_hat + b (the paper: 0.5); it cancels out of '
        'T_hat = X + Gamma')
    initial_estimate: tuple = param(
        (0.0,) * NSTATES, 'T_hat_Fd(0) of eq. (41); X(0) = T_hat_Fd(0) - Gamma(x_hat(0))',
        unit='state-derivative units', length=NSTATES)
    substeps: int = param(4, 'RK4 steps per control period for X of eq. (42)', minimum=1,
                          maximum=1000)
    wind_input: str = param(
        'relative', 'wind of f in eq. (42): "relative" = v_w - x_hat5 (eq. 14), "free" = '
        'v_w; use the smo node\'s choice', choices=('relative', 'free'))

    def observer(self, model) -> FrictionDisturbanceObserver:
        """Return the :class:`FrictionDisturbanceObserver` these settings describe."""
        return FrictionDisturbanceObserver(
            model, gamma_gain=self.gamma_gain, gamma_offset=self.gamma_offset,
            initial_estimate=self.initial_estimate, substeps=self.substeps,
            wind_input=self.wind_input)

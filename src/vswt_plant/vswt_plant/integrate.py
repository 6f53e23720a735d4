"""Fixed-step integration of the turbine model.

The plant advances one control period at a time with the command and the wind
held constant over the period (zero-order hold), using classic fourth-order
Runge-Kutta sub-steps.  The fastest mode of the nominal model is the
drive-train torsion, |s| = sqrt(K_s (1/J_r + 1/(J_g N_g^2))) = 14.2 rad/s, so the
default 2.5 ms sub-step at a 10 ms period (``h |s| = 0.035``) is deep inside the
RK4 stability region (``h |s| < 2.78``); over a 20 s Region II run its error is
about 6e-9 of each state's range, and halving the sub-step divides the error by
about 16 (fourth order).

"""

import math
from dataclasses import dataclass

import numpy as np

from vswt_common.jit import kernel

from .model import C_MAX_PITCH, C_MAX_TORQUE, C_MIN_PITCH, NINPUTS, NSTATES, plant_rhs

__all__ = ['rk4_step', 'PlantSimulator', 'simulate', 'SimulationResult',
           'DEFAULT_SUBSTEPS', 'advance_period']

#: Default number of RK4 sub-steps per control period (2.5 ms at a 10 ms period;
#: the plant node's ``substeps`` parameter has the same default).
DEFAULT_SUBSTEPS = 4


def rk4_step(fun, t, x, dt):
    """One classic fourth-order Runge-Kutta step.

    Parameters
    ----------
    fun : callable
        ``fun(t, x) -> ndarray``, the state derivative.
    t : float
        Time at the start of the step.
    x : ndarray
        State at `t`.
    dt : float
        Step size.

    Returns
    -------
    ndarray
        State at ``t + dt``.

    """
    x = np.asarray(x, dtype=float)
    k1 = fun(t, x)
    k2 = fun(t + 0.5 * dt, x + (0.5 * dt) * k1)
    k3 = fun(t + 0.5 * dt, x + (0.5 * dt) * k2)
    k4 = fun(t + dt, x + dt * k3)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


#: Status codes of :func:`advance_period` below 0 (0 and 1: done, command as given /
#: clipped).
BAD_COMMAND, BAD_WIND, BAD_PERIOD = -1, -2, -3

_FLOAT64 = np.dtype(np.float64)     # a command of this dtype goes to the kernel as it is


@kernel
def advance_period(x, command, wind_speed, t0, period, substeps, saturate, c, work, applied,
                   out):
    """Integrate the plant over one control period, command and wind held (kernel).

    `substeps` classic RK4 sub-steps of h = period / substeps on :func:`plant_rhs`, the
    sub-step starting at t0 + i h; the same operations, in the same order, as the
    pure-float loop it replaces.

    Parameters
    ----------
    x : ndarray, shape (8,)
        State at `t0`; overwritten with the state at t0 + period.
    command : ndarray, shape (2,)
        ``[theta_ref (deg), T_g,ref (N m)]``.
    wind_speed : float
        Free-stream wind v_w [m/s] over the period.
    t0, period : float
        Start time and length of the period [s].
    substeps : int
        RK4 sub-steps (>= 1).
    saturate : bool
        Clip the command to [min_pitch_deg, max_pitch_deg] and |T_g,ref| <=
        max_generator_torque first (as :func:`~vswt_plant.model.saturate_command`).
    c : ndarray, shape (NCONSTANTS,)
        :meth:`~vswt_plant.model.TurbineModel.kernel_constants`.
    work : ndarray, shape (5, 8)
        Scratch (k1 ... k4 and the stage state).
    applied : ndarray, shape (2,)
        Receives the command applied (after clipping).
    out : ndarray, shape (8,)
        Receives a copy of the new state.

    Returns
    -------
    int
        1 if the command was clipped, 0 if not; ``BAD_COMMAND`` (a command component
        not finite), ``BAD_WIND`` (wind not finite) or ``BAD_PERIOD`` (period not > 0),
        checked in that order, with `x` untouched.

    """
    u0 = command[0]
    u1 = command[1]
    if not (math.isfinite(u0) and math.isfinite(u1)):
        return BAD_COMMAND
    if not math.isfinite(wind_speed):
        return BAD_WIND
    if not period > 0.0:
        return BAD_PERIOD
    clipped = 0
    if saturate:
        # min(max(u, low), high) with Python's min/max: the first argument wins ties
        low, high, tmax = c[C_MIN_PITCH], c[C_MAX_PITCH], c[C_MAX_TORQUE]
        s0 = low if low > u0 else u0
        s0 = high if high < s0 else s0
        s1 = -tmax if -tmax > u1 else u1
        s1 = tmax if tmax < s1 else s1
        if s0 != u0 or s1 != u1:
            clipped = 1
        u0 = s0
        u1 = s1
    applied[0] = u0
    applied[1] = u1
    k1, k2, k3, k4, xs = work[0], work[1], work[2], work[3], work[4]
    h = period / substeps
    hh = 0.5 * h
    h6 = h / 6.0
    for i in range(substeps):
        t = t0 + i * h
        plant_rhs(t, x, u0, u1, wind_speed, c, k1)
        for j in range(NSTATES):
            xs[j] = x[j] + hh * k1[j]
        plant_rhs(t + hh, xs, u0, u1, wind_speed, c, k2)
        for j in range(NSTATES):
            xs[j] = x[j] + hh * k2[j]
        plant_rhs(t + hh, xs, u0, u1, wind_speed, c, k3)
        for j in range(NSTATES):
            xs[j] = x[j] + h * k3[j]
        plant_rhs(t + h, xs, u0, u1, wind_speed, c, k4)
        for j in range(NSTATES):
            x[j] = x[j] + h6 * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j])
    for j in range(NSTATES):
        out[j] = x[j]
    return clipped


class PlantSimulator:
    """Stateful plant: the turbine model advanced one control period at a time.

    This is the hot path of the plant node: one call of the compiled kernel
    :func:`advance_period` per control period, on the state held as a float64 array.

    Parameters
    ----------
    model : TurbineModel
    x0 : array_like, shape (8,)
        Initial state (units of :data:`~vswt_plant.model.STATE_UNITS`).
    uncertainty : Uncertainty, optional
        Friction and disturbance of the true plant; None for the nominal one.
    substeps : int, optional
        RK4 sub-steps per call of :meth:`advance`.
    t0 : float, optional
        Initial time [s].

    Attributes
    ----------
    time : float
        Current simulation time [s].
    applied_command : ndarray, shape (2,)
        Command applied over the last period, after saturation.
    command_saturated : bool
        Whether the last command was clipped to the actuator limits.

    """

    def __init__(self, model, x0, uncertainty=None, substeps=DEFAULT_SUBSTEPS, t0=0.0):
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (NSTATES,) or not np.all(np.isfinite(x0)):
            raise ValueError(f'x0 must be 8 finite numbers, got {x0.tolist()}')
        if int(substeps) != substeps or substeps < 1:
            raise ValueError(f'substeps = {substeps!r} must be a positive integer')
        self.model = model
        self.uncertainty = uncertainty
        self.substeps = int(substeps)
        self.time = float(t0)
        self._x = x0.copy()
        self._constants = model.kernel_constants(uncertainty)
        self._work = np.empty((5, NSTATES))
        self.applied_command = np.zeros(NINPUTS)
        self.command_saturated = False

    @property
    def state(self):
        """Current state, a new ``ndarray`` of shape (8,)."""
        return self._x.copy()

    def kernel_buffers(self) -> tuple:
        """Return ``(x, constants, work)``, the arrays :func:`advance_period` takes.

        They are the simulator's own: x is advanced in place.
        """
        return self._x, self._constants, self._work

    def reset(self, x0, t0=0.0):
        """Set the state and time."""
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (NSTATES,) or not np.all(np.isfinite(x0)):
            raise ValueError(f'x0 must be 8 finite numbers, got {x0.tolist()}')
        self._x = x0.copy()
        self.time = float(t0)

    def advance(self, u, wind_speed, period, saturate=True):
        """Integrate over one control period with `u` and `wind_speed` held.

        Parameters
        ----------
        u : array_like, shape (2,)
            ``[theta_ref (deg), T_g,ref (N m)]``.
        wind_speed : float
            Free-stream wind v_w [m/s] over the period.
        period : float
            Control period [s], > 0.
        saturate : bool, optional
            Clip `u` to the actuator limits first (see
            :func:`~vswt_plant.model.saturate_command`).

        Returns
        -------
        ndarray, shape (8,)
            State at the end of the period (a new array).

        Raises
        ------
        ValueError
            If `u` or `wind_speed` is not finite, or `period` <= 0.

        """
        if type(u) is not np.ndarray or u.dtype is not _FLOAT64 or u.shape != (NINPUTS,):
            u = np.asarray(u, dtype=float).reshape(-1)
            if u.shape != (NINPUTS,):
                self._bad_command(u, saturate)
        v = float(wind_speed)
        p = float(period)
        t0 = self.time
        out = np.empty(NSTATES)
        applied = np.empty(NINPUTS) if saturate else u
        status = advance_period(self._x, u, v, t0, p, self.substeps, bool(saturate),
                                self._constants, self._work, applied, out)
        if status < 0:
            if status == BAD_COMMAND:
                self._bad_command(u, saturate)
            if status == BAD_WIND:
                raise ValueError(f'wind_speed = {wind_speed!r} must be finite')
            raise ValueError(f'period = {period!r} must be > 0')
        self.applied_command = applied
        self.command_saturated = status == 1
        self.time = t0 + p
        return out

    @staticmethod
    def _bad_command(u, saturate):
        if saturate:
            raise ValueError(f'command must be 2 finite numbers [pitch_ref_deg, '
                             f'generator_torque_ref], got {u.tolist()}')
        raise ValueError(f'command must be 2 finite numbers, got {u.tolist()}')


@dataclass
class SimulationResult:
    """Trajectory returned by :func:`simulate`.

    Attributes
    ----------
    time : ndarray, shape (N + 1,)
        Sample times [s].
    states : ndarray, shape (N + 1, 8)
        State at each sample time.
    inputs : ndarray, shape (N, 2)
        Applied (saturated) command held over period k.
    wind_speed : ndarray, shape (N,)
        Wind held over period k [m/s].
    saturated : ndarray of bool, shape (N,)
        Whether command k was clipped.

    """

    time: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    wind_speed: np.ndarray
    saturated: np.ndarray


def simulate(model, x0, t_final, period, controller_fn, wind_fn, uncertainty=None,
             substeps=DEFAULT_SUBSTEPS, t0=0.0):
    """Closed-loop simulation with a sampled controller (offline studies, tests).

    At each sample time t_k = t0 + k * period the controller is called with the
    true state, its command and the wind v_w(t_k) are held over the period,
    and the plant is advanced with :class:`PlantSimulator`.

    Parameters
    ----------
    model : TurbineModel
    x0 : array_like, shape (8,)
        Initial state.
    t_final : float
        Duration [s]; must be a whole number of periods (to 1e-9).
    period : float
        Control period [s].
    controller_fn : callable
        ``controller_fn(t, x) -> array_like (2,)``; `x` is the true state
        (an output-feedback controller uses only ``x[0]``).
    wind_fn : callable
        ``wind_fn(t) -> float``, free-stream wind [m/s].
    uncertainty : Uncertainty, optional
    substeps : int, optional
        RK4 sub-steps per period.
    t0 : float, optional
        Start time [s].

    Returns
    -------
    SimulationResult

    """
    n_float = t_final / period
    n = int(round(n_float))
    if n < 1 or abs(n - n_float) > 1e-9 * max(1.0, n_float):
        raise ValueError(f't_final = {t_final} must be a positive whole number of '
                         f'periods ({period})')
    plant = PlantSimulator(model, x0, uncertainty=uncertainty, substeps=substeps, t0=t0)
    time = t0 + period * np.arange(n + 1)
    states = np.empty((n + 1, NSTATES))
    inputs = np.empty((n, NINPUTS))
    wind = np.empty(n)
    saturated = np.zeros(n, dtype=bool)
    states[0] = plant.state
    for k in range(n):
        t = time[k]
        v = float(wind_fn(t))
        u = controller_fn(t, states[k])
        states[k + 1] = plant.advance(u, v, period)
        plant.time = time[k + 1]  # no drift from repeated additions
        inputs[k] = plant.applied_command
        wind[k] = v
        saturated[k] = plant.command_saturated
    return SimulationResult(time, states, inputs, wind, saturated)

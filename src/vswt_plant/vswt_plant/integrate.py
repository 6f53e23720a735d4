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

from dataclasses import dataclass

import numpy as np

from .model import NINPUTS, NSTATES, saturate_command

__all__ = ['rk4_step', 'PlantSimulator', 'simulate', 'SimulationResult',
           'DEFAULT_SUBSTEPS']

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


class PlantSimulator:
    """Stateful plant: the turbine model advanced one control period at a time.

    This is the hot path of the plant node.  The state is kept as python
    floats and each RK4 sub-step evaluates a pure-float right-hand side
    (:meth:`TurbineModel._scalar_rhs`), which avoids numpy's per-call
    overhead on 8-element vectors.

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
        self._x = [float(v) for v in x0]
        self._rhs = model._scalar_rhs(uncertainty)
        self.applied_command = np.zeros(NINPUTS)
        self.command_saturated = False

    @property
    def state(self):
        """Current state, a new ``ndarray`` of shape (8,)."""
        return np.array(self._x)

    def reset(self, x0, t0=0.0):
        """Set the state and time."""
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (NSTATES,) or not np.all(np.isfinite(x0)):
            raise ValueError(f'x0 must be 8 finite numbers, got {x0.tolist()}')
        self._x = [float(v) for v in x0]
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
            State at the end of the period.

        Raises
        ------
        ValueError
            If `u` or `wind_speed` is not finite, or `period` <= 0.

        """
        if saturate:
            u, sat = saturate_command(u, self.model.params)
        else:
            u = np.asarray(u, dtype=float).reshape(-1)
            if u.shape != (NINPUTS,) or not np.all(np.isfinite(u)):
                raise ValueError(f'command must be 2 finite numbers, got {u.tolist()}')
            sat = False
        v = float(wind_speed)
        if not np.isfinite(v):
            raise ValueError(f'wind_speed = {wind_speed!r} must be finite')
        if not period > 0.0:
            raise ValueError(f'period = {period!r} must be > 0')
        self.applied_command = u
        self.command_saturated = sat
        u0, u1 = float(u[0]), float(u[1])
        rhs = self._rhs
        n = self.substeps
        h = float(period) / n
        hh = 0.5 * h
        h6 = h / 6.0
        x = self._x
        t0 = self.time
        for i in range(n):
            t = t0 + i * h
            k1 = rhs(t, x, u0, u1, v)
            k2 = rhs(t + hh, [a + hh * b for a, b in zip(x, k1)], u0, u1, v)
            k3 = rhs(t + hh, [a + hh * b for a, b in zip(x, k2)], u0, u1, v)
            k4 = rhs(t + h, [a + h * b for a, b in zip(x, k3)], u0, u1, v)
            x = [a + h6 * (b1 + 2.0 * (b2 + b3) + b4)
                 for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]
        self._x = x
        self.time = t0 + float(period)
        return np.array(x)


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

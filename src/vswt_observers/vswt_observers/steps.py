"""The per-step work of the observer nodes, without ROS: SMO, NFDO, wind estimator.

Each class is what its node (:mod:`.smo_node`, :mod:`.nfdo_node`,
:mod:`.wind_estimator_node`, all on :class:`.observer_node.ObserverNode`) and the ROS-free
engine (:mod:`vswt_bringup.engine`) step, on the float64 values a message carries: step
0 is :meth:`start` on the inputs of t_0, step k >= 1 is :meth:`advance` on the inputs of
t_k, of t_{k-1} and the command of t_{k-1} as the plant held it (:func:`held_command`).
"""

from __future__ import annotations

import math

import numpy as np

from vswt_common.config import ConfigError
from vswt_common.parameters import from_parameters
from vswt_plant.model import TurbineModel, saturate_command, saturate_scalar

from .nfdo import FrictionDisturbanceObserver, NfdoParameters
from .smo import SlidingModeObserver, SmoParameters
from .wind_estimator import WindEstimatorParameters, WindSpeedEstimator


def held_command(turbine, pitch_ref_deg: float, generator_torque_ref: float) -> np.ndarray:
    """Return the command of t_{k-1} as the plant held it: saturated exactly as the plant does.

    Raises ValueError (as :func:`~vswt_plant.model.saturate_command`) for a command that is
    not finite.
    """
    p0, p1 = float(pitch_ref_deg), float(generator_torque_ref)
    if not (math.isfinite(p0) and math.isfinite(p1)):
        saturate_command(np.array([p0, p1]), turbine)      # raises its one-line error
    s0, s1, _ = saturate_scalar(p0, p1, turbine)
    return np.array([s0, s1])


def estimate_fault(kind: str, stamp_ns: int, period_ns: int, estimate) -> str | None:
    """Return the fault reason of an estimate that is not finite (None when it is)."""
    if all(map(math.isfinite, estimate.tolist())):
        return None
    return (f'{kind}: estimate is not finite at step {stamp_ns // period_ns} '
            f'(t = {stamp_ns * 1e-9:.3f} s): {estimate.tolist()}')


def smo_from_setup(setup, period_s: float) -> SlidingModeObserver:
    """Return the :class:`SlidingModeObserver` the node's parameters describe."""
    settings = from_parameters(SmoParameters, setup.values)
    try:
        observer = settings.observer(TurbineModel(setup.turbine))
        observer.check_period(period_s)
    except ValueError as exc:
        raise ConfigError(f'smo: {exc}') from None
    return observer


class SmoStep:
    """The SMO of eq. (25): x_hat(t_k) from y(t_k), v(t_{k-1}), u(t_{k-1}).

    With ``disturbance_feedback`` it also takes the NFDO's T_hat_Fd of t_{k-1}.
    """

    kind = 'smo'

    def __init__(self, setup, period_s: float):
        self.observer = smo_from_setup(setup, period_s)
        self.period_s = period_s
        self.feedback = bool(from_parameters(SmoParameters, setup.values).disturbance_feedback)

    def start(self, rotor_speed: float) -> np.ndarray:
        """Return x_hat(0) (sigma_1 = y(0) - x_hat1(0) is :attr:`innovation`)."""
        self.observer.start(float(rotor_speed))
        return self.observer.state

    def advance(self, command: np.ndarray, wind_prev: float, rotor_speed: float,
                disturbance=None) -> np.ndarray:
        """Return x_hat(t_k), integrated over [t_{k-1}, t_k) with v and u of t_{k-1} held."""
        self.observer.advance(command, wind_prev, float(rotor_speed), self.period_s,
                              disturbance=None if disturbance is None else list(disturbance))
        return self.observer.state

    @property
    def innovation(self) -> float:
        """sigma_1 = y(t_k) - x_hat1(t_k) of the last step."""
        return float(self.observer.innovation)


def nfdo_from_setup(setup) -> FrictionDisturbanceObserver:
    """Return the :class:`FrictionDisturbanceObserver` the node's parameters describe."""
    settings = from_parameters(NfdoParameters, setup.values)
    try:
        return settings.observer(TurbineModel(setup.turbine))
    except ValueError as exc:
        raise ConfigError(f'nfdo: {exc}') from None


class NfdoStep:
    """The NFDO of eqs (41)-(42): T_hat_Fd(t_k) on the SMO's x_hat."""

    kind = 'nfdo'

    def __init__(self, setup, period_s: float):
        self.observer = nfdo_from_setup(setup)
        self.period_s = period_s

    def start(self, state_estimate: np.ndarray) -> np.ndarray:
        """Return T_hat_Fd(0) from x_hat(0)."""
        return self.observer.start(state_estimate)

    def advance(self, state_estimate: np.ndarray, command: np.ndarray,
                wind_prev: float) -> np.ndarray:
        """Return T_hat_Fd(t_k), x_hat interpolated linearly over [t_{k-1}, t_k)."""
        return self.observer.advance(state_estimate, command, wind_prev, self.period_s)


class WindEstimatorStep:
    """The rotor-effective wind estimate v_hat(t_k) from omega_r(t_k) and u(t_{k-1})."""

    kind = 'wind_estimator'

    def __init__(self, setup, period_s: float | None = None):
        params = from_parameters(WindEstimatorParameters, setup.values)
        try:
            self.estimator = WindSpeedEstimator(params, setup.turbine,
                                                setup.values['control_period'])
        except ValueError as exc:
            raise ConfigError(f'wind_estimator: {exc}') from None

    def start(self, rotor_speed: float) -> np.ndarray:
        """Return v_hat at t = 0: the measurement only."""
        return np.array([self.estimator.step(rotor_speed)])

    def advance(self, rotor_speed: float, command: np.ndarray) -> np.ndarray:
        """Return v_hat(t_k) from omega_r(t_k) and the held command of t_{k-1}."""
        return np.array([self.estimator.step(rotor_speed, float(command[0]),
                                             float(command[1]))])

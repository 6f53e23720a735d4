"""NFDO node: the friction and disturbance observer of eqs (41)-(42), stepped in lockstep.

It runs on the SMO's estimate x_hat (the plant exposes nothing else): inputs are the
``/state_estimate`` and ``/wind`` of step t_k and, for k >= 1, the ``/command`` of
t_{k-1} (held by the plant over [t_{k-1}, t_k), saturated here as the plant does). It
never reads ``/truth/*``.

Step k: at k = 0 set X(0) = T_hat_0 - Gamma(x_hat(0)) and publish T_hat_0; at k >= 1
integrate X from t_{k-1} to t_k with x_hat interpolated linearly between the two
estimates (:meth:`FrictionDisturbanceObserver.advance`) and publish
``/disturbance_estimate`` stamped t_k: the 8 components of T_hat_Fd = X + Gamma(x_hat)
and their Euclidean norm; then acknowledge the step.
"""

import math

import numpy as np
from rclpy.node import Node

from vswt_common import topics
from vswt_common.config import ConfigError
from vswt_common.lockstep import LockstepMixin, NodeSetup, StampedInputs, ns_to_stamp, \
    run_standalone, sim_time_overrides, stamp_to_ns
from vswt_interfaces.msg import Command, DisturbanceEstimate, StateEstimate, Wind
from vswt_plant.model import TurbineModel, saturate_command

from .nfdo import FrictionDisturbanceObserver

_STATE_FIELDS = ('rotor_speed', 'generator_speed', 'shaft_twist', 'tower_displacement',
                 'tower_velocity', 'pitch_deg', 'pitch_rate_deg', 'generator_torque')


def state_from_message(msg: StateEstimate) -> np.ndarray:
    """x_hat of a StateEstimate, in the order of eq. (22)."""
    return np.array([getattr(msg, f) for f in _STATE_FIELDS], dtype=float)


def observer_from_setup(setup: NodeSetup) -> FrictionDisturbanceObserver:
    """The :class:`FrictionDisturbanceObserver` the node's parameters describe."""
    v = setup.values
    try:
        return FrictionDisturbanceObserver(
            TurbineModel(setup.turbine), gamma_gain=v['gamma_gain'],
            gamma_offset=v['gamma_offset'], initial_estimate=v['initial_estimate'],
            substeps=v['substeps'], wind_input=v['wind_input'])
    except ValueError as exc:
        raise ConfigError(f'nfdo: {exc}') from None


class NfdoNode(LockstepMixin, Node):
    """Publishes ``/disturbance_estimate``; consumes ``/state_estimate``, ``/wind``,
    ``/command``."""

    def __init__(self, setup: NodeSetup, name: str = 'nfdo'):
        Node.__init__(self, name, **sim_time_overrides())
        self.init_lockstep(setup)
        self.turbine = setup.turbine
        self.period_s = self.period_ns * 1e-9
        self.observer = observer_from_setup(setup)
        self._inputs = StampedInputs(('state_estimate', 'wind', 'command'))
        self._next_ns = 0
        self._wind_prev = math.nan
        self._pub = self.step_publisher(DisturbanceEstimate, topics.DISTURBANCE_ESTIMATE)
        self._msg = DisturbanceEstimate()
        self.step_subscription(StateEstimate, topics.STATE_ESTIMATE,
                               self._callback('state_estimate'))
        self.step_subscription(Wind, topics.WIND, self._callback('wind'))
        self.step_subscription(Command, topics.COMMAND, self._callback('command'))

    def _callback(self, key):
        def callback(msg):
            self._inputs.put(key, stamp_to_ns(msg.header.stamp), msg)
            self._advance_pipeline()
        return callback

    def _ready(self, stamp: int, prev: int) -> bool:
        get = self._inputs.get
        if get(stamp, 'state_estimate') is None or get(stamp, 'wind') is None:
            return False
        return stamp == 0 or get(prev, 'command') is not None

    def _advance_pipeline(self) -> None:
        while not self.finished:
            stamp = self._next_ns
            prev = stamp - self.period_ns
            if not self._ready(stamp, prev):
                return
            got = self._inputs.take(stamp, ('state_estimate', 'wind'))
            x_hat = state_from_message(got['state_estimate'])
            if stamp == 0:
                estimate = self.observer.start(x_hat)
            else:
                cmd = self._inputs.take(prev, ('command',))['command']
                u, _ = saturate_command(
                    np.array([cmd.pitch_ref_deg, cmd.generator_torque_ref], dtype=float),
                    self.turbine)
                estimate = self.observer.advance(x_hat, u, self._wind_prev, self.period_s)
                self._inputs.drop_before(stamp)
            self._wind_prev = float(got['wind'].wind_speed)
            if not np.all(np.isfinite(estimate)):
                self.fault(stamp, f'nfdo: estimate is not finite at step '
                                  f'{stamp // self.period_ns} (t = {stamp * 1e-9:.3f} s): '
                                  f'{estimate.tolist()}')
                return
            msg = self._msg
            ns_to_stamp(stamp, msg.header.stamp)
            msg.disturbance = [float(v) for v in estimate]
            msg.norm = float(np.linalg.norm(estimate))
            self.publish_counted(self._pub, msg)
            self._next_ns = stamp + self.period_ns
            self.step_done(stamp)


def main(argv=None):
    raise SystemExit(run_standalone('vswt-nfdo', 'nfdo', NfdoNode, argv))


if __name__ == '__main__':
    main()

"""SMO node: the sliding mode observer of eq. (25), stepped in lockstep.

Inputs (matched by header stamp, never by arrival): ``/rotor_speed`` and ``/wind`` of
step t_k and, for k >= 1, the ``/command`` of t_{k-1}, the command the plant held over
[t_{k-1}, t_k) (saturated here to the actuator limits exactly as the plant does). With
``disturbance_feedback`` it also needs the ``/disturbance_estimate`` of t_{k-1}. It never
reads ``/truth/*``.

Step k: at k = 0 publish x_hat(0) with sigma_1 = y(0) - x_hat1(0); at k >= 1 integrate
x_hat from t_{k-1} to t_k (:meth:`SlidingModeObserver.advance`, wind v(t_{k-1}) and
command u(t_{k-1}) held) and publish ``/state_estimate`` stamped t_k with the innovation
sigma_1 = y(t_k) - x_hat1(t_k); then acknowledge the step. A non-finite estimate stops
the run with a fault.
"""

import math

import numpy as np
from rclpy.node import Node

from vswt_common import topics
from vswt_common.config import ConfigError
from vswt_common.lockstep import LockstepMixin, NodeSetup, StampedInputs, ns_to_stamp, \
    run_standalone, sim_time_overrides, stamp_to_ns
from vswt_interfaces.msg import Command, DisturbanceEstimate, RotorSpeed, StateEstimate, Wind
from vswt_plant.model import TurbineModel, saturate_command

from .smo import SlidingModeObserver


def observer_from_setup(setup: NodeSetup, period_s: float) -> SlidingModeObserver:
    """The :class:`SlidingModeObserver` the node's parameters describe."""
    v = setup.values
    try:
        observer = SlidingModeObserver(
            TurbineModel(setup.turbine), v['initial_state'], v['alpha'], v['switching_gain'],
            switching=v['switching'], boundary_layer=v['boundary_layer'],
            injection=v['injection'], substeps=v['substeps'], wind_input=v['wind_input'])
        observer.check_period(period_s)
    except ValueError as exc:
        raise ConfigError(f'smo: {exc}') from None
    return observer


class SmoNode(LockstepMixin, Node):
    """Publishes ``/state_estimate``; consumes ``/rotor_speed``, ``/wind``, ``/command``."""

    def __init__(self, setup: NodeSetup, name: str = 'smo'):
        Node.__init__(self, name, **sim_time_overrides())
        self.init_lockstep(setup)
        self.turbine = setup.turbine
        self.period_s = self.period_ns * 1e-9
        self.observer = observer_from_setup(setup, self.period_s)
        self.feedback = bool(self.params['disturbance_feedback'])
        self._inputs = StampedInputs(('rotor_speed', 'wind', 'command', 'disturbance'))
        self._next_ns = 0
        self._wind_prev = math.nan
        self._pub = self.step_publisher(StateEstimate, topics.STATE_ESTIMATE)
        self._msg = StateEstimate()
        self.step_subscription(RotorSpeed, topics.ROTOR_SPEED, self._callback('rotor_speed'))
        self.step_subscription(Wind, topics.WIND, self._callback('wind'))
        self.step_subscription(Command, topics.COMMAND, self._callback('command'))
        if self.feedback:
            self.step_subscription(DisturbanceEstimate, topics.DISTURBANCE_ESTIMATE,
                                   self._callback('disturbance'))

    def _callback(self, key):
        def callback(msg):
            self._inputs.put(key, stamp_to_ns(msg.header.stamp), msg)
            self._advance_pipeline()
        return callback

    def _ready(self, stamp: int, prev: int) -> bool:
        get = self._inputs.get
        if get(stamp, 'rotor_speed') is None or get(stamp, 'wind') is None:
            return False
        if stamp == 0:
            return True
        return get(prev, 'command') is not None and \
            (not self.feedback or get(prev, 'disturbance') is not None)

    def _advance_pipeline(self) -> None:
        while not self.finished:
            stamp = self._next_ns
            prev = stamp - self.period_ns
            if not self._ready(stamp, prev):
                return
            got = self._inputs.take(stamp, ('rotor_speed', 'wind'))
            y = float(got['rotor_speed'].rotor_speed)
            if stamp == 0:
                self.observer.start(y)
            else:
                cmd = self._inputs.take(prev, ('command',))['command']
                u, _ = saturate_command(
                    np.array([cmd.pitch_ref_deg, cmd.generator_torque_ref], dtype=float),
                    self.turbine)
                dist = None
                if self.feedback:
                    dist = list(self._inputs.take(prev, ('disturbance',))['disturbance']
                                .disturbance)
                self.observer.advance(u, self._wind_prev, y, self.period_s, disturbance=dist)
                self._inputs.drop_before(stamp)
            self._wind_prev = float(got['wind'].wind_speed)
            x_hat = self.observer.state
            if not np.all(np.isfinite(x_hat)):
                self.fault(stamp, f'smo: estimate is not finite at step '
                                  f'{stamp // self.period_ns} (t = {stamp * 1e-9:.3f} s): '
                                  f'{x_hat.tolist()}')
                return
            self._publish(stamp, x_hat)
            self._next_ns = stamp + self.period_ns
            self.step_done(stamp)

    def _publish(self, stamp_ns: int, x_hat) -> None:
        msg = self._msg
        ns_to_stamp(stamp_ns, msg.header.stamp)
        (msg.rotor_speed, msg.generator_speed, msg.shaft_twist, msg.tower_displacement,
         msg.tower_velocity, msg.pitch_deg, msg.pitch_rate_deg,
         msg.generator_torque) = (float(v) for v in x_hat)
        msg.innovation = float(self.observer.innovation)
        self.publish_counted(self._pub, msg)


def main(argv=None):
    raise SystemExit(run_standalone('vswt-smo', 'smo', SmoNode, argv))


if __name__ == '__main__':
    main()

"""SMO node: the sliding mode observer of eq. (25), stepped in lockstep.

Inputs (matched by header stamp, never by arrival): ``/rotor_speed`` and ``/wind`` of
step t_k and, for k >= 1, the ``/command`` of t_{k-1}, the command the plant held over
[t_{k-1}, t_k) (saturated here to the actuator limits exactly as the plant does). With
``disturbance_feedback`` it also needs the ``/disturbance_estimate`` of t_{k-1}. It never
reads ``/truth/*``.

Step k: at k = 0 publish x_hat(0) with sigma_1 = y(0) - x_hat1(0); at k >= 1 integrate
x_hat from t_{k-1} to t_k (:meth:`SlidingModeObserver.advance`, wind v(t_{k-1}) and
command u(t_{k-1}) held) and publish ``/state_estimate`` stamped t_k with the innovation
sigma_1 = y(t_k) - x_hat1(t_k). A non-finite estimate stops
the run with a fault.
"""

from vswt_common import topics
from vswt_common.lockstep import NodeSetup, ns_to_stamp
from vswt_common.runner import run_standalone
from vswt_interfaces.msg import Command, DisturbanceEstimate, RotorSpeed, StateEstimate, Wind

from .observer_node import ObserverNode
from .steps import SmoStep


class SmoNode(ObserverNode):
    """Publishes ``/state_estimate``; consumes ``/rotor_speed``, ``/wind``, ``/command``."""

    kind = 'smo'

    def __init__(self, setup: NodeSetup, name: str = 'smo'):
        super().__init__(setup, name)
        self.smo = SmoStep(setup, self.period_s)
        self.observer = self.smo.observer
        self.feedback = self.smo.feedback
        self._pub = self.step_publisher(StateEstimate, topics.STATE_ESTIMATE)
        self._msg = StateEstimate()
        previous = {'command': (Command, topics.COMMAND)}
        if self.feedback:
            previous['disturbance'] = (DisturbanceEstimate, topics.DISTURBANCE_ESTIMATE)
        self.subscribe_inputs({'rotor_speed': (RotorSpeed, topics.ROTOR_SPEED),
                               'wind': (Wind, topics.WIND)}, previous)

    def start(self, now):
        """Estimate at t = 0 from the inputs of t_0."""
        return self.smo.start(now['rotor_speed'].rotor_speed)

    def advance(self, now, before, command):
        """Estimate at t_k from the inputs of t_k, of t_{k-1} and the saturated command."""
        dist = before['disturbance'].disturbance if self.feedback else None
        return self.smo.advance(command, self.wind_prev, now['rotor_speed'].rotor_speed, dist)

    def publish_estimate(self, stamp_ns, x_hat):
        """Publish the estimate of step ``stamp_ns`` (with ``publish_step``)."""
        msg = self._msg
        ns_to_stamp(stamp_ns, msg.header.stamp)
        (msg.rotor_speed, msg.generator_speed, msg.shaft_twist, msg.tower_displacement,
         msg.tower_velocity, msg.pitch_deg, msg.pitch_rate_deg,
         msg.generator_torque) = (float(v) for v in x_hat)
        msg.innovation = self.smo.innovation
        self.publish_step(self._pub, msg, stamp_ns)


def main(argv=None):
    """Run the SMO node (console script)."""
    raise SystemExit(run_standalone('vswt-smo', 'smo', SmoNode, argv))


if __name__ == '__main__':
    main()

"""NFDO node: the friction and disturbance observer of eqs (41)-(42), stepped in lockstep.

It runs on the SMO's estimate x_hat (the plant exposes nothing else): inputs are the
``/state_estimate`` and ``/wind`` of step t_k and, for k >= 1, the ``/command`` of
t_{k-1} (held by the plant over [t_{k-1}, t_k), saturated here as the plant does). It
never reads ``/truth/*``.

Step k: at k = 0 set X(0) = T_hat_0 - Gamma(x_hat(0)) and publish T_hat_0; at k >= 1
integrate X from t_{k-1} to t_k with x_hat interpolated linearly between the two
estimates (:meth:`FrictionDisturbanceObserver.advance`) and publish
``/disturbance_estimate`` stamped t_k: the 8 components of T_hat_Fd = X + Gamma(x_hat)
and their Euclidean norm.
"""

import numpy as np

from vswt_common import topics
from vswt_common.lockstep import NodeSetup, ns_to_stamp
from vswt_common.runner import run_standalone
from vswt_common.state import state_from_message
from vswt_interfaces.msg import Command, DisturbanceEstimate, StateEstimate, Wind

from .observer_node import ObserverNode
from .steps import NfdoStep


class NfdoNode(ObserverNode):
    """Publishes ``/disturbance_estimate``.

    Consumes ``/state_estimate``, ``/wind``, ``/command``.
    """

    kind = 'nfdo'

    def __init__(self, setup: NodeSetup, name: str = 'nfdo'):
        super().__init__(setup, name)
        self.nfdo = NfdoStep(setup, self.period_s)
        self.observer = self.nfdo.observer
        self._pub = self.step_publisher(DisturbanceEstimate, topics.DISTURBANCE_ESTIMATE)
        self._msg = DisturbanceEstimate()
        self.subscribe_inputs({'state_estimate': (StateEstimate, topics.STATE_ESTIMATE),
                               'wind': (Wind, topics.WIND)},
                              {'command': (Command, topics.COMMAND)})

    def start(self, now):
        """Estimate at t = 0 from the inputs of t_0."""
        return self.nfdo.start(state_from_message(now['state_estimate']))

    def advance(self, now, before, command):
        """Estimate at t_k from the inputs of t_k, of t_{k-1} and the saturated command."""
        return self.nfdo.advance(state_from_message(now['state_estimate']), command,
                                 self.wind_prev)

    def publish_estimate(self, stamp_ns, estimate):
        """Publish the estimate of step ``stamp_ns`` (with ``publish_step``)."""
        msg = self._msg
        ns_to_stamp(stamp_ns, msg.header.stamp)
        msg.disturbance = [float(v) for v in estimate]
        msg.norm = float(np.linalg.norm(estimate))
        self.publish_step(self._pub, msg, stamp_ns)


def main(argv=None):
    """Run the NFDO node (console script)."""
    raise SystemExit(run_standalone('vswt-nfdo', 'nfdo', NfdoNode, argv))


if __name__ == '__main__':
    main()

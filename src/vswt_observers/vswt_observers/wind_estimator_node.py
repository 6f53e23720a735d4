"""Wind-estimator node: the rotor-effective wind estimate of each step, published as ``/wind``.

Used when the scenario says ``wind_measurement: estimator``. A control-side node: its inputs
are the measured ``/rotor_speed`` of step t_k and, for k >= 1, the ``/command`` of t_{k-1}
(held by the plant over [t_{k-1}, t_k), saturated as the plant does); it never reads
``/truth/*``. Each step it runs :class:`vswt_observers.wind_estimator.WindSpeedEstimator`
(ROSCO's EKF on eq. 3's rotor) and publishes v_hat on ``/wind`` stamped t_k for the
controllers and observers, then acknowledges the step. Parameters: ``wind_estimator.*``
(config/wind_measurement.yaml; docs/wind_measurement.md).
"""

from vswt_common import topics
from vswt_common.lockstep import NodeSetup, ns_to_stamp
from vswt_common.runner import run_standalone
from vswt_interfaces.msg import Command, RotorSpeed, Wind

from .observer_node import ObserverNode
from .steps import WindEstimatorStep


class WindEstimatorNode(ObserverNode):
    """Publishes ``/wind`` (the estimate); consumes ``/rotor_speed`` and ``/command``."""

    kind = 'wind_estimator'

    def __init__(self, setup: NodeSetup, name: str = 'wind_estimator'):
        self.core = WindEstimatorStep(setup)
        self.estimator = self.core.estimator
        super().__init__(setup, name)
        self._pub = self.step_publisher(Wind, topics.WIND)
        self._msg = Wind()
        self.subscribe_inputs({'rotor_speed': (RotorSpeed, topics.ROTOR_SPEED)},
                              {'command': (Command, topics.COMMAND)})

    def start(self, now):
        """Estimate at t = 0: the measurement only."""
        return self.core.start(now['rotor_speed'].rotor_speed)

    def advance(self, now, before, command):
        """Estimate at t_k from omega_r(t_k) and the saturated command of t_{k-1}."""
        return self.core.advance(now['rotor_speed'].rotor_speed, command)

    def publish_estimate(self, stamp_ns, estimate):
        """Publish v_hat of step ``stamp_ns`` on ``/wind`` (with ``publish_step``)."""
        msg = self._msg
        ns_to_stamp(stamp_ns, msg.header.stamp)
        msg.wind_speed = msg.hub_wind_speed = float(estimate[0])   # one value: the estimate
        self.publish_step(self._pub, msg, stamp_ns)


def main(argv=None):
    """Run the wind-estimator node (console script)."""
    raise SystemExit(run_standalone('vswt-wind-estimator', 'wind_estimator',
                                    WindEstimatorNode, argv))


if __name__ == '__main__':
    main()

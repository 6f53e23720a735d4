"""Wind node: publishes the wind of each simulation step.

Driven by ``/clock``: for every clock tick ``t_k`` it publishes one ``vswt_interfaces/Wind``
stamped ``t_k`` on ``/truth/wind``, the ground truth the plant holds over the control
period (zero-order hold): ``wind_speed`` the v_w(t_k) the plant feels (the rotor-effective
wind, or the hub point's with ``plant_wind: hub_point``; :class:`vswt_wind.steps.WindStep`)
and ``hub_wind_speed`` the hub point's. With ``publish_control_wind`` (the scenario's
``wind_measurement: true``, the paper's idealisation: the control side knows what the rotor
feels) the same message goes to ``/wind`` for the control side.
"""

from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from vswt_common import topics
from vswt_common.lockstep import (
    LockstepMixin,
    NodeSetup,
    ns_to_stamp,
    sim_time_overrides,
    stamp_to_ns,
)
from vswt_common.runner import run_standalone
from vswt_interfaces.msg import Wind

from .steps import WindStep


class WindNode(LockstepMixin, Node):
    """Publishes ``/wind`` once per ``/clock`` tick."""

    def __init__(self, setup: NodeSetup, name: str = 'wind'):
        Node.__init__(self, name, **sim_time_overrides())
        self.wind = WindStep(setup)
        self.profile = self.wind.profile
        self.init_lockstep(setup)
        self._truth_pub = self.step_publisher(Wind, topics.TRUE_WIND)
        self._pub = (self.step_publisher(Wind, topics.WIND)
                     if self.wind.publish_control_wind else None)
        self._msg = Wind()
        self.step_subscription(Clock, topics.CLOCK, self._on_clock)

    def _on_clock(self, msg: Clock) -> None:
        stamp_ns = stamp_to_ns(msg.clock)
        out = self._msg
        ns_to_stamp(stamp_ns, out.header.stamp)
        out.wind_speed, out.hub_wind_speed = self.wind.speeds(stamp_ns)
        self.publish_step(self._truth_pub, out, stamp_ns)
        if self._pub is not None:
            self.publish_step(self._pub, out, stamp_ns)


def main(argv=None):
    """Run the wind node (console script)."""
    raise SystemExit(run_standalone('vswt-wind', 'wind', WindNode, argv))


if __name__ == '__main__':
    main()

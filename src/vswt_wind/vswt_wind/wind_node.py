"""Wind node: publishes the hub-height wind speed of each simulation step.

Driven by ``/clock``: for every clock tick ``t_k`` it publishes one ``vswt_interfaces/Wind``
stamped ``t_k`` with ``v_w(t_k)`` from the configured profile (see
:mod:`vswt_wind.profiles`). The plant holds this value over
the control period (zero-order hold).
"""

from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from vswt_common import topics
from vswt_common.config import ConfigError, sub_mapping
from vswt_common.lockstep import (
    LockstepMixin,
    NodeSetup,
    ns_to_stamp,
    sim_time_overrides,
    stamp_to_ns,
)
from vswt_common.runner import run_standalone
from vswt_interfaces.msg import Wind

from .profiles import make_profile


def profile_from_setup(setup: NodeSetup):
    """Return the wind profile named by the node's ``profile`` parameter."""
    name = setup.values['profile']
    try:
        return make_profile(name, sub_mapping(setup.values, name))
    except ValueError as exc:
        raise ConfigError(f'wind.{name}: {exc}') from None


class WindNode(LockstepMixin, Node):
    """Publishes ``/wind`` once per ``/clock`` tick."""

    def __init__(self, setup: NodeSetup, name: str = 'wind'):
        Node.__init__(self, name, **sim_time_overrides())
        self.profile = profile_from_setup(setup)
        self.init_lockstep(setup)
        self._pub = self.step_publisher(Wind, topics.WIND)
        self._msg = Wind()
        self.step_subscription(Clock, topics.CLOCK, self._on_clock)

    def _on_clock(self, msg: Clock) -> None:
        stamp_ns = stamp_to_ns(msg.clock)
        out = self._msg
        ns_to_stamp(stamp_ns, out.header.stamp)
        out.wind_speed = float(self.profile(stamp_ns * 1e-9))
        self.publish_step(self._pub, out, stamp_ns)


def main(argv=None):
    """Run the wind node (console script)."""
    raise SystemExit(run_standalone('vswt-wind', 'wind', WindNode, argv))


if __name__ == '__main__':
    main()

"""Anemometer node: the nacelle anemometer's reading of each step, published as ``/wind``.

Used when the scenario says ``wind_measurement: anemometer``. It is a turbine sensor, on the
plant's side of the graph: for step t_k it takes the plant's ``/truth/plant_state`` stamped
t_k (the relative wind v_w - d(xi)/dt of eq. 14 at the nacelle, the rotor speed and the
pitch that set the rotor's induction), steps :class:`vswt_plant.anemometer.NacelleAnemometer`
and publishes the reading on ``/wind`` stamped t_k for the control side, then acknowledges
the step. Its parameters are ``anemometer.*`` (config/wind_measurement.yaml, the single
source of their values; docs/wind_measurement.md).
"""

from rclpy.node import Node

from vswt_common import topics
from vswt_common.lockstep import (
    LockstepMixin,
    NodeSetup,
    ns_to_stamp,
    sim_time_overrides,
    stamp_to_ns,
)
from vswt_common.runner import run_standalone
from vswt_interfaces.msg import PlantState, Wind

from .steps import AnemometerStep


class AnemometerNode(LockstepMixin, Node):
    """Publishes ``/wind`` (the reading); consumes ``/truth/plant_state``."""

    def __init__(self, setup: NodeSetup, name: str = 'anemometer'):
        Node.__init__(self, name, **sim_time_overrides())
        self.sensor = AnemometerStep(setup)
        self.init_lockstep(setup)
        self._pub = self.step_publisher(Wind, topics.WIND)
        self._msg = Wind()
        self._next_ns = 0
        self.step_subscription(PlantState, topics.PLANT_STATE, self._on_state)

    def _on_state(self, msg: PlantState) -> None:
        stamp_ns = stamp_to_ns(msg.header.stamp)
        if stamp_ns != self._next_ns or self.finished:
            return                          # a repeat (transient-local) or out of order
        reading = self.sensor.step(msg.relative_wind_speed, msg.rotor_speed, msg.pitch_deg)
        out = self._msg
        ns_to_stamp(stamp_ns, out.header.stamp)
        out.wind_speed = reading
        self._next_ns = stamp_ns + self.period_ns
        self.publish_step(self._pub, out, stamp_ns)


def main(argv=None):
    """Run the anemometer node (console script)."""
    raise SystemExit(run_standalone('vswt-anemometer', 'anemometer', AnemometerNode, argv))


if __name__ == '__main__':
    main()

"""Anemometer node: the nacelle anemometer's reading of each step, published as ``/wind``.

Used when the scenario says ``wind_measurement: anemometer``. It is a turbine sensor, on the
plant's side of the graph: for step t_k it takes the wind node's ``/truth/wind`` and
the plant's ``/truth/plant_state`` stamped t_k (the hub point's wind less the tower's
d(xi)/dt, eq. 14, at the nacelle; the rotor speed and the pitch that set the rotor's
induction), steps :class:`vswt_plant.anemometer.NacelleAnemometer` and publishes the reading
on ``/wind`` stamped t_k for the control side (both fields of the message carry it).
The cups sit at the hub point, so they see the hub point's wind, not the rotor-effective
wind the plant feels (docs/rotor_wind.md). Its parameters are ``anemometer.*``
(config/wind_measurement.yaml, the single source of their values; docs/wind_measurement.md).
"""

from rclpy.node import Node

from vswt_common import topics
from vswt_common.lockstep import (
    LockstepMixin,
    NodeSetup,
    StampedInputs,
    ns_to_stamp,
    sim_time_overrides,
    stamp_to_ns,
)
from vswt_common.runner import run_standalone
from vswt_interfaces.msg import PlantState, Wind

from .steps import AnemometerStep


class AnemometerNode(LockstepMixin, Node):
    """Publishes ``/wind`` (the reading); consumes ``/truth/wind`` and ``/truth/plant_state``."""

    def __init__(self, setup: NodeSetup, name: str = 'anemometer'):
        Node.__init__(self, name, **sim_time_overrides())
        self.sensor = AnemometerStep(setup)
        self.init_lockstep(setup)
        self._pub = self.step_publisher(Wind, topics.WIND)
        self._msg = Wind()
        self._next_ns = 0
        self._inputs = StampedInputs(('wind', 'state'))
        self.step_subscription(Wind, topics.TRUE_WIND, lambda m: self._on_input('wind', m))
        self.step_subscription(PlantState, topics.PLANT_STATE,
                               lambda m: self._on_input('state', m))

    def _on_input(self, name: str, msg) -> None:
        stamp_ns = stamp_to_ns(msg.header.stamp)
        if stamp_ns < self._next_ns or self.finished:
            return                          # a repeat (transient-local) or out of order
        self._inputs.put(name, stamp_ns, msg)
        now = self._inputs.take(self._next_ns)
        while now is not None:
            self._step(self._next_ns, now['wind'], now['state'])
            now = self._inputs.take(self._next_ns)

    def _step(self, stamp_ns: int, wind, state) -> None:
        reading = self.sensor.step_hub(wind.hub_wind_speed, state.tower_velocity,
                                       state.rotor_speed, state.pitch_deg)
        out = self._msg
        ns_to_stamp(stamp_ns, out.header.stamp)
        out.wind_speed = out.hub_wind_speed = reading
        self._next_ns = stamp_ns + self.period_ns
        self._inputs.drop_before(self._next_ns)
        self.publish_step(self._pub, out, stamp_ns)


def main(argv=None):
    """Run the anemometer node (console script)."""
    raise SystemExit(run_standalone('vswt-anemometer', 'anemometer', AnemometerNode, argv))


if __name__ == '__main__':
    main()

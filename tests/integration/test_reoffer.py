"""A re-offered start-up step: vswt nodes drop the repeat and send their outputs again.

The clock publishes ``/clock`` of steps 0 and 1 again when the start makes no progress
(a sample lost before a volatile match completed, see docs/architecture.md). In one
process, without DDS delivery: the nodes' subscription callbacks are called directly and
their publishers' ``publish`` is replaced by a list.
"""

import pytest
from helpers import ROOT

PERIOD_NS = 10_000_000


@pytest.fixture(scope='module')
def ros():
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    yield
    rclpy.shutdown()


def _setup(name):
    from vswt_common.config import load_params_file
    from vswt_common.lockstep import NodeSetup
    files = [ROOT / 'config' / 'turbine.yaml', ROOT / 'config' / 'scenarios' / 'region2.yaml']
    return NodeSetup(name, [load_params_file(str(f)) for f in files])


def _callback(node, topic):
    (sub,) = [s for s in node.subscriptions if s.topic_name == topic]
    return sub.callback


def _capture(node, *publishers):
    """Replace the publishers' ``publish``: ``[(topic, step, message, copy of it)]``."""
    import copy
    sent = []

    def record(msg, topic):
        step = (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec) // PERIOD_NS
        sent.append((topic, step, msg, copy.deepcopy(msg)))

    for pub in publishers:
        pub.publish = lambda msg, topic=pub.topic_name: record(msg, topic)
    return sent


def _stamp(msg, k):
    stamp = msg.clock if hasattr(msg, 'clock') else msg.header.stamp
    stamp.sec, stamp.nanosec = divmod(k * PERIOD_NS, 1_000_000_000)
    return msg


def test_wind_answers_a_repeated_start_step_with_the_same_message(ros):
    from rosgraph_msgs.msg import Clock

    from vswt_wind.wind_node import WindNode
    node = WindNode(_setup('wind'))
    try:
        sent = _capture(node, node._pub)
        on_clock = _callback(node, '/clock')
        for k in (0, 0, 1, 1, 2, 2):
            on_clock(_stamp(Clock(), k))
        assert [k for _t, k, _m, _c in sent] == [0, 0, 1, 1, 2]   # 0, 1 again; 2 dropped
        assert sent[0][3] == sent[1][3]           # the same content ...
        assert sent[1][2] is not sent[0][2]       # ... from a kept copy, not the reused one
    finally:
        node.destroy_node()


def test_plant_answers_a_repeated_wind_but_never_a_repeated_command(ros):
    from vswt_interfaces.msg import Command, Wind
    from vswt_plant.plant_node import PlantNode
    node = PlantNode(_setup('plant'))
    try:
        sent = _capture(node, node._speed_pub, node._truth_pub)
        on_wind, on_command = _callback(node, '/truth/wind'), _callback(node, '/command')
        wind = _stamp(Wind(), 0)
        wind.wind_speed = 7.0
        on_wind(wind)
        assert [(t, k) for t, k, _m, _c in sent] == [('/rotor_speed', 0),
                                                     ('/truth/plant_state', 0)]
        command = _stamp(Command(), 0)
        on_command(command)
        state = node.sim.state.tolist()
        on_command(command)                       # a repeat: not integrated twice, no answer
        assert node.sim.state.tolist() == state and len(sent) == 2
        on_wind(_stamp(Wind(wind_speed=7.0), 0))  # a repeat of an input: answered again
        assert [(t, k) for t, k, _m, _c in sent[2:]] == [('/rotor_speed', 0),
                                                         ('/truth/plant_state', 0)]
        assert sent[2][3] == sent[0][3] and sent[3][3] == sent[1][3]
        on_wind(_stamp(Wind(wind_speed=7.0), 1))  # the next step goes on from one integration
        assert sent[4][1] == 1 and sent[4][3].rotor_speed == state[0]
    finally:
        node.destroy_node()

"""A re-offered start-up step: vswt nodes drop the repeat and send their outputs again.

The clock publishes ``/clock`` of steps 0 and 1 again when the start makes no progress
(a sample lost before a volatile match completed, see docs/architecture.md). In one
process, without DDS delivery: the nodes' subscription callbacks are called directly and
their publishers' ``publish`` is replaced by a list.
"""

import pytest

from conftest import ROOT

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
    sent = []
    for pub in publishers:
        pub.publish = lambda msg, topic=pub.topic_name: sent.append((topic, msg))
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
        stamps = [m.header.stamp.nanosec // PERIOD_NS for _t, m in sent]
        assert stamps == [0, 0, 1, 1, 2]          # steps 0 and 1 answered again, 2 dropped
        assert sent[0][1].wind_speed == sent[1][1].wind_speed
        assert sent[0][1] is not sent[1][1]       # a kept copy, not the reused message
    finally:
        node.destroy_node()


def test_plant_answers_a_repeated_wind_but_never_a_repeated_command(ros):
    from vswt_interfaces.msg import Command, Wind
    from vswt_plant.plant_node import PlantNode
    node = PlantNode(_setup('plant'))
    try:
        sent = _capture(node, node._speed_pub, node._truth_pub)
        on_wind, on_command = _callback(node, '/wind'), _callback(node, '/command')
        wind = _stamp(Wind(), 0)
        wind.wind_speed = 7.0
        on_wind(wind)
        assert [t for t, _m in sent] == ['/rotor_speed', '/truth/plant_state']
        command = _stamp(Command(), 0)
        on_command(command)
        state = node.sim.state.tolist()
        on_command(command)                       # a repeat: not integrated twice, no answer
        assert node.sim.state.tolist() == state and len(sent) == 2
        on_wind(_stamp(Wind(wind_speed=7.0), 0))  # a repeat of an input: answered again
        assert [t for t, _m in sent[2:]] == ['/rotor_speed', '/truth/plant_state']
        assert sent[2][1].rotor_speed == sent[0][1].rotor_speed
        on_wind(_stamp(Wind(wind_speed=7.0), 1))  # the next step goes on from one integration
        assert sent[4][1].rotor_speed == state[0]
    finally:
        node.destroy_node()

"""The clock's next step: the gate message at the clock, or in the recorder's status.

A gate message (``/command`` of step k) can reach the recorder and not the clock: its
writer died before DDS repaired the clock's loss. The recorder's 2 Hz status, which counts
the steps it holds per topic, then starts step k + 1 all the same, so the run stops at the
step a node really did not finish. In one process, without DDS delivery: the clock's
subscription callbacks are called directly and its ``/clock`` publisher is replaced by a
list.
"""

import pytest
from helpers import ROOT

PERIOD_NS = 10_000_000
STEP_TOPICS = ['/wind', '/truth/wind', '/rotor_speed', '/truth/plant_state', '/command']


@pytest.fixture(scope='module')
def ros():
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    yield
    rclpy.shutdown()


@pytest.fixture
def clock(ros):
    from vswt_bringup.clock_node import ClockNode
    from vswt_common.config import ParamsFile, load_params_file
    from vswt_common.lockstep import NodeSetup
    files = [ROOT / 'config' / 'turbine.yaml', ROOT / 'config' / 'scenarios' / 'region2.yaml']
    wiring = ParamsFile('wiring', {'clock': {
        'gate_topic': '/command', 'recorder': 'recorder', 'step_topics': STEP_TOPICS,
        'progress': False, 'horizon': 1.0}})
    node = ClockNode(NodeSetup('clock', [load_params_file(str(f)) for f in files] + [wiring]))
    published = []
    node._pub.publish = lambda msg: published.append(
        (msg.clock.sec * 1_000_000_000 + msg.clock.nanosec) // PERIOD_NS)
    try:
        yield node, published
    finally:
        node.destroy_node()


def _callback(node, topic):
    (sub,) = [s for s in node.subscriptions if s.topic_name == topic]
    return sub.callback


def _command(k):
    from rclpy.serialization import serialize_message

    from vswt_interfaces.msg import Command
    msg = Command()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * PERIOD_NS, 1_000_000_000)
    return serialize_message(msg)


def _status(steps_held, gate_held):
    """Return a recorder status: each step topic holds ``steps_held`` steps, the gate its own."""
    from vswt_interfaces.msg import StepAck
    msg = StepAck(kind=StepAck.STEP_DONE, node='recorder')
    msg.step = min(steps_held, gate_held)
    msg.topics = STEP_TOPICS
    msg.counts = [gate_held if t == '/command' else steps_held for t in STEP_TOPICS]
    return msg


def _started(node, published):
    """Run steps 0 and 1 to their records and publish step 2 (the start is in lockstep)."""
    on_gate, on_recorder = _callback(node, '/command'), _callback(node, '/vswt/recorder_ack')
    node._publish(0)                       # as after discovery
    for k in (0, 1):
        on_gate(_command(k))
        on_recorder(_status(k + 1, k + 1))
    assert published == [0, 1, 2]
    published.clear()
    return on_gate, on_recorder


def test_the_gate_message_at_the_clock_starts_the_next_step(clock):
    node, published = clock
    on_gate, on_recorder = _started(node, published)
    on_gate(_command(2))
    assert published == [3]


def test_a_gate_message_only_the_recorder_holds_starts_the_next_step(clock):
    node, published = clock
    on_gate, on_recorder = _started(node, published)
    on_recorder(_status(2, 3))            # /command of step 2 is in the bag, not at the clock
    assert published == [3]
    on_gate(_command(2))                  # late, or repaired after all: nothing twice
    assert published == [3]


def test_the_recorders_status_never_starts_a_step_the_gate_has_not_closed(clock):
    node, published = clock
    on_gate, on_recorder = _started(node, published)
    on_recorder(_status(3, 2))            # everything of step 2 but its gate message
    assert published == []

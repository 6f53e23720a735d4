"""The private members of the pinned libraries that vswt uses, each behind one module.

When a pinned library changes, these fail first, naming what is gone and the module to
update, instead of a bag or a composed run failing in the middle of a run.
"""

import io

import pytest
from mcap.writer import Writer

from vswt_bag import mcap_private


def test_the_pinned_mcap_writer_has_every_private_attribute_we_use():
    writer = Writer(io.BytesIO())
    writer.start('ros2', 'vswt')
    missing = mcap_private.missing_attributes(writer)
    assert not missing, (f'mcap.writer.Writer no longer has {", ".join(missing)}: update '
                         f'vswt_bag/mcap_private.py for this mcap version')
    state = mcap_private.writer_state(writer)
    assert state is not None
    mcap_private.restore_state(writer, state)      # works on a fresh writer
    mcap_private.summary_without_repeats(writer)
    writer.finish()


def test_missing_attributes_names_what_a_writer_lacks():
    class Bare:
        pass
    assert mcap_private.missing_attributes(Bare()) == list(mcap_private.PRIVATE_ATTRIBUTES)
    assert mcap_private.writer_state(Bare()) is None


@pytest.fixture()
def sim_time_node(monkeypatch):
    import rclpy

    from vswt_common.lockstep import sim_time_overrides
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=231)
    node = rclpy.create_node('private_api_probe', context=context, **sim_time_overrides())
    yield node
    node.destroy_node()
    rclpy.shutdown(context=context)


def test_the_pinned_rclpy_has_every_private_member_we_use(sim_time_node):
    from std_msgs.msg import Empty

    from vswt_common import rclpy_private
    sub = sim_time_node.create_subscription(Empty, '/probe', lambda msg: None, 1)
    missing = rclpy_private.missing_members(sim_time_node, sub)
    assert not missing, (f'rclpy no longer has {", ".join(missing)}: update '
                         f'vswt_common/rclpy_private.py for this rclpy version')
    assert rclpy_private.takes_message_only(sub)
    clocks = rclpy_private.take_over_sim_time(sim_time_node)
    assert clocks and sim_time_node._time_source._clock_sub is None

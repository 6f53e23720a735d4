"""The one module that touches private members of rclpy.

Two things vswt needs have no public rclpy API (ros-jazzy-rclpy 7.1.6, requirements.txt):

* taking over a sim-time node's clock: lockstep inputs carry the step's stamp, so the node
  sets its clock from them, and rclpy's ``TimeSource`` would add one more ``/clock``
  reader per node (:func:`take_over_sim_time`: ``Node._time_source``,
  ``TimeSource._clock_sub``, ``TimeSource._associated_clocks``);
* knowing whether a subscription's callback takes the message alone
  (:func:`takes_message_only`: ``Subscription._callback_type``), which the in-process
  delivery of composed runs (:mod:`vswt_common.local_bus`) needs.

``tests/unit/test_private_apis.py`` checks that the pinned rclpy still has each of them
(:func:`missing_members`) and fails naming the missing one when it does not.
"""

from __future__ import annotations


def take_over_sim_time(node) -> list:
    """Return a sim-time node's ROS clocks, with rclpy's own ``/clock`` subscription removed.

    Empty for a node on wall time.
    """
    source = getattr(node, '_time_source', None)
    if source is None or not source.ros_time_is_active:
        return []
    sub = getattr(source, '_clock_sub', None)
    if sub is not None:
        node.destroy_subscription(sub)
        source._clock_sub = None
    return list(getattr(source, '_associated_clocks', ()))


def takes_message_only(subscription) -> bool:
    """Return True if ``subscription``'s callback takes the message alone (no info)."""
    from rclpy.subscription import Subscription
    return subscription._callback_type == Subscription.CallbackType.MessageOnly


def missing_members(node, subscription) -> list[str]:
    """Return the private members used here that ``node``/``subscription`` lack.

    ``node`` must be on sim time (``use_sim_time``) and not yet taken over.
    """
    missing = []
    source = getattr(node, '_time_source', None)
    if source is None:
        missing.append('Node._time_source')
    else:
        for name in ('_clock_sub', '_associated_clocks'):
            if not hasattr(source, name):
                missing.append(f'TimeSource.{name}')
    if not hasattr(subscription, '_callback_type'):
        missing.append('Subscription._callback_type')
    return missing

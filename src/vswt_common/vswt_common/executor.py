"""The executor vswt spins its nodes with, and the spin loop.

rclpy's EventsExecutor driven by ``spin_once(timeout)`` (its ``spin()`` dispatched nothing
here and ignored SIGTERM); several nodes of one process also get a
:class:`~vswt_common.local_bus.LocalBus`, which the loop drains.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence

from .config import ConfigError
from .local_bus import LocalBus


def make_executor(nodes: Iterable, kind: str | None = None):
    """Return the executor vswt spins with: rclpy's EventsExecutor unless VSWT_EXECUTOR=single.

    With more than one node (a composed run) the nodes also get a :class:`LocalBus`
    (``VSWT_LOCAL_BUS=0`` turns it off), which :func:`spin_until_finished` drains.
    """
    nodes = list(nodes)
    kind = kind or os.environ.get('VSWT_EXECUTOR', 'events')
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor()
    elif kind == 'single':
        from rclpy.executors import SingleThreadedExecutor
        executor = SingleThreadedExecutor()
    else:
        raise ConfigError(f'VSWT_EXECUTOR={kind!r} is unknown; use "events" or "single"')
    for node in nodes:
        executor.add_node(node)
    if len(nodes) > 1 and os.environ.get('VSWT_LOCAL_BUS', '1') != '0':
        _BUSES[id(executor)] = LocalBus(nodes)
    return executor


#: id(executor) -> its LocalBus (rclpy's EventsExecutor takes no extra attributes).
_BUSES: dict = {}


def spin_loop_once(executor, timeout_sec: float = 0.1) -> None:
    """Do one turn of vswt's spin loop.

    Deliver what the local bus holds (then let DDS events and timers in without waiting), or
    dispatch what DDS has, waiting up to ``timeout_sec``.
    """
    bus = _BUSES.get(id(executor))
    if bus is not None and bus.queue:
        bus.drain()
        executor.spin_once(timeout_sec=0.0)
    else:
        executor.spin_once(timeout_sec=timeout_sec)


def spin_until_finished(executor, nodes: Sequence, timeout_sec: float = 0.1,
                        should_stop: Callable[[], bool] | None = None) -> None:
    """Run the spin_once loop until a node finishes, or until ``should_stop()`` is true.

    ``should_stop()`` is checked at least every ``timeout_sec``; spin_once because EventsExecutor's
    spin() is unreliable here.
    """
    import rclpy
    while rclpy.ok() and not any(getattr(n, 'finished', False) for n in nodes):
        if should_stop is not None and should_stop():
            return
        spin_loop_once(executor, timeout_sec)

"""Look at a live ROS graph from a test: a probe node, a settled graph, arrival times.

Importable by the test modules (``from ros_graph import ...``), like engine_cases.py.

:func:`settled_graph` is how a test judges what the nodes of a graph publish and
subscribe to: discovery reports a node first, then its endpoints one by one, so a test
that stops looking as soon as the expected topics appear misses an endpoint discovered a
moment later (a ``/truth/*`` subscription, say). It waits until every node of the run is
discovered and the whole set of (node, publisher/subscription, topic) has not changed for
:data:`STABLE_S` of wall time, then returns that set.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time

import pytest

#: Wall seconds the graph's endpoint set must stay unchanged before it is judged.
STABLE_S = 1.0

#: Topics every rclpy node publishes by itself (logging and parameter changes).
RCLPY_TOPICS = frozenset({'/rosout', '/parameter_events'})


@contextlib.contextmanager
def probe_node(domain_id: int, name: str = 'graph_probe'):
    """Yield an rclpy node of this test process on ``domain_id`` (discovery on loopback).

    The environment (``ROS_DOMAIN_ID``, ``ROS_AUTOMATIC_DISCOVERY_RANGE``) is put back and
    rclpy shut down on exit.
    """
    saved = {k: os.environ.get(k) for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')}
    os.environ.update({'ROS_DOMAIN_ID': str(domain_id),
                       'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'})
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node(name, context=context)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
        for k, value in saved.items():
            if value is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = value


def endpoints(probe, nodes) -> dict[str, dict[str, frozenset]]:
    """``{node: {'publishers': topics, 'subscriptions': topics}}`` of the discovered ``nodes``.

    rclpy's own topics (:data:`RCLPY_TOPICS`) are left out.
    """
    present = {n for n, _ns in probe.get_node_names_and_namespaces()}
    found = {}
    for n in nodes:
        if n not in present:
            continue
        try:
            pubs = probe.get_publisher_names_and_types_by_node(n, '/')
            subs = probe.get_subscriber_names_and_types_by_node(n, '/')
        except Exception:                     # the node went away between the two calls
            continue
        found[n] = {'publishers': frozenset(t for t, _ in pubs) - RCLPY_TOPICS,
                    'subscriptions': frozenset(t for t, _ in subs) - RCLPY_TOPICS}
    return found


def settled_graph(probe, nodes, timeout_s: float, stable_s: float = STABLE_S,
                  clock=time.monotonic, sleep=time.sleep) -> dict[str, dict[str, frozenset]]:
    """Wait until every node of ``nodes`` is discovered and nothing changes for ``stable_s``.

    Returns :func:`endpoints` of that settled graph; fails the test naming the missing
    nodes (or the last changes) after ``timeout_s``. ``clock`` and ``sleep`` are the wall
    clock [s] and the pause between looks (a scripted graph passes fakes).
    """
    nodes = list(nodes)
    deadline = clock() + timeout_s
    last, since = None, clock()
    while clock() < deadline:
        sleep(0.05)                       # the graph cache is updated by discovery's threads
        seen = endpoints(probe, nodes)
        if seen != last:
            last, since = seen, clock()
        elif len(seen) == len(nodes) and clock() - since >= stable_s:
            return seen
    missing = sorted(set(nodes) - set(last or {}))
    pytest.fail(f'the graph did not settle within {timeout_s:g} s (unchanged for '
                f'{stable_s:g} s with every node): missing nodes {missing}, last seen {last}')


class Arrivals:
    """Wall arrival times of one topic's messages at a probe, spun in a thread of its own.

    ``samples`` holds ``(header stamp [ns], time.monotonic_ns() at arrival)`` in arrival
    order. For a message type with ``clock`` (rosgraph_msgs/Clock) the stamp is its time.
    """

    def __init__(self, probe, msg_type, topic: str, qos):
        from rclpy.executors import SingleThreadedExecutor
        self.samples: list[tuple[int, int]] = []
        probe.create_subscription(msg_type, topic, self._on, qos)
        self._executor = SingleThreadedExecutor(context=probe.context)
        self._executor.add_node(probe)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)

    def _on(self, msg) -> None:
        now = time.monotonic_ns()
        stamp = msg.clock if hasattr(msg, 'clock') else msg.header.stamp
        self.samples.append((stamp.sec * 1_000_000_000 + stamp.nanosec, now))

    def _spin(self) -> None:
        while not self._stop.is_set():
            self._executor.spin_once(timeout_sec=0.05)

    def start(self) -> Arrivals:
        self._thread.start()
        return self

    def stop(self) -> list[tuple[int, int]]:
        self._stop.set()
        self._thread.join(timeout=10)
        self._executor.remove_node(self._executor.get_nodes()[0])
        return list(self.samples)

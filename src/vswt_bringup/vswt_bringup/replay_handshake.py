"""The lockstep side of the replay player: the expected nodes, their outputs, the recorder.

In lockstep the player takes the part of the clock and of the upstream nodes
(:mod:`vswt_common.lockstep`). :class:`Handshake` finds what the expected nodes publish
(or watches the topics named), keeps the latest stamp of each such output, the faults on
``/vswt/events`` and the recorder's word, and says when step ``k`` is complete: every
output has its message of ``t_k`` (the data is the acknowledgement) and the recorder, if
any, is within its window. It keeps the start-up steps to publish them again, and sends
the run end. The player (:class:`vswt_bringup.replay_node.Player`) spins the node and
publishes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.subscription import Subscription

from vswt_common import topics
from vswt_common.lockstep import leading_stamp_ns
from vswt_interfaces.msg import StepAck

from .replay_qos import import_type
from .replay_result import EXIT_STEP_TIMEOUT, StopPlayback

#: Topics of a node that are not its step outputs.
NOT_OUTPUTS = ('/rosout', '/parameter_events', '/vswt/')


class Handshake:
    """What the expected nodes and the recorder have done, step by step.

    Parameters
    ----------
    node : rclpy.node.Node
        The player's node (subscriptions and the run-end publisher are created on it).
    pubs : dict
        topic -> the player's publisher of it (whose subscribers are the nodes' inputs).
    expect : list of node names
        Nodes the player waits for (in the ROS graph) and steps.
    expect_topics : list of topics
        Their step outputs; default: what the expected nodes publish (the ROS graph).
    recorder : str
        Node name of a recorder whose ``/vswt/recorder_ack`` is waited for ('' for none).
    window : int
        Steps the recorder may lag behind the played one.
    """

    def __init__(self, node: Node, pubs: dict[str, Publisher], *, expect: Sequence[str],
                 expect_topics: Sequence[str], recorder: str, window: int):
        self.node = node
        self.pubs = pubs
        self.expect = list(expect)
        self._explicit_outputs = list(expect_topics)
        self.recorder = recorder
        self.window = window
        self.outs: dict[str, int] = {}       # expected output topic -> latest stamp [ns]
        #: start-up steps (0, 1) -> what was published for them, to publish again
        self.early: dict[int, list[tuple[Publisher, Any]]] = {}
        self.faults: list[str] = []
        self.recorded = -1           # last step the recorder holds completely
        self.nodes_done = -1         # last step every expected node has acknowledged
        self._out_subs: list[Subscription] = []
        self._end_pub = node.create_publisher(StepAck, topics.RUN_END, topics.event_qos())
        node.create_subscription(StepAck, topics.EVENTS, self._on_event, topics.event_qos())
        self._recorder_sub: Subscription | None = None
        if recorder:
            self._recorder_sub = node.create_subscription(
                StepAck, topics.RECORDER_ACK, self._on_recorder, topics.event_qos())

    # -- callbacks --------------------------------------------------------------------------
    def _on_event(self, msg: StepAck) -> None:
        if msg.kind == StepAck.FAULT:
            self.faults.append(f'{msg.node} stopped the replay at step {msg.step}: {msg.error}')

    def _on_recorder(self, msg: StepAck) -> None:
        if msg.kind == StepAck.FAULT:
            self.faults.append(f'recorder failed at step {msg.step}: {msg.error}')
        else:
            self.recorded = max(self.recorded, int(msg.step) - 1)

    def _watch_output(self, topic: str, type_name: str) -> None:
        """Subscribe (raw, volatile) to an expected node's output; keep its latest stamp."""
        if topic in self.outs:
            return
        self.outs[topic] = -1

        def on_output(data: bytes) -> None:
            ns = leading_stamp_ns(data)
            if ns is not None and ns > self.outs[topic]:
                self.outs[topic] = ns

        self._out_subs.append(self.node.create_subscription(
            import_type(type_name), topic, on_output, topics.input_qos(), raw=True))

    # -- readiness --------------------------------------------------------------------------
    def _resolve_outputs(self) -> list[str]:
        """Return the expected nodes not in the graph; watch what the others publish."""
        missing = []
        names = {n for n, _ns in self.node.get_node_names_and_namespaces()}
        for node in self.expect:
            if node not in names:
                missing.append(node)
                continue
            if self._explicit_outputs:
                continue
            for topic, types in self.node.get_publisher_names_and_types_by_node(node, '/'):
                if not topic.startswith(NOT_OUTPUTS):
                    self._watch_output(topic, types[0])
        if self._explicit_outputs:
            known = dict(self.node.get_topic_names_and_types())
            for topic in self._explicit_outputs:
                if topic in known:
                    self._watch_output(topic, known[topic][0])
                elif topic not in self.outs:
                    missing.append(f'a publisher of {topic}')
        return missing

    def _inputs_of_expected(self) -> list[str]:
        """Return the replayed topics some expected node subscribes to."""
        wanted: set[str] = set()
        names = {n for n, _ns in self.node.get_node_names_and_namespaces()}
        for node in self.expect:
            if node in names:
                wanted.update(t for t, _ty in
                              self.node.get_subscriber_names_and_types_by_node(node, '/'))
        return [t for t in self.pubs if t in wanted]

    def not_ready(self) -> list[str]:
        """Return what the graph still lacks before the first step (empty: ready)."""
        missing = self._resolve_outputs()
        if missing:
            return missing
        missing += [f'a publisher of {s.topic_name}' for s in self._out_subs
                    if s.get_publisher_count() == 0]
        if self._recorder_sub is not None and self._recorder_sub.get_publisher_count() == 0:
            missing.append(self.recorder)
        missing += [f'the subscribers of {t}' for t in self._inputs_of_expected()
                    if self.pubs[t].get_subscription_count() == 0]
        if self.expect and not self.outs:
            missing.append('their outputs')
        return missing

    # -- steps ------------------------------------------------------------------------------
    def step_done(self, step: int, stamp_ns: int, last: bool) -> tuple[bool, bool]:
        """Return (the nodes are done with ``step``, the recorder is within its window)."""
        late = any(ns < stamp_ns for ns in self.outs.values())
        nodes_done = step <= self.nodes_done or not late
        if nodes_done:
            self.nodes_done = max(self.nodes_done, step)
        need = step if last else step + 1 - self.window
        return nodes_done, not self.recorder or self.recorded >= need

    def keep_early(self, step: int, sent: list[tuple[Publisher, Any]]) -> None:
        """Keep what a start-up step published (to publish again); forget it after them."""
        if step < 2:
            self.early[step] = sent
        else:
            self.early.clear()

    def reoffer(self) -> None:
        """Publish the kept start-up steps again (a sample lost to discovery)."""
        for k in sorted(self.early):
            for pub, data in self.early[k]:
                pub.publish(data)

    def timeout(self, step: int, stamp_ns: int, last: bool, nodes_done: bool,
                step_timeout_s: float) -> StopPlayback:
        """Return the stop of a step not done in time, naming who is late."""
        if not nodes_done:
            late = [topic for topic, ns in self.outs.items() if ns < stamp_ns]
            who = sorted({i.node_name for topic in late
                          for i in self.node.get_publishers_info_by_topic(topic)}
                         or set(self.expect))
            what = f'node(s) {", ".join(repr(n) for n in who)} did not finish'
        else:
            what = f'recorder {self.recorder!r} did not record'
            step = max(step if last else step + 1 - self.window, 0)
        t_s = stamp_ns * 1e-9
        return StopPlayback(EXIT_STEP_TIMEOUT, f'{what} step {step} (t = {t_s:.3f} s) within '
                                               f'{step_timeout_s:g} s')

    def end_run(self, node_name: str) -> None:
        """Tell the lockstep nodes the run is over (``/vswt/run_end``), as the clock does."""
        try:
            end = StepAck()
            end.kind = StepAck.RUN_END
            end.node = node_name
            end.step = max(self.nodes_done, 0)
            self._end_pub.publish(end)
            self._end_pub.wait_for_all_acked(Duration(seconds=2.0))
        except Exception:  # noqa: BLE001 - context shut down (Ctrl-C): nothing to deliver
            pass

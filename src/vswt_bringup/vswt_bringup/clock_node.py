"""Simulation clock: steps the whole graph in lockstep on ``/clock``.

It waits until every expected node has announced itself ready (``/vswt/ready``), then
publishes ``/clock`` = ``t_k = k * control_period`` for ``k = 0 .. N-1`` with
``N = round(horizon / control_period)``. Step ``k + 1`` is published only when every
expected node has acknowledged step ``k`` on ``/vswt/step_ack`` and the recorder has
recorded every message up to step ``k + 1 - recorder_window``. A node that does not
acknowledge within ``step_timeout`` (wall seconds) stops the run with one line naming
it and the step; a FAULT acknowledgement stops it with the node's reason. Exit codes:
0 done, 3 fault, 4 step timeout, 5 discovery timeout, 128 + N stopped by signal N
(SIGINT, SIGTERM or SIGHUP; the run end is still sent to every node).
"""

import json
import signal
import sys
import time

from rclpy.clock import Clock as RclClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from vswt_common import topics
from vswt_common.lockstep import NodeSetup, ns_to_stamp, period_to_ns
from vswt_common.runner import run_standalone
from vswt_interfaces.msg import StepAck

EXIT_OK, EXIT_FAULT, EXIT_STEP_TIMEOUT, EXIT_DISCOVERY_TIMEOUT = 0, 3, 4, 5


class ClockNode(Node):
    """Publishes ``/clock`` one step at a time, as soon as the graph has finished the last."""

    def __init__(self, setup: NodeSetup, name: str = 'clock'):
        super().__init__(name)
        v = setup.values
        self.params = v
        for pname, value in v.items():
            self.declare_parameter(pname, value, ignore_override=True)
        self.period_ns = period_to_ns(v['control_period'])
        self.n_steps = max(1, int(round(v['horizon'] * 1e9 / self.period_ns)))
        self.expected = list(dict.fromkeys(v['expected_nodes']))
        self.recorder = v['recorder']
        self.window = v['recorder_window']
        self.finished = False
        self.exit_code = EXIT_OK
        self.message = ''
        self._ready: set[str] = set()
        self._acked: dict[int, set[str]] = {}
        self._recorded = -1          # last step the recorder has fully recorded
        self._step = -1              # last step published
        self._graph_done = -1        # last step every node acknowledged
        self._t_step = time.monotonic()
        self._t_start = None
        self._t_end = None
        self._last_progress = 0.0
        self._tty = sys.stderr.isatty()
        self._pub = self.create_publisher(Clock, topics.CLOCK, topics.step_qos())
        self._end_pub = self.create_publisher(StepAck, topics.RUN_END, topics.step_qos())
        self._fault = None           # (time, message) of a fault waiting to be recorded
        self._fault_recorded = False  # the recorder confirmed a fault before it reached us
        self._msg = Clock()
        self._ack_sub = self.create_subscription(StepAck, topics.STEP_ACK, self._on_ack,
                                                 topics.step_qos())
        self.create_subscription(StepAck, topics.READY, self._on_ready, topics.ready_qos())
        self._recorder_sub = None
        if self.recorder:
            self._recorder_sub = self.create_subscription(
                StepAck, topics.RECORDER_ACK, self._on_recorder, topics.step_qos())
        self._t_discovery = time.monotonic()
        self.create_timer(0.05, self._watchdog, clock=RclClock(clock_type=ClockType.STEADY_TIME))

    # -- handshake ------------------------------------------------------------------------
    def _waiting_for(self):
        needed = self.expected + ([self.recorder] if self.recorder else [])
        waiting = [n for n in needed if n not in self._ready]
        # the clock's own inputs must be matched too: every node's acknowledgements ...
        if not waiting and self._ack_sub.get_publisher_count() < len(self.expected):
            waiting.append(f'{topics.STEP_ACK} publishers')
        # ... and the recorder's
        if not waiting and self._recorder_sub is not None and \
                self._recorder_sub.get_publisher_count() < 1:
            waiting.append(f'{topics.RECORDER_ACK} publisher')
        return waiting

    def _on_ready(self, msg: StepAck) -> None:
        if self._step >= 0 or self.finished:
            return
        self._ready.add(msg.node)
        self._maybe_start()

    def _maybe_start(self) -> None:
        if self._step < 0 and not self.finished and not self._waiting_for():
            self._t_start = time.monotonic()
            self._publish(0)

    def _on_ack(self, msg: StepAck) -> None:
        if self.finished:
            return
        if msg.kind == StepAck.FAULT:
            text = (f'run stopped at step {msg.step} (t = '
                    f'{msg.step * self.period_ns * 1e-9:.3f} s) by {msg.node}: {msg.error}')
            if self.recorder and self._fault is None and not self._fault_recorded:
                self._fault = (time.monotonic(), text)   # stop once the bag holds it
            elif self._fault is None:
                self._stop(EXIT_FAULT, text)             # no recorder, or it holds it already
            return
        if msg.kind != StepAck.STEP_DONE:
            return
        self._acked.setdefault(int(msg.step), set()).add(msg.node)
        self._try_advance()

    def _on_recorder(self, msg: StepAck) -> None:
        if msg.kind == StepAck.FAULT:
            if msg.node == self.recorder:
                self._stop(EXIT_FAULT, f'recorder failed at step {msg.step}: {msg.error}')
            elif self._fault is not None:
                self._stop(EXIT_FAULT, self._fault[1])      # the fault is in the bag
            else:
                # the recorder saw the fault before the clock did: remember its word
                self._fault_recorded = True
            return
        self._recorded = max(self._recorded, int(msg.step))
        self._try_advance()

    def _try_advance(self) -> None:
        k = self._step
        if k < 0 or self.finished or self._fault is not None:
            return
        if self._graph_done < k:
            got = self._acked.get(k, set())
            if any(n not in got for n in self.expected):
                return
            self._acked.pop(k, None)
            self._graph_done = k
        if k + 1 < self.n_steps:
            if self.recorder and self._recorded < k + 1 - self.window:
                return
            self._publish(k + 1)
        elif not self.recorder or self._recorded >= k:
            self._t_end = time.monotonic()
            self._progress(force=True)
            self._stop(EXIT_OK, '')

    def _publish(self, k: int) -> None:
        self._step = k
        self._t_step = time.monotonic()
        ns_to_stamp(k * self.period_ns, self._msg.clock)
        self._pub.publish(self._msg)

    # -- supervision ----------------------------------------------------------------------
    def _watchdog(self) -> None:
        if self.finished:
            return
        now = time.monotonic()
        if self._fault is not None:
            if now - self._fault[0] > 5.0:
                self._stop(EXIT_FAULT, self._fault[1] + ' (the recorder did not confirm it '
                           'recorded the fault)')
            return
        if self._step < 0:
            self._maybe_start()
            if self._step >= 0:
                return
            if now - self._t_discovery > self.params['discovery_timeout']:
                missing = ', '.join(repr(n) for n in self._waiting_for())
                self._stop(EXIT_DISCOVERY_TIMEOUT,
                           f'node(s) {missing} not ready within '
                           f'{self.params["discovery_timeout"]:g} s; check that they started '
                           f'(their logs) and share ROS_DOMAIN_ID')
            return
        self._progress()
        if now - self._t_step > self.params['step_timeout']:
            k = self._step
            if self._graph_done < k:
                got = self._acked.get(k, set())
                late = [n for n in self.expected if n not in got]
                what = f'node(s) {", ".join(repr(n) for n in late)} did not finish'
            else:
                late_step = k + 1 - self.window if k + 1 < self.n_steps else k
                what = f'recorder {self.recorder!r} did not record'
                k = max(late_step, 0)
            self._stop(EXIT_STEP_TIMEOUT,
                       f'{what} step {k} (t = {k * self.period_ns * 1e-9:.3f} s) within '
                       f'{self.params["step_timeout"]:g} s; last completed step: '
                       f'{self._graph_done}; stopping the run')

    def interrupted(self, signum: int) -> None:
        """Handle a stop signal ending the clock's process: end the run, saying where it stopped.

        The run end reaches every node (they finish and the recorder closes the bag); the
        exit code is ``128 + signum``, never "done".
        """
        if self.finished:
            return
        try:
            name = signal.Signals(signum).name
        except ValueError:
            name = f'signal {signum}'
        if self._step < 0:
            where = 'before step 0'
        else:
            where = (f'at step {self._step} (t = {self._step * self.period_ns * 1e-9:.3f} s) '
                     f'of {self.n_steps}; last completed step: {self._graph_done}')
        self._stop(128 + signum, f'stopped by {name} {where}')

    def _stop(self, code: int, message: str) -> None:
        self.finished = True
        self.exit_code = code
        self.message = message
        end = StepAck()
        end.kind = StepAck.RUN_END
        end.node = self.get_name()
        end.step = max(self._graph_done, 0)
        end.error = message
        self._end_pub.publish(end)
        if message:
            if self._tty and self.params['progress']:
                sys.stderr.write('\n')
            print(f'vswt-clock: {message}', file=sys.stderr, flush=True)

    def _progress(self, force: bool = False) -> None:
        if not self.params['progress'] or self._t_start is None:
            return
        now = time.monotonic()
        if not force and now - self._last_progress < (0.25 if self._tty else 10.0):
            return
        self._last_progress = now
        done = self._graph_done + 1
        frac = done / self.n_steps
        elapsed = max(now - self._t_start, 1e-9)
        rate = done / elapsed
        bar = '#' * int(30 * frac) + '-' * (30 - int(30 * frac))
        line = (f'[{bar}] {done * self.period_ns * 1e-9:8.2f}/'
                f'{self.n_steps * self.period_ns * 1e-9:.2f} s sim  {rate:7.0f} steps/s')
        if self._tty:
            sys.stderr.write('\r' + line + ('\n' if force else ''))
        else:
            sys.stderr.write(line + '\n')
        sys.stderr.flush()

    def stats(self) -> dict:
        """Return the steps done and wall time of the stepping phase (after discovery)."""
        end = self._t_end or time.monotonic()
        wall = (end - self._t_start) if self._t_start else 0.0
        return {'steps': self._graph_done + 1, 'wall_time': wall,
                'steps_per_second': (self._graph_done + 1) / wall if wall > 0 else 0.0}

    def close(self) -> None:
        """Let the run end reach every node, and write the stats file if one was asked for."""
        from rclpy.duration import Duration
        try:
            self._end_pub.wait_for_all_acked(Duration(seconds=2.0))
        except Exception:  # context already shut down (Ctrl-C): nothing more to deliver
            pass
        path = self.params['stats_file']
        if path:
            try:
                with open(path, 'w', encoding='utf-8') as f:
                    json.dump({**self.stats(), 'exit_code': self.exit_code,
                               'message': self.message}, f)
            except OSError as exc:   # a full disk: the launcher then judges from the bag
                print(f'vswt-clock: cannot write {path}: {exc.strerror} '
                      f'(errno {exc.errno})', file=sys.stderr, flush=True)


def main(argv=None):
    """Run the clock node (console script)."""
    raise SystemExit(run_standalone('vswt-clock', 'clock', ClockNode, argv))


if __name__ == '__main__':
    main()

"""The clock's account of the steps: which step is complete and when the next may start.

ROS-free: :class:`StepLedger` is told what arrived (the gate message of a step, the
recorder's word, a fault, the last node's word on the last step) and answers which step
is the last completed one (:meth:`StepLedger.done`), whether the next ``/clock`` may be
published (:meth:`StepLedger.next_move`) and which step topics a step still lacks
(:meth:`StepLedger.missing_topics`). :class:`vswt_bringup.clock_node.ClockNode` feeds it
from its subscriptions and publishes what it decides.

Start-up: a volatile reader gets nothing published before its writer's side of the match
completes, and a graph view does not prove that it has. If step 0 or 1 makes no progress
for ``reoffer_period``, the clock publishes ``/clock`` of those steps again
(:data:`REOFFERED_STEPS`); vswt nodes answer a repeated stamp by sending their outputs of it
again, plain nodes compute again, and the recorder and every vswt input drop what they
already have (by stamp).
"""

from __future__ import annotations

import enum
import json
import sys
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field

from vswt_common import topics

#: A publisher entry naming no node in particular (an external node).
ANY_NODE = '*'

#: Steps the clock re-offers when the start makes no progress (lost at discovery).
REOFFERED_STEPS = 2


def parse_endpoints(entries: Iterable[str]) -> list[tuple[str, str]]:
    """``["/wind=plant", ...]`` -> ``[("/wind", "plant"), ...]`` (node ``*``: any node)."""
    out = []
    for entry in entries:
        topic, sep, node = entry.partition('=')
        out.append((topic, node if sep and node else ANY_NODE))
    return out


class Move(enum.Enum):
    """What the clock does after an arrival: nothing yet, the next step, or end the run."""

    WAIT = 'wait'
    NEXT = 'next'
    FINISH = 'finish'


@dataclass
class StepLedger:
    """Steps published and completed, from the gate topic and the recorder's word.

    Parameters
    ----------
    n_steps : int
        Steps of the run (``0 .. n_steps - 1``).
    gate : str
        The gate topic (the last of the chain), '' for none.
    recorder : str
        The recorder's node name, '' for none (then the gate alone completes a step).
    last_step_node : str
        A node whose word (STEP_DONE) on the last step is awaited, '' for none.
    window : int
        Steps the recorder may lag behind the published one.
    step_periods : list of (topic, every N steps)
        The expected step topics.
    """

    n_steps: int
    gate: str = ''
    recorder: str = ''
    last_step_node: str = ''
    window: int = 1
    step_periods: list[tuple[str, int]] = field(default_factory=list)
    step: int = -1                 #: last step published
    gate_done: int = -1            #: last step whose gate message arrived
    recorded: int = -1             #: last step the recorder holds completely
    #: the recorder's status: topic -> steps held (contiguous from step 0)
    status: dict[str, int] = field(default_factory=dict)
    fault_step: int = -1           #: first step a node faulted at (n_steps: none)
    last_step_said: bool = False   #: last_step_node said it finished the last step

    def __post_init__(self) -> None:
        if self.fault_step < 0:
            self.fault_step = self.n_steps

    def awaiting_last_word(self) -> bool:
        """Whether the run still needs ``last_step_node``'s word on the last step."""
        return bool(self.last_step_node) and not self.last_step_said

    def position(self, step: int, period_ns: int) -> str:
        """Where the run is: ``'before step 0'`` or ``'at step k (t = ...) of N; ...'``."""
        if step < 0:
            return 'before step 0'
        return (f'at step {step} (t = {step * period_ns * 1e-9:.3f} s) of {self.n_steps}; '
                f'last completed step: {self.done()}')

    def done(self) -> int:
        """Return the last completed step: every expected message of it is in (or seen)."""
        done = self.recorded if self.recorder else self.gate_done
        if self.awaiting_last_word():
            done = min(done, self.n_steps - 2)
        return min(done, self.fault_step - 1)

    def gate_reached(self, k: int) -> bool:
        """Note step ``k``'s gate message; return whether it is news (a published step)."""
        if self.gate_done < k <= self.step:
            self.gate_done = k
            return True
        return False

    def recorded_upto(self, k: int) -> bool:
        """Note that the recorder holds every step up to ``k``; return whether it is news."""
        if k > self.recorded:
            self.recorded = k
            return True
        return False

    def fault_at(self, k: int) -> None:
        """Note a node's fault at step ``k``: that step is not completed, whatever arrived."""
        self.fault_step = min(self.fault_step, k)

    def next_move(self) -> Move:
        """Return whether the next ``/clock`` may go out, or the run is complete."""
        k = self.step
        if k < 0 or (self.gate and self.gate_done < k):
            return Move.WAIT
        if k + 1 < self.n_steps:
            # the start-up steps in strict lockstep: a node on a side branch (an observer
            # nothing downstream waits for) has received a sample on every input, so every
            # match is complete, before anything can run ahead of it (and be lost to it)
            window = self.window if k + 1 > REOFFERED_STEPS else 1
            if self.recorder and self.recorded < k + 1 - window:
                return Move.WAIT
            return Move.NEXT
        if (not self.recorder or self.recorded >= k) and not self.awaiting_last_word():
            return Move.FINISH
        return Move.WAIT

    def missing_topics(self, k: int) -> list[str]:
        """Return the step topics the recorder does not hold for step ``k`` (and the gate)."""
        missing = []
        for topic, every in self.step_periods if self.recorder else ():
            if k % every:
                continue
            held = self.status.get(topic)
            if held is None or held <= k:
                missing.append(topic)
        if self.gate and self.gate_done < k and self.gate not in missing:
            missing.append(self.gate)
        return missing

    def waits_for_last_word_only(self, k: int, missing: list[str]) -> bool:
        """Whether step ``k`` lacks nothing but ``last_step_node``'s word on the last step."""
        return (k == self.n_steps - 1 and not missing and self.awaiting_last_word()
                and (not self.recorder or self.recorded >= k))

    def stall_line(self, *, recorder_gone: bool, publishers_now: Callable[[str], list[str]],
                   seen: Mapping[str, set[str]], period_ns: int, step_timeout_s: float) -> str:
        """Return the line of a step that did not complete in time, naming who is late.

        Parameters
        ----------
        recorder_gone : bool
            The recorder left the graph or fell silent.
        publishers_now : callable
            topic -> the nodes publishing it now (the ROS graph), the clock left out.
        seen : dict
            topic -> the nodes seen publishing it at the start.
        period_ns : int
            Control period [ns].
        step_timeout_s : float
            The step timeout [s] that ran out.
        """
        done = self.done()
        k = done + 1
        missing = self.missing_topics(k)
        if self.waits_for_last_word_only(k, missing):
            what = f'node {self.last_step_node!r} did not finish'
            detail = ('every message of the step is in, but it did not say it finished its '
                      'work after them (the plant: integrating the last command); ')
        elif recorder_gone or (self.recorder and not missing and self.gate_done >= k):
            what = f'recorder {self.recorder!r} did not record'
            detail = ''
        else:
            late, clause = late_publishers(missing or [self.gate], publishers_now, seen)
            what = f'node(s) {", ".join(repr(n) for n in late) or "(none)"} did not finish'
            detail = f'{clause}; '
        return (f'{what} step {k} (t = {k * period_ns * 1e-9:.3f} s) within '
                f'{step_timeout_s:g} s; last completed step: {done}; {detail}stopping the run')


def late_publishers(missing: Iterable[str], publishers_now: Callable[[str], list[str]],
                    seen: Mapping[str, set[str]]) -> tuple[list[str], str]:
    """Return the nodes that publish the ``missing`` topics, and one clause saying so.

    ``publishers_now(topic)`` names the nodes publishing it now (the ROS graph); a topic no
    node publishes any more names the nodes that published it at the start (``seen``).
    """
    late: list[str] = []
    parts = []
    for topic in missing:
        if topic == topics.CLOCK:
            continue
        now = publishers_now(topic)
        if now:
            parts.append(f'no {topic} (published by {", ".join(repr(n) for n in now)})')
            late += now
        else:
            before = sorted(seen.get(topic, ()))
            was = f' (it was {", ".join(repr(n) for n in before)})' if before else ''
            parts.append(f'no node publishes {topic} any more{was}')
            late += before
    return list(dict.fromkeys(late)), '; '.join(parts)


def write_stats_file(path: str, stats: dict) -> bool:
    """Write the clock's stats file (JSON); on an OS error print one line and return False."""
    try:
        with open(path, 'w', encoding='utf-8') as f:
            json.dump(stats, f)
    except OSError as exc:
        print(f'vswt-clock: cannot write {path}: {exc.strerror} (errno {exc.errno})',
              file=sys.stderr, flush=True)
        return False
    return True

"""Progress files and the launcher's watch on them: a frozen clock or recorder cannot hang a run.

The clock names a node that misses a step (its ``step_timeout``), but nobody would name the
clock itself: a clock stopped (``kill -STOP``), stuck in a deadlock or in a DDS call leaves
every process alive and the launcher waiting. So the clock and the recorder each write a
*progress file* (no DDS involved): one line, the steps they have completed (the clock: the
steps completed by the whole graph, -1 before step 0; the recorder: the steps it holds
completely). The launcher reads them (:class:`ProgressWatch`) and, when a file has not
moved for longer than the process can legitimately wait (:func:`progress_limits`: the step
timeout plus a margin, the discovery timeout plus the margin before step 0), stops the run
with one line naming the process and its scheduler state from ``/proc``, for example
``clock made no progress for 25 s (state T, stopped)``, and exit code
:data:`EXIT_FROZEN`.

Everything here is ROS-free and needs only the file system.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

from vswt_common.exit_codes import ExitCode

#: Exit code of a run stopped because a process of it froze (the clock or the recorder
#: made no progress within its limit; exit codes 3, 4, 5 are the clock's own).
EXIT_FROZEN = ExitCode.FROZEN

#: Wall time the clock waits for the recorder to confirm a fault is in the bag [s].
FAULT_CONFIRM_S = 5.0

#: Shortest wall time between two writes of a progress file [s].
WRITE_EVERY_S = 0.25

#: Scheduler states of ``/proc/PID/status`` (``State:`` letter -> word).
STATE_WORDS = {'R': 'running', 'S': 'sleeping', 'D': 'disk sleep', 'T': 'stopped',
               't': 'tracing stop', 'Z': 'zombie', 'X': 'dead', 'I': 'idle', 'P': 'parked'}

#: States in which a process cannot make progress whatever its code does.
STOPPED_STATES = ('T', 't')


def progress_path(run_dir: str, name: str) -> str:
    """Return the progress file of process ``name`` in run directory ``run_dir``."""
    return os.path.join(run_dir, 'progress', f'{name}.txt')


class ProgressFile:
    """The progress file one process writes: the steps it has completed, one line.

    Written atomically (a temporary file renamed over it) at most every
    :data:`WRITE_EVERY_S` seconds and only when the count changed, so it costs a few
    system calls a second. An empty ``path`` makes every call a no-op.
    """

    def __init__(self, path: str):
        self.path = path
        self._written: int | None = None
        self._t_written = 0.0
        if path:
            os.makedirs(os.path.dirname(path) or '.', exist_ok=True)

    def update(self, steps: int, force: bool = False) -> None:
        """Write ``steps`` if it changed and the last write is old enough (or ``force``).

        A forced write rewrites the file even with the count unchanged: a sign of life the
        watch counts as progress (the clock forces one when it ends the run, so that its
        orderly stop after a step timeout is not taken for a freeze).
        """
        if not self.path or (steps == self._written and not force):
            return
        now = time.monotonic()
        if not force and now - self._t_written < WRITE_EVERY_S:
            return
        tmp = f'{self.path}.tmp'
        try:
            with open(tmp, 'w', encoding='ascii') as f:
                f.write(f'{int(steps)}\n')
            os.replace(tmp, self.path)
        except OSError:        # a full disk must not stop the run: the watch then names it
            return
        self._written = steps
        self._t_written = now


def _file_version(path: str) -> tuple[int, int] | None:
    """Return (inode, mtime ns) of ``path``: every write renames a new file over it."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_ino, st.st_mtime_ns


def read_progress(path: str) -> int | None:
    """Return the count in progress file ``path``, None if it is absent or unreadable."""
    try:
        with open(path, encoding='ascii') as f:
            return int(f.read().strip())
    except (OSError, ValueError):
        return None


def process_state(pid: int) -> tuple[str, str]:
    """Return the scheduler state of process ``pid`` from ``/proc``: ``('T', 'stopped')``.

    ``('?', 'gone')`` when the process no longer exists.
    """
    try:
        with open(f'/proc/{pid}/status', encoding='ascii', errors='replace') as f:
            for line in f:
                if line.startswith('State:'):
                    letter = (line.split()[1:2] or ['?'])[0]
                    return letter, STATE_WORDS.get(letter, letter)
    except OSError:
        pass
    return '?', 'gone'


def frozen_line(name: str, pid: int, stalled_s: float) -> str:
    """One line naming a frozen process, its stall and its state: ``clock made no ...``."""
    letter, word = process_state(pid)
    return f'{name} made no progress for {stalled_s:.0f} s (state {letter}, {word})'


@dataclass(frozen=True)
class ProgressLimits:
    """How long a progress file may stand still [s] (from :func:`progress_limits`)."""

    before_step0_s: float   # before the first step is complete
    per_step_s: float       # once steps complete
    step_timeout_s: float   # the clock's own step timeout (it names a late node within it)


def progress_limits(step_timeout: float, discovery_timeout: float, margin: float,
                    control_period: float = 0.0, realtime_factor: float = 0.0
                    ) -> ProgressLimits:
    """Return how long a progress file may stand still before step 0 and after it [s].

    Parameters
    ----------
    step_timeout, discovery_timeout : float
        The clock's own limits [s]: it ends the run by itself within them.
    margin : float
        Wall time granted beyond them [s] (the launcher's ``progress_margin``).
    control_period : float
        The control period [s], with ``realtime_factor`` for a paced run.
    realtime_factor : float
        A paced run's factor (0: unpaced): a step may then take ``T / factor`` on purpose.

    Returns
    -------
    ProgressLimits
        The limits before step 0 and per step.
    """
    pace = control_period / realtime_factor if realtime_factor > 0.0 else 0.0
    per_step = max(step_timeout, FAULT_CONFIRM_S) + pace + margin
    return ProgressLimits(discovery_timeout + margin, per_step, step_timeout)


@dataclass
class _Watched:
    name: str
    pid: int
    path: str
    value: int | None = None
    version: tuple[int, int] | None = None
    t_moved: float = field(default_factory=time.monotonic)


class ProgressWatch:
    """The launcher's view of the progress files of the processes it started.

    Parameters
    ----------
    limits : ProgressLimits
        From :func:`progress_limits`.
    now : float, optional
        Monotonic time the run's processes were started (default: now).
    """

    def __init__(self, limits: ProgressLimits, now: float | None = None):
        self.limits = limits
        self.before_step0_s, self.per_step_s = limits.before_step0_s, limits.per_step_s
        self._t0 = time.monotonic() if now is None else now
        self._watched: dict[str, _Watched] = {}

    def add(self, name: str, pid: int, path: str) -> None:
        """Watch process ``name`` (``pid``) through its progress file ``path``."""
        self._watched[name] = _Watched(name, pid, path, t_moved=self._t0)

    def poll(self, now: float | None = None) -> None:
        """Read every progress file and note the ones that moved (or were rewritten)."""
        now = time.monotonic() if now is None else now
        for w in self._watched.values():
            version = _file_version(w.path)
            value = read_progress(w.path)
            if value is not None and (value != w.value or version != w.version):
                w.value, w.version, w.t_moved = value, version, now

    def stalled_s(self, name: str, now: float | None = None) -> float:
        """Return how long ``name``'s progress file has stood still [s]."""
        now = time.monotonic() if now is None else now
        return now - self._watched[name].t_moved

    def limit_s(self, name: str) -> float:
        """Return how long ``name``'s file may stand still in its present phase [s]."""
        value = self._watched[name].value
        return self.before_step0_s if value is None or value <= 0 else self.per_step_s

    def frozen(self, name: str, now: float | None = None) -> str | None:
        """Return the one line naming ``name`` if it has stood still beyond its limit.

        The recorder can record only what the clock steps: while the clock is watched,
        the recorder's stall counts from the later of its own progress and the clock's,
        and a clock beyond its own limit explains the recorder's stall (the clock is
        named, not the recorder). A recorder that froze is named by the clock's step
        timeout and, once the clock has ended the run, by the launcher.
        """
        w = self._watched.get(name)
        if w is None:
            return None
        stalled = self.stalled_s(name, now)
        clock = self._watched.get('clock')
        if name == 'recorder' and clock is not None:
            if self.frozen('clock', now) is not None:
                return None
            stalled = min(stalled, self.stalled_s('clock', now))
        if stalled <= self.limit_s(name):
            return None
        return frozen_line(name, w.pid, self.stalled_s(name, now))

    def describe(self, name: str, now: float | None = None) -> str | None:
        """Return the one line naming ``name`` with its stall and state, whatever its limit."""
        w = self._watched.get(name)
        return None if w is None else frozen_line(name, w.pid, self.stalled_s(name, now))

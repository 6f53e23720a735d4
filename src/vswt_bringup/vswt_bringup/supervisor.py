"""The processes of a run: its ROS domain, and the :class:`Supervisor` of its processes.

The supervisor starts them, watches them and stops them in order.

Every process a run starts dies with the launcher (:func:`vswt_bringup.children.popen`),
inherits the lock of the run's ROS domain (:class:`DomainReservation`) and writes its own
log, ``OUT/logs/<name>.log``. :meth:`Supervisor.stop` stops the clock first (its run end
lets every node finish and the recorder close the bag), then every other process with
SIGINT, SIGTERM, SIGKILL.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

from vswt_common.config import ConfigError
from vswt_common.nodes import NODES

from . import children
from .children import signal_name

#: The ROS domains a run reserves one of (without ``--domain-id``).
DOMAIN_RANGE = range(1, 101)

#: Wall time the nodes get to end by themselves after the clock ended a run [s].
END_GRACE_S = 5.0


def ros_environment(domain_id: int, base=None) -> dict:
    """Return the environment every vswt process runs with: loopback discovery, its own domain."""
    env = dict(os.environ if base is None else base)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env.pop('ROS_LOCALHOST_ONLY', None)
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    env['PYTHONUNBUFFERED'] = '1'
    return env


class DomainReservation:
    """An exclusive ROS_DOMAIN_ID for the lifetime of a run (a lock file per domain).

    A domain given explicitly (``--domain-id``) is used as given, without a lock: that is
    how the parts of one graph spread over several hosts (or network namespaces sharing a
    file system) join the same domain.
    """

    def __init__(self, preferred: int | None = None):
        self._handle = None
        if preferred is not None:
            if not 0 <= preferred <= 232:
                raise ConfigError(f'--domain-id {preferred} is out of range; use 0..232')
            self.domain_id = preferred
            return
        lock_dir = os.path.join(tempfile.gettempdir(), 'vswt-domains')
        os.makedirs(lock_dir, exist_ok=True)
        start = os.getpid() % len(DOMAIN_RANGE)
        candidates = list(DOMAIN_RANGE)[start:] + list(DOMAIN_RANGE)[:start]
        for domain in candidates:
            handle = open(os.path.join(lock_dir, f'{domain}.lock'), 'w')  # noqa: SIM115 (held)
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                handle.close()
                continue
            self.domain_id = domain
            self._handle = handle
            return
        raise ConfigError(f'no free ROS domain among {candidates[0]}..{candidates[-1]} '
                          f'(other vswt runs hold them); wait, or pass --domain-id')

    @property
    def fds(self) -> tuple[int, ...]:
        """The lock's file descriptor, for every child of the run to inherit.

        The lock is an ``flock`` on an open file description: it is released only when
        the last process holding a descriptor of it closes it, so a run whose launcher
        was killed keeps its domain until its last child has exited.
        """
        return () if self._handle is None else (self._handle.fileno(),)

    def release(self):
        """Release the domain: close and unlock its lock file."""
        if self._handle is not None:
            self._handle.close()
            self._handle = None



def program(name: str) -> str:
    """Return the path of node ``name``'s console script (``vswt-<name>``).

    Raises
    ------
    ConfigError
        If the script is not installed (one line naming it and ``make setup``).
    """
    script = NODES[name].script
    bindir = os.path.dirname(sys.executable)
    path = shutil.which(script, path=bindir + os.pathsep + os.environ.get('PATH', ''))
    if path is None:
        raise ConfigError(f'{script} not found; install the workspace with `make setup`')
    return path


def last_line(path: str) -> str:
    """Return the last non-empty line of the log ``path`` ('' if none or unreadable)."""
    try:
        with open(path, encoding='utf-8', errors='replace') as f:
            lines = [ln.strip() for ln in f if ln.strip()]
        return lines[-1] if lines else ''
    except OSError:
        return ''


def ended(returncode: int) -> str:
    """How a process ended: killed by a signal, stopped by a stop signal, or its code."""
    if returncode < 0:
        return f'killed by {signal_name(-returncode)}'
    if returncode - 128 in children.STOP_SIGNALS:
        return f'stopped by {signal_name(returncode - 128)}'
    return f'exited with code {returncode}'


def exit_text(returncode: int) -> str:
    """How a node's process ended, for the one-line report of a run that stopped."""
    text = ended(returncode)
    if returncode < 0:
        return f'died ({text})'
    return text if returncode - 128 in children.STOP_SIGNALS else f'{text} during the run'


def wait_for(procs, seconds: float) -> None:
    """Wait up to ``seconds`` for every process of ``procs`` to exit."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and any(p.poll() is None for p in procs):
        time.sleep(0.05)


def stop_processes(procs: dict, grace: float = 10.0) -> None:
    """Stop every live process of ``procs`` (name -> Popen).

    The clock first (its run end lets every node finish and the recorder close the bag), then SIGINT
    to all, then SIGTERM, then SIGKILL.
    """
    clock = procs.get('clock')
    if clock is not None and clock.poll() is None:
        try:
            clock.send_signal(signal.SIGINT)
            clock.send_signal(signal.SIGCONT)   # a stopped clock still ends the run
        except ProcessLookupError:
            pass
        wait_for([clock], grace)
        wait_for(list(procs.values()), 5.0)      # the nodes end with the run by themselves
    for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
        live = [p for p in procs.values() if p.poll() is None]
        if not live:
            return
        for p in live:
            try:
                p.send_signal(sig)
                if sig != signal.SIGKILL:   # a stopped process (kill -STOP) acts on it too
                    p.send_signal(signal.SIGCONT)
            except ProcessLookupError:
                pass
        wait_for(live, wait)


class Supervisor:
    """The processes of one run: started in order, watched, stopped in order.

    Parameters
    ----------
    logs_dir : str
        Directory of the processes' logs (``<name>.log``).
    env : dict
        Environment of every process (:func:`ros_environment`).
    keep_fds : tuple of int
        Descriptors every process inherits (the domain lock, :attr:`DomainReservation.fds`).
    rt_priority : int
        SCHED_FIFO priority of every process (0: none).
    """

    def __init__(self, logs_dir: str, env: dict, keep_fds=(), rt_priority: int = 0):
        self.logs_dir = logs_dir
        self.env = env
        self.keep_fds = tuple(keep_fds)
        self.rt_priority = rt_priority
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, str] = {}

    def start(self, name: str, args: list, command: list | None = None) -> subprocess.Popen:
        """Start node ``name`` (``vswt-<name>``, or ``command``), dying with the launcher.

        The clock's stderr stays the launcher's (its progress line); the recorder dies by
        SIGTERM with its parent (its bag closed), every other process by SIGKILL.
        """
        log_path = os.path.join(self.logs_dir, f'{name}.log')
        self.logs[name] = log_path
        with open(log_path, 'w', encoding='utf-8') as log:
            stderr = None if name == 'clock' else subprocess.STDOUT
            death = signal.SIGTERM if name == 'recorder' else signal.SIGKILL  # bag closed
            cmd = list(command) if command is not None else [program(name)]
            try:
                proc = children.popen(cmd + args, death_signal=death, keep_fds=self.keep_fds,
                                      rt_priority=self.rt_priority, stdout=log, stderr=stderr,
                                      stdin=subprocess.DEVNULL, env=self.env)
            except OSError as exc:
                raise ConfigError(f'--controller-cmd: cannot start {cmd[0]}: '
                                  f'{exc.strerror or exc}; give a command that runs here') \
                    from None
        self.procs[name] = proc
        return proc

    def write_pids(self, path: str) -> None:
        """Write ``{name: pid}`` of every started process to ``path`` (JSON)."""
        with open(path, 'w', encoding='utf-8') as f:
            json.dump({name: p.pid for name, p in self.procs.items()}, f)

    def log_line(self, name: str) -> str:
        """Return the last line of process ``name``'s log."""
        return last_line(self.logs[name])

    def exited(self) -> str | None:
        """Return the one line of the first process that has exited, None while all run."""
        for name, p in self.procs.items():
            rc = p.poll()
            if rc is not None:
                return (f'node {name!r} {exit_text(rc)}: '
                        f'{self.log_line(name) or "(no output)"} (log: {self.logs[name]})')
        return None

    def wait(self, seconds: float) -> None:
        """Wait up to ``seconds`` for every process to exit by itself."""
        wait_for(list(self.procs.values()), seconds)

    def stop(self, grace: float = 10.0) -> None:
        """Stop every live process in order (:func:`stop_processes`)."""
        stop_processes(self.procs, grace)

    def stopped_lines(self, skip=()) -> list[str]:
        """Return the one line of every live process in a stopped state (``kill -STOP``)."""
        from .progress import STOPPED_STATES, process_state
        lines = []
        for name, p in self.procs.items():
            if name in skip or p.poll() is not None:
                continue
            letter, word = process_state(p.pid)
            if letter in STOPPED_STATES:
                lines.append(f'{name} is frozen (state {letter}, {word})')
        return lines

    def stop_frozen(self, frozen: list[str]) -> str:
        """Stop a run whose clock or recorder froze; return the line naming it.

        A frozen clock is killed (it can send no run end); every other process is then
        stopped with SIGINT (and SIGCONT, so that a stopped recorder still closes its bag).
        """
        others = self.stopped_lines(skip=('clock', 'recorder'))
        clock = self.procs.get('clock')
        if clock is not None and any(line.startswith('clock ') for line in frozen) \
                and clock.poll() is None:
            clock.kill()
            clock.wait()
        self.stop()
        return '; '.join(frozen + others)

    def name_frozen(self, watch, code: int, message: str) -> tuple[int, str]:
        """After the clock ended a run with ``code``: name the processes that froze.

        Every node gets :data:`END_GRACE_S` to end by itself. A recorder still alive in a
        stopped state (``kill -STOP``) froze: it is named with how long its progress stood
        still (``watch``, a :class:`~.progress.ProgressWatch`), exit code
        :data:`~.progress.EXIT_FROZEN`. (One stuck otherwise, say in a deadlock, was named
        by the clock's step timeout, "did not record", and is stopped like any node.)
        Another node in a stopped state is named beside the clock's own reason (the clock
        named it already).
        """
        from .progress import EXIT_FROZEN, STOPPED_STATES, process_state
        self.wait(END_GRACE_S)
        lines = []
        recorder = self.procs.get('recorder')
        if recorder is not None and recorder.poll() is None \
                and process_state(recorder.pid)[0] in STOPPED_STATES:
            lines.append(watch.describe('recorder'))
            code = EXIT_FROZEN
        lines += self.stopped_lines(skip=('clock', 'recorder'))
        if not lines:
            return code, message
        return code, '; '.join([line for line in lines if line] + ([message] if message else []))

"""The processes of a run die with it, and stop signals stop it cleanly.

Two guarantees for every command that starts processes (``vswt run``, ``compare``,
``table1``, ``replay``):

- **Stop signals.** SIGINT, SIGTERM and SIGHUP are all handled like Ctrl-C. The first one
  sets a process-wide stop request (:func:`stop_requested`). Code that supervises child
  processes (the launcher's wait loop, a composed run's spin loop, a batch of runs)
  polls it, stops its children in order (the clock first, so the recorder closes the bag
  on the run end) and returns exit code ``128 + signal number``. Outside such a loop
  (:func:`supervising` not active) the first signal raises :class:`Stopped`, a
  ``KeyboardInterrupt``, in the main thread. Later signals are only counted: they never
  interrupt the clean-up of the first.
- **Parent death.** Every child is started with :func:`popen`, which asks the kernel
  (``prctl(PR_SET_PDEATHSIG)``) to signal the child when the launcher dies, even by
  SIGKILL, which no handler sees. The recorder gets SIGTERM, on which it closes its bag;
  every other node gets SIGKILL. A child whose parent is gone before the request took
  effect signals itself at once. The run's domain lock file descriptor is passed to every
  child (:func:`popen` ``keep_fds``), so the kernel releases the lock only once the last
  process of the run has exited.

**Test hook.** ``VSWT_TEST_NO_PDEATHSIG=1`` in the environment of the process that starts
the children makes :func:`popen` skip the parent-death request (:data:`NO_PDEATHSIG_ENV`).
Only the test suite sets it, to build a run whose children outlive a killed launcher and
prove that its orphan checks report them (tests/integration/test_signals.py); nothing
else may set it.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import threading
import time
from typing import TypedDict

from vswt_common import runner

from .linux import PR_SET_PDEATHSIG, prctl

#: The signals that stop a run like Ctrl-C (the same ones stop a node's process).
STOP_SIGNALS = runner.STOP_SIGNALS

#: Test hook: ``1`` in the starting process's environment disables the parent-death signal.
NO_PDEATHSIG_ENV = 'VSWT_TEST_NO_PDEATHSIG'


_stop = threading.Event()


class _StopState(TypedDict):
    """The stop request of this process: first signal, signals received, supervisors."""

    signum: int | None
    count: int
    supervising: int


_state: _StopState = {'signum': None, 'count': 0, 'supervising': 0}
_lock = threading.Lock()


class Stopped(KeyboardInterrupt):
    """A stop signal (SIGINT, SIGTERM or SIGHUP) received outside a supervising loop."""

    def __init__(self, signum: int):
        super().__init__(signal_name(signum))
        self.signum = signum

    @property
    def exit_code(self) -> int:
        """Exit status of a process ended by this signal: 128 + the signal number."""
        return 128 + self.signum


def signal_name(signum: int) -> str:
    """``'SIGTERM'`` for 15; ``'signal 99'`` for a number without a name."""
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f'signal {signum}'


def _handler(signum, frame) -> None:
    with _lock:
        _state['count'] += 1
        first = _state['signum'] is None
        if first:
            _state['signum'] = signum
        _stop.set()
        raise_now = first and _state['supervising'] == 0
    if raise_now and threading.current_thread() is threading.main_thread():
        raise Stopped(signum)


def install() -> None:
    """Handle SIGINT, SIGTERM and SIGHUP as stop requests (call from the main thread).

    A signal ignored when the program started (``nohup`` ignores SIGHUP) stays ignored,
    except SIGINT: a background job of a non-interactive shell inherits SIGINT ignored,
    and it must still stop on Ctrl-C sent to it.
    """
    for sig in STOP_SIGNALS:
        if sig != signal.SIGINT and signal.getsignal(sig) is signal.SIG_IGN:
            continue
        signal.signal(sig, _handler)


def request_stop(signum: int = signal.SIGINT) -> None:
    """Set the stop request as signal ``signum`` would, without raising (any thread).

    For a process whose stop comes from elsewhere than a signal (a campaign's worker
    told by its client): the supervising loops then stop their runs as on Ctrl-C.
    """
    with _lock:
        if _state['signum'] is None:
            _state['signum'] = int(signum)
        _stop.set()


def stop_requested() -> bool:
    """Whether a stop signal has been received."""
    return _stop.is_set()


def stop_signal() -> int | None:
    """Return the first stop signal received, or None."""
    return _state['signum']


def stop_signum() -> int:
    """Return the first stop signal received (SIGINT if none was, as :func:`stop_exit_code`)."""
    signum = _state['signum']
    return int(signal.SIGINT) if signum is None else int(signum)


def stop_exit_code() -> int:
    """``128 + signal number`` of the first stop signal (130 if none was received)."""
    return 128 + (_state['signum'] or signal.SIGINT)


def wait_for_stop(timeout: float) -> bool:
    """Sleep up to ``timeout`` seconds, waking at once on a stop request."""
    return _stop.wait(timeout)


@contextlib.contextmanager
def supervising():
    """While active, a stop signal only sets the stop request (the caller polls it)."""
    with _lock:
        _state['supervising'] += 1
    try:
        yield
    finally:
        with _lock:
            _state['supervising'] -= 1


def reset() -> None:
    """Forget an earlier stop request (tests; a long-lived process starting over)."""
    with _lock:
        _state['signum'] = None
        _state['count'] = 0
        _stop.clear()


def _die_with_parent(sig: int, parent: int, rt_priority: int = 0):
    with_death_signal = os.environ.get(NO_PDEATHSIG_ENV) != '1'    # the test hook above

    def preexec() -> None:
        if with_death_signal:
            prctl(PR_SET_PDEATHSIG, int(sig))
            if os.getppid() != parent:      # the parent died before the request took effect
                os.kill(os.getpid(), sig)
        if rt_priority > 0:                 # before exec: every thread of the child inherits it
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(rt_priority))
    return preexec


def popen(cmd, *, death_signal: int = signal.SIGKILL, keep_fds=(), rt_priority: int = 0,
          **kwargs) -> subprocess.Popen:
    """``subprocess.Popen`` of a child that the kernel signals when this process dies.

    Parameters
    ----------
    cmd : list of str
        The command.
    death_signal : int
        What the child gets when its parent dies (SIGTERM for a child that must clean up,
        such as the recorder closing its bag).
    keep_fds : sequence of int
        File descriptors the child inherits (the run's domain lock).
    rt_priority : int
        ``SCHED_FIFO`` priority of the child (0: the parent's scheduling), set before exec
        (``vswt run --realtime --rt-priority N``; checked by
        :func:`vswt_bringup.pacing.check_rt_priority`).
    **kwargs
        Passed to :class:`subprocess.Popen`.
    """
    return subprocess.Popen(cmd, preexec_fn=_die_with_parent(death_signal, os.getpid(),
                                                             int(rt_priority)),
                            pass_fds=tuple(keep_fds), **kwargs)


def communicate_until_stopped(proc: subprocess.Popen, grace: float = 30.0, watch=None):
    """``proc.communicate()``, passing a stop request on to the child as SIGINT.

    The child (a ``vswt run`` of its own) stops its run cleanly; after ``grace`` seconds
    it is killed. ``watch``, if given, is called about every 0.2 s and returns None or a
    line saying the child froze (:class:`vswt_bringup.progress.ProgressWatch`): the child is
    then killed at once, and the line returned beside its output. Returns ``(stdout,
    stderr, frozen)``.
    """
    sent = False
    frozen = None
    while True:
        try:
            stdout, stderr = proc.communicate(timeout=0.2)
            return stdout, stderr, frozen
        except subprocess.TimeoutExpired:
            if stop_requested() and not sent:
                proc.send_signal(signal.SIGINT)
                sent, deadline = True, time.monotonic() + grace
            elif sent and time.monotonic() > deadline:
                proc.kill()
            elif frozen is None and watch is not None:
                frozen = watch()
                if frozen:
                    proc.kill()

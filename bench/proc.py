"""Processes of the benchmarks: each dies with the bench (a parent-death signal).

``run`` is ``subprocess.run`` and ``popen`` is ``subprocess.Popen``, through
:func:`vswt_bringup.children.popen`: the kernel sends the child SIGTERM (a ``vswt``
command then stops its own nodes) or SIGKILL when the bench process dies, however it dies.
"""

from __future__ import annotations

import signal
import subprocess

from vswt_bringup import children


def popen(cmd, death_signal: int = signal.SIGKILL, **kwargs) -> subprocess.Popen:
    """``subprocess.Popen`` of a child that dies with this process."""
    return children.popen(list(map(str, cmd)), death_signal=death_signal, **kwargs)


def run(cmd, *, timeout: float | None = None, check: bool = False, capture_output=False,
        death_signal: int = signal.SIGTERM, **kwargs) -> subprocess.CompletedProcess:
    """``subprocess.run`` of a child that dies with this process (SIGTERM by default)."""
    if capture_output:
        kwargs.setdefault('stdout', subprocess.PIPE)
        kwargs.setdefault('stderr', subprocess.PIPE)
    with popen(cmd, death_signal=death_signal, **kwargs) as proc:
        try:
            out, err = proc.communicate(timeout=timeout)
        except BaseException:
            proc.kill()
            proc.wait()
            raise
    done = subprocess.CompletedProcess(proc.args, proc.returncode, out, err)
    if check:
        done.check_returncode()
    return done

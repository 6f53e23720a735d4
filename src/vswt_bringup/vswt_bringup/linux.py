"""The Linux ``prctl(2)`` call, looked up once (before any fork) for the modules that use it.

:mod:`vswt_bringup.children` asks for a parent-death signal (``PR_SET_PDEATHSIG``) in a
child between fork and exec, where no lookup should run; :mod:`vswt_bringup.pacing` sets
the clock thread's timer slack (``PR_SET_TIMERSLACK``).
"""

from __future__ import annotations

import ctypes

__all__ = ['PR_SET_PDEATHSIG', 'PR_SET_TIMERSLACK', 'prctl']

#: Signal the calling process gets when its parent thread dies (linux/prctl.h).
PR_SET_PDEATHSIG = 1
#: The calling thread's timer slack [ns] (linux/prctl.h).
PR_SET_TIMERSLACK = 29


def _lookup():
    try:
        function = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):          # not Linux
        return None
    function.argtypes = [ctypes.c_int, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong,
                         ctypes.c_ulong]
    function.restype = ctypes.c_int
    return function


_PRCTL = _lookup()


def prctl(option: int, arg2: int = 0) -> None:
    """Call ``prctl(option, arg2, 0, 0, 0)``.

    Raises
    ------
    OSError
        The call failed (its errno), or the system has no ``prctl`` (errno ENOSYS).
    """
    if _PRCTL is None:
        raise OSError(38, 'prctl is not available on this system')
    if _PRCTL(int(option), int(arg2), 0, 0, 0) != 0:
        errno = ctypes.get_errno()
        raise OSError(errno, f'prctl({option}) failed')

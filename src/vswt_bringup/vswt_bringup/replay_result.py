"""The outcome of a playback of ``vswt replay``: its exit code, message and counts.

ROS-free: :class:`PlayResult` is what :meth:`vswt_bringup.replay_node.Player.play` returns,
:class:`StopPlayback` what ends a playback early.
"""

from __future__ import annotations

import signal
from dataclasses import dataclass, field

from vswt_common.exit_codes import ExitCode, stopped_by

EXIT_OK, EXIT_FAULT, EXIT_STEP_TIMEOUT, EXIT_DISCOVERY_TIMEOUT = (
    ExitCode.OK, ExitCode.FAULT, ExitCode.STEP_TIMEOUT, ExitCode.DISCOVERY_TIMEOUT)
EXIT_INTERRUPTED = stopped_by(signal.SIGINT)


@dataclass
class PlayResult:
    """Outcome of a playback: exit code, message, steps and messages played, times."""

    exit_code: int = EXIT_OK
    message: str = ''
    steps: int = 0
    messages: int = 0
    first_ns: int | None = None
    last_ns: int | None = None
    wall_time: float = 0.0          # from the first published step to the end
    #: topic -> messages played
    per_topic: dict[str, int] = field(default_factory=dict)

    def interrupted(self, exc: BaseException) -> None:
        """Note a stop signal (``vswt_bringup.children.Stopped`` names it) or a Ctrl-C."""
        at = f' at t = {self.last_ns * 1e-9:.3f} s' if self.last_ns is not None else ''
        self.exit_code = getattr(exc, 'exit_code', EXIT_INTERRUPTED)
        self.message = (f'stopped by {exc}{at}' if getattr(exc, 'signum', None)
                        else f'interrupted{at}')


class StopPlayback(Exception):
    """Raised to end a playback with an exit code and a message."""

    def __init__(self, code: int, message: str):
        super().__init__(message)
        self.code = code
        self.message = message

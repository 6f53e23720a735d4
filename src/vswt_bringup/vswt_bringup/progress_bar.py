"""The progress line of the clock and of the replay player on stderr.

``[#########---------------------]     3.00/10.00 s sim     5120 steps/s``: redrawn in
place at most every 0.25 s on a terminal, one line every 10 s otherwise (a log file).
ROS-free.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

#: Characters of the bar.
BAR_WIDTH = 30
#: Shortest wall time between two lines [s]: on a terminal, in a log file.
EVERY_TTY_S, EVERY_LOG_S = 0.25, 10.0


def progress_line(fraction: float, t_s: float, total_s: float, steps_per_s: float) -> str:
    """Return the line: a bar of ``fraction`` (clipped to 0..1), sim time and stepping rate."""
    n = int(BAR_WIDTH * min(max(fraction, 0.0), 1.0))
    return (f'[{"#" * n}{"-" * (BAR_WIDTH - n)}] {t_s:8.2f}/{total_s:.2f} s sim  '
            f'{steps_per_s:7.0f} steps/s')


class ProgressBar:
    """A throttled progress line on ``stream`` (stderr), started at the first step.

    Parameters
    ----------
    enabled : bool
        False: every call does nothing.
    stream : file, optional
        Where the line goes (default ``sys.stderr``); redrawn in place if it is a terminal.
    """

    def __init__(self, enabled: bool, stream: TextIO | None = None):
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty()
        self.t_start: float | None = None     # monotonic time of the first step
        self._last = 0.0

    def start(self) -> None:
        """Mark the first step: the rate counts from here."""
        self.t_start = time.monotonic()

    def show(self, fraction: float, t_s: float, total_s: float, steps: int,
             force: bool = False) -> None:
        """Write the line for ``steps`` steps done, unless one was written just before.

        ``force`` writes it whatever the time and, on a terminal, ends it (the last line).
        """
        if not self.enabled or self.t_start is None:
            return
        now = time.monotonic()
        if not force and now - self._last < (EVERY_TTY_S if self.tty else EVERY_LOG_S):
            return
        self._last = now
        rate = steps / max(now - self.t_start, 1e-9)
        line = progress_line(fraction, t_s, total_s, rate)
        if self.tty:
            self.stream.write('\r' + line + ('\n' if force else ''))
        else:
            self.stream.write(line + '\n')
        self.stream.flush()

    def end_line(self) -> None:
        """End a line redrawn in place (before another message on a terminal)."""
        if self.enabled and self.tty:
            self.stream.write('\n')
            self.stream.flush()

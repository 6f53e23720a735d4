"""The exit codes of vswt's commands and nodes, defined once.

Every process of a run and every ``vswt`` command ends with one of these (or ``128 + N``
when signal N stopped it: :func:`stopped_by`). docs/reliability.md and the README list
them; ``vswt compare`` and ``vswt campaign`` read them back from their child runs.
"""

from __future__ import annotations

from enum import IntEnum


class ExitCode(IntEnum):
    """Exit codes (``int`` values: ``sys.exit(ExitCode.FAULT)`` exits 3)."""

    #: The run completed every step of its horizon (a command did what it was asked).
    OK = 0
    #: A command failed in a way of its own (e.g. a campaign with a failed case).
    FAILED = 1
    #: Bad input: a parameter file, a value out of range, an unknown name, a corrupt
    #: recording; one line names the problem and the fix, and nothing is started.
    BAD_INPUT = 2
    #: A node's fault stopped the run (overspeed, stall, a command outside the limits, a
    #: non-finite estimate, ROSCO's error, two writers of one loop topic).
    FAULT = 3
    #: A step did not complete within the clock's ``step_timeout``.
    STEP_TIMEOUT = 4
    #: The graph was not complete within the clock's ``discovery_timeout``.
    DISCOVERY_TIMEOUT = 5
    #: The clock or the recorder made no progress (a frozen process; the launcher's watch).
    FROZEN = 7


#: Exit codes of a run that say nothing about the law (the run is deterministic; a frozen
#: process is the machine's, not the law's): a
#: comparison or a campaign runs such a case again.
RETRY_CODES = (ExitCode.STEP_TIMEOUT, ExitCode.DISCOVERY_TIMEOUT, ExitCode.FROZEN)


def stopped_by(signum: int) -> int:
    """Return the exit code of a process stopped by signal ``signum`` (128 + N)."""
    return 128 + int(signum)

"""Under ``VSWT_REQUIRE_ALL=1`` (set by .ci/run) a skipped test fails the run.

A test that skips proves nothing, and a green run with skips in it says less than it
seems to. With ``VSWT_REQUIRE_ALL=1`` every skip -- ``pytest.skip``, ``importorskip`` of a
whole module, a ``skipif`` marker, :func:`require` -- is turned into a failure, unless
its reason matches a line of the allow-list :data:`ALLOWED_SKIPS` (``tests/allowed_skips.txt``,
printed by .ci/run before the suite runs; ``VSWT_ALLOWED_SKIPS=PATH`` names another file).
A line is an :mod:`fnmatch` pattern over the whole reason (``*`` for any text); blank
lines and lines starting with ``#`` are comments. Expected failures (``xfail``) are left
alone.

The hooks are imported by tests/conftest.py; they work the same in pytest-xdist workers
(each worker changes its own reports before the controller sees them).
"""

from __future__ import annotations

import fnmatch
import os
from pathlib import Path

import pytest

#: The allow-list of skip reasons (one fnmatch pattern a line).
ALLOWED_SKIPS = Path(__file__).resolve().parent / 'allowed_skips.txt'

#: Environment switch that makes skips fail (CI: nothing may skip unless allowed).
REQUIRE_ALL_ENV = 'VSWT_REQUIRE_ALL'

#: Environment variable naming another allow-list file.
ALLOWED_SKIPS_ENV = 'VSWT_ALLOWED_SKIPS'


def require_all() -> bool:
    """Whether ``VSWT_REQUIRE_ALL=1``: a missing prerequisite fails instead of skipping."""
    return os.environ.get(REQUIRE_ALL_ENV) == '1'


def require(reason: str):
    """Skip with ``reason``, or fail under ``VSWT_REQUIRE_ALL=1`` (CI: nothing may skip)."""
    if require_all():
        pytest.fail(f'{reason} ({REQUIRE_ALL_ENV}=1: a missing prerequisite fails)')
    pytest.skip(reason)


def allowed_patterns(path: Path | None = None) -> list[str]:
    """Return the allow-list's patterns (``path``, else ``VSWT_ALLOWED_SKIPS``, else the file)."""
    path = Path(path or os.environ.get(ALLOWED_SKIPS_ENV) or ALLOWED_SKIPS)
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as exc:
        raise pytest.UsageError(f'{path}: cannot read the allow-list of skips ({exc.strerror});'
                                f' create it (it may be empty) or set {ALLOWED_SKIPS_ENV}') \
            from None
    return [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.startswith('#')]


def skip_reason(report) -> str:
    """Return the reason of a skipped report (``'Skipped: '`` taken off)."""
    longrepr = report.longrepr
    reason = longrepr[2] if isinstance(longrepr, tuple) and len(longrepr) == 3 else str(longrepr)
    return reason[len('Skipped: '):] if reason.startswith('Skipped: ') else reason


def is_allowed(reason: str, patterns: list[str]) -> bool:
    """Whether ``reason`` matches one of ``patterns`` as a whole (fnmatch, case-sensitive)."""
    return any(fnmatch.fnmatchcase(reason, p) for p in patterns)


def _fail_skip(report) -> None:
    """Turn a skipped ``report`` into a failure naming the reason and the fix."""
    if not report.skipped or hasattr(report, 'wasxfail') or not require_all():
        return
    reason = skip_reason(report)
    if is_allowed(reason, allowed_patterns()):
        return
    where = os.environ.get(ALLOWED_SKIPS_ENV) or 'tests/allowed_skips.txt'
    report.outcome = 'failed'
    report.longrepr = (f'skipped under {REQUIRE_ALL_ENV}=1 and not in {where}: {reason} '
                       '(provide what the test needs, or allow the reason there)')


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Fail a skip in setup or in the test itself under ``VSWT_REQUIRE_ALL=1``."""
    outcome = yield
    _fail_skip(outcome.get_result())


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    """Fail a module skipped while collected (``importorskip``) under ``VSWT_REQUIRE_ALL=1``."""
    outcome = yield
    _fail_skip(outcome.get_result())

"""Fixtures of the fuzz tests: the peak-RSS bound, the real inputs mutated, the counts.

``make fuzz`` runs this directory with ``VSWT_FUZZ_EXAMPLES`` (>= 10,000 inputs a reader);
``make test`` collects it too, as a smoke of a few derandomized inputs a reader
(:mod:`fuzzlib`). The counts of every reader (inputs accepted, inputs refused in one line)
are printed at the end and written to ``VSWT_FUZZ_COUNTS`` when set.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from fuzzlib import COUNTS, EXAMPLES, RSS_BOUND_MB, peak_rss_mb

ROOT = Path(__file__).resolve().parents[2]


def _address_space_mb() -> float:
    with open('/proc/self/statm') as f:
        return int(f.read().split()[0]) * os.sysconf('SC_PAGE_SIZE') / 2 ** 20


@pytest.fixture(autouse=True)
def address_space_cap():
    """Cap this process's address space, during each fuzz test, at its size plus 4 x the bound.

    An input that asks for more gets a MemoryError (a failure naming it) instead of the
    machine's OOM killer ending the run -- and other processes with it. The cap is lifted
    after the test: the other tests of a ``make test`` worker start ROS graphs.
    """
    import resource
    old = resource.getrlimit(resource.RLIMIT_AS)
    cap = int((_address_space_mb() + 4 * RSS_BOUND_MB) * 2 ** 20)
    resource.setrlimit(resource.RLIMIT_AS, (cap, old[1]))
    yield
    resource.setrlimit(resource.RLIMIT_AS, old)


@pytest.fixture(autouse=True)
def rss_bound():
    """Fail a fuzz test whose inputs grew the process's peak RSS by more than the bound."""
    before = peak_rss_mb()
    yield
    grown = peak_rss_mb() - before
    assert grown <= RSS_BOUND_MB, (f'peak RSS grew by {grown:.0f} MiB over the run '
                                   f'(bound {RSS_BOUND_MB:g} MiB, VSWT_FUZZ_RSS_MB)')


@pytest.fixture(scope='session')
def core_run(tmp_path_factory) -> Path:
    """Return a real run directory with its bag: 2 s of Region II in the core engine (no ROS)."""
    out = tmp_path_factory.mktemp('fuzz_run') / 'run'
    vswt = Path(sys.executable).with_name('vswt')
    proc = subprocess.run(
        [str(vswt), 'run', '--engine', 'core', '--bag', 'always', '--horizon', '2',
         '--scenario', str(ROOT / 'config' / 'scenarios' / 'region2.yaml'), '--out', str(out),
         '--no-progress'],
        capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (out / 'bag' / 'metadata.yaml').is_file()
    return out


@pytest.fixture(scope='session')
def bag_files(core_run) -> dict[str, bytes]:
    """Return the bag of :func:`core_run`: file name -> bytes (metadata.yaml, the .mcap)."""
    return {p.name: p.read_bytes() for p in sorted((core_run / 'bag').iterdir())}


@pytest.fixture
def scratch(tmp_path) -> Path:
    """Return a directory the fuzz test rewrites for every input."""
    return tmp_path


def pytest_terminal_summary(terminalreporter):
    """Print the inputs per reader; write them to ``VSWT_FUZZ_COUNTS`` if set."""
    if not COUNTS:
        return
    tr = terminalreporter
    tr.section(f'fuzz inputs per reader (VSWT_FUZZ_EXAMPLES={EXAMPLES})')
    for reader in sorted(COUNTS):
        c = COUNTS[reader]
        tr.write_line(f'{reader:28s} {c["ok"] + c["error"]:7d} inputs: {c["ok"]:7d} accepted, '
                      f'{c["error"]:7d} refused in one line (exit 2)')
    path = os.environ.get('VSWT_FUZZ_COUNTS')
    if path:
        worker = os.environ.get('PYTEST_XDIST_WORKER')
        target = f'{path}.{worker}' if worker else path
        Path(target).write_text(json.dumps({k: dict(v) for k, v in COUNTS.items()}, indent=2,
                                           sort_keys=True) + '\n')

"""Fixtures of the integration tests (their helpers are in helpers.py).

Every process a test starts must be gone when the test ends: :func:`no_process_left`
(autouse) fails the test otherwise, and kills what is left so the next test starts clean.
"""

import os
import signal
import time

import pytest
from helpers import LEFTOVER_GRACE_S, ROOT, run_cli, vswt_processes


@pytest.fixture(autouse=True)
def no_process_left():
    """Fail the test if any vswt process is still alive after it (then kill them)."""
    before = set(vswt_processes())
    yield
    deadline = time.monotonic() + LEFTOVER_GRACE_S
    left = {}
    while time.monotonic() < deadline:
        left = {p: c for p, c in vswt_processes().items() if p not in before}
        if not left:
            return
        time.sleep(0.2)
    for pid in left:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    pytest.fail(f'{len(left)} vswt process(es) outlived the test: '
                + '; '.join(f'{p}: {c[:120]}' for p, c in left.items()))


@pytest.fixture
def short_region2(tmp_path):
    """Write a 1.5 s copy of the Region II scenario (150 steps)."""
    import yaml
    with open(ROOT / 'config' / 'scenarios' / 'region2.yaml') as f:
        data = yaml.safe_load(f)
    data['clock']['ros__parameters']['horizon'] = 1.5
    path = tmp_path / 'region2_short.yaml'
    with open(path, 'w') as f:
        yaml.safe_dump(data, f)
    return path


#: Steps of the session's recorded table1 run (1.5 s at 0.01 s).
RECORDED_STEPS = 150
_RUNS: dict = {}


@pytest.fixture(scope='session')
def recorded(tmp_path_factory):
    """Run directory of a 1.5 s table1 run (recorded once per session; replay and readers)."""
    if 'table1' not in _RUNS:
        out = tmp_path_factory.getbasetemp() / 'replay-recorded-table1'
        proc = run_cli(['run', '--scenario', ROOT / 'config' / 'scenarios' / 'table1.yaml',
                        '--horizon', RECORDED_STEPS * 0.01, '--out', out, '--no-progress'])
        assert proc.returncode == 0, proc.stdout + proc.stderr
        _RUNS['table1'] = out
    return _RUNS['table1']

"""Every shell block of docs/writing-a-controller.md runs as written and does what it says.

Each ```sh / ```bash block is run by ``bash -e`` in a temporary directory that looks like
the repository root (``config``, ``examples`` and ``.venv`` linked), with the venv's
``bin/`` first on PATH (the doc's ``. .venv/bin/activate``), loopback discovery, a
reserved domain and no other ROS variable (no ``AMENT_PREFIX_PATH``: what a command
started by hand needs, the block sets). A domain the block names itself
(``--domain-id N``) is reserved by the launcher's own lock file
(``/tmp/vswt-domains/N.lock``) while the block runs. What the page says a command leaves
or prints is checked too.
"""

import fcntl
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from helpers import BIN, ROOT, ros_env

DOC = ROOT / 'docs' / 'writing-a-controller.md'
BLOCK = re.compile(r'^```(?:sh|bash)\n(.*?)^```', re.S | re.M)
#: Wall seconds a block may take (its runs are short: `--horizon 2`).
BLOCK_TIMEOUT_S = 600
#: Wall seconds to wait for a domain another run of this test holds.
LOCK_TIMEOUT_S = 600


def shell_blocks() -> list[str]:
    return BLOCK.findall(DOC.read_text(encoding='utf-8'))


def test_the_page_has_shell_blocks_with_short_horizons():
    blocks = shell_blocks()
    assert blocks, f'no ```sh block in {DOC}'
    for block in blocks:
        for line in block.splitlines():
            if re.match(r'\s*vswt (run|compare|campaign|table1)\b', line):
                assert '--horizon' in line, f'a long run in the doc (add --horizon): {line}'


def _hold_domain(domain: int):
    """Open and flock the launcher's lock file of ``domain`` (waiting for another holder)."""
    lock_dir = Path(tempfile.gettempdir()) / 'vswt-domains'
    lock_dir.mkdir(exist_ok=True)
    handle = open(lock_dir / f'{domain}.lock', 'w')  # noqa: SIM115 (held while the block runs)
    deadline = time.monotonic() + LOCK_TIMEOUT_S
    while True:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return handle
        except OSError:
            if time.monotonic() > deadline:
                handle.close()
                pytest.fail(f'domain {domain} stayed locked for {LOCK_TIMEOUT_S} s')
            time.sleep(1.0)


def _workdir(tmp_path: Path) -> Path:
    work = tmp_path / 'repo'
    work.mkdir()
    for name in ('config', 'examples'):
        (work / name).symlink_to(ROOT / name)
    (work / '.venv').symlink_to(Path(sys.prefix))
    return work


def _run_block(block: str, work: Path, env: dict) -> subprocess.CompletedProcess:
    script = work / 'block.sh'
    script.write_text(block, encoding='utf-8')
    proc = subprocess.Popen(['bash', '-e', str(script)], cwd=work, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=BLOCK_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        pytest.fail(f'the block did not end within {BLOCK_TIMEOUT_S} s:\n{block}\n{err[-3000:]}')
    finally:
        try:            # a background job the block left behind (it failed half-way)
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def _run_dirs(work: Path) -> list[Path]:
    return sorted(p.parent for p in (work / 'runs').glob('*/summary.json'))


@pytest.mark.parametrize('index', range(len(shell_blocks())))
def test_a_shell_block_of_the_page_runs_as_written(index, tmp_path):
    from vswt_bringup.launch import DomainReservation
    block = shell_blocks()[index]
    work = _workdir(tmp_path)
    reservation = DomainReservation()
    env = ros_env(reservation.domain_id)
    env['PATH'] = f'{BIN}{os.pathsep}{env.get("PATH", "")}'
    env['VIRTUAL_ENV'] = sys.prefix
    # a user's shell after `. .venv/bin/activate` has no ROS variables: what the block's
    # commands need of them, the block (or vswt for its children) must set itself
    for name in ('AMENT_PREFIX_PATH', 'RMW_IMPLEMENTATION', 'PYTHONPATH'):
        env.pop(name, None)
    named = sorted({int(d) for d in re.findall(r'--domain-id (\d+)', block)})
    locks = [_hold_domain(d) for d in named]
    try:
        done = _run_block(block, work, env)
    finally:
        for handle in locks:
            handle.close()
        reservation.release()
    assert done.returncode == 0, (f'block {index} exited {done.returncode}:\n{block}\n'
                                  f'stdout: {done.stdout[-2000:]}\nstderr: {done.stderr[-3000:]}')
    runs = _run_dirs(work)
    starts = len(re.findall(r'^\s*vswt run\b', block, re.M))
    assert len(runs) == starts, f'{starts} runs in the block, {len(runs)} run directories'
    summaries = [json.loads((run / 'summary.json').read_text()) for run in runs]
    if '--controller-cmd' in block:
        # "Its output goes to RUN/logs/controller.log"; --controller-name: its name in the
        # summary
        label = re.search(r'--controller-name (\S+)', block).group(1)
        (mine,) = [run for run, s in zip(runs, summaries, strict=False) if s['controller'] == label]
        assert (mine / 'logs' / 'controller.log').is_file()
    for domain in named:
        # "The launcher prints the domain and the parameter files to use"
        said = [line for line in done.stderr.splitlines()
                if f'ROS_DOMAIN_ID {domain}' in line]
        assert said and '--params-file' in said[0], done.stderr[-3000:]
    for run, summary in zip(runs, summaries, strict=False):
        assert (summary['exit_code'], summary['status']) == (0, 'completed'), run
        assert summary['steps_completed'] == summary['steps_expected'] > 0, run

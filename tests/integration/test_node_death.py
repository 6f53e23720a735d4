"""A node that dies mid-run: the clock names it and the step, the bag stays readable."""

import json
import os
import signal
import subprocess
import time

import pytest
import yaml

from conftest import BIN, ROOT, ros_env


def _start_run(tmp_path, step_timeout=3.0, scenario='region2'):
    with open(ROOT / 'config' / 'scenarios' / f'{scenario}.yaml') as f:
        data = yaml.safe_load(f)
    data['clock']['ros__parameters'].update(horizon=600.0, step_timeout=step_timeout)
    scenario = tmp_path / 'long.yaml'
    scenario.write_text(yaml.safe_dump(data))
    out = tmp_path / 'run'
    proc = subprocess.Popen([str(BIN / 'vswt'), 'run', '--scenario', str(scenario), '--out',
                             str(out), '--no-progress'], cwd=ROOT, env=ros_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return proc, out


def _wait_for_steps(out, proc, timeout=60.0):
    """Wait until the clock is stepping (the bag file grows past its first chunk)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        mcap = list((out / 'bag').glob('*.mcap')) if (out / 'bag').exists() else []
        if mcap and mcap[0].stat().st_size > 20_000 and (out / 'processes.json').exists():
            return json.loads((out / 'processes.json').read_text())
        time.sleep(0.2)
    pytest.fail('the run did not start stepping')


GRAPHS = {'region2': {'wind', 'plant', 'swtc'},
          'table1': {'wind', 'plant', 'smo', 'nfdo', 'openloop'}}


@pytest.mark.parametrize('victim, scenario', [('plant', 'region2'), ('wind', 'region2'),
                                              ('swtc', 'region2'), ('smo', 'table1'),
                                              ('nfdo', 'table1')])
def test_killed_node_stops_the_run(tmp_path, victim, scenario):
    from rosbags.highlevel import AnyReader
    proc, out = _start_run(tmp_path, scenario=scenario)
    try:
        pids = _wait_for_steps(out, proc)
        os.kill(pids[victim], signal.SIGKILL)
        t_kill = time.monotonic()
        stdout, stderr = proc.communicate(timeout=60)
        elapsed = time.monotonic() - t_kill
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 4, stdout + stderr
    clock = [ln for ln in stderr.splitlines() if ln.startswith('vswt-clock:')]
    assert len(clock) == 1, stderr
    assert f"'{victim}'" in clock[0] and 'did not finish step' in clock[0], clock
    assert 'last completed step' in clock[0]
    # the launcher names the dead node alone, and the last completed step
    launcher = [ln for ln in stderr.splitlines() if ln.startswith('vswt run:')]
    assert len(launcher) == 1, stderr
    assert f"node '{victim}' died (killed by SIGKILL)" in launcher[0], launcher
    assert 'the run stopped after step' in launcher[0]
    for other in GRAPHS[scenario] - {victim}:
        assert f"'{other}'" not in launcher[0]
    assert elapsed < 3.0 + 30.0      # step timeout, then a clean stop of the others
    # every other process is gone
    for name, pid in json.loads((out / 'processes.json').read_text()).items():
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
    # the bag was closed cleanly and holds every step up to the fault
    assert (out / 'bag' / 'metadata.yaml').exists()
    with AnyReader([out / 'bag']) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts['/clock'] > 10
    assert counts['/command'] >= counts['/clock'] - 1

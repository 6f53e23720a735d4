"""A node that dies mid-run: the clock names it and the step, the bag stays readable.

What the bag must hold follows from the lockstep contract (``vswt_common.lockstep``) and
the recorder: the launcher reports the last step K of which the recorder holds every
expected message. Every topic holds each of its steps 0 .. K exactly once, and no more
than ``recorder_window`` steps beyond (the clock never lets the recorder lag further). Of
step K + 1 some topic is missing, and the clock names exactly the nodes that publish the
missing topics (found through the ROS graph; a dead one as "no node publishes ... any
more"): the victim and the nodes it left without inputs.
"""

import json
import os
import re
import signal
import subprocess
import time

import pytest
import yaml
from bag_checks import closed_bag_counts
from helpers import BIN, ROOT, ros_env

#: Step timeout of the clock [wall s]: how long a healthy node may take for one step on a
#: loaded machine before the run is aborted. The killed node misses its step, so every
#: case waits this long once; 3 s blamed healthy nodes on a loaded 2-core machine.
HEALTHY_STEP_TIMEOUT = 20.0

#: Wall time from starting a run until it steps (discovery of up to seven processes).
START_TIMEOUT = 90.0

#: Wall time for the others to stop once the clock has given up on the victim.
STOP_TIMEOUT = 60.0

#: Control period of every scenario here [ns].
PERIOD_NS = 10_000_000

#: topic -> node publishing it; ``/command`` is the controller's
PRODUCERS = {
    '/clock': 'clock',
    '/wind': 'wind',
    '/rotor_speed': 'plant',
    '/truth/plant_state': 'plant',
    '/state_estimate': 'smo',
    '/disturbance_estimate': 'nfdo',
}

#: Steps the recorder may lag the clock by (the clock's default ``recorder_window``).
RECORDER_WINDOW = 10

#: case -> (scenario file, controller, observers, extra parameter files)
GRAPHS = {
    'region2': ('region2', 'swtc', (), ()),
    'table1': ('table1', 'openloop', ('smo', 'nfdo'), ()),
    'region3-qsmc': ('region3', 'qsmc', ('smo', 'nfdo'),
                     ('config/variants/corrected/qsmc_region3.yaml',)),
}


def _start_run(tmp_path, graph):
    """Start a 600 s run of ``graph`` as its own process group; returns (process, run dir)."""
    scenario_name, controller, _observers, params = GRAPHS[graph]
    with open(ROOT / 'config' / 'scenarios' / f'{scenario_name}.yaml') as f:
        data = yaml.safe_load(f)
    data['vswt']['ros__parameters']['controller'] = controller
    data['clock']['ros__parameters'].update(horizon=600.0, step_timeout=HEALTHY_STEP_TIMEOUT)
    scenario = tmp_path / 'long.yaml'
    scenario.write_text(yaml.safe_dump(data))
    out = tmp_path / 'run'
    cmd = [str(BIN / 'vswt'), 'run', '--scenario', str(scenario), '--out', str(out),
           '--no-progress']
    for path in params:
        cmd += ['--params', str(ROOT / path)]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=ros_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL,
                            start_new_session=True)
    return proc, out


def _wait_for_steps(out, proc, timeout=START_TIMEOUT):
    """Wait until the clock is stepping (the bag file grows past its first chunk)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        mcap = list((out / 'bag').glob('*.mcap')) if (out / 'bag').exists() else []
        if mcap and mcap[0].stat().st_size > 20_000 and (out / 'processes.json').exists():
            return json.loads((out / 'processes.json').read_text())
        time.sleep(0.2)
    pytest.fail('the run did not start stepping')


def _bag_steps(bag_dir):
    """Return the steps of every message per step topic (from the log time = header stamp)."""
    from rosbags.highlevel import AnyReader
    steps = {}
    with AnyReader([bag_dir]) as reader:
        for conn, log_ns, raw in reader.messages():
            if conn.topic == '/vswt/events':
                msg = reader.deserialize(raw, conn.msgtype)
                raise AssertionError(f'a node reported a fault: {msg}')
            if conn.topic in PRODUCERS or conn.topic == '/command':
                assert log_ns % PERIOD_NS == 0, (conn.topic, log_ns)
                steps.setdefault(conn.topic, []).append(log_ns // PERIOD_NS)
    return steps


@pytest.mark.parametrize('victim, graph', [('plant', 'region2'), ('wind', 'region2'),
                                           ('swtc', 'region2'), ('smo', 'table1'),
                                           ('nfdo', 'table1'), ('qsmc', 'region3-qsmc')])
def test_killed_node_stops_the_run(tmp_path, victim, graph):
    proc, out = _start_run(tmp_path, graph)
    try:
        pids = _wait_for_steps(out, proc)
        os.kill(pids[victim], signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=HEALTHY_STEP_TIMEOUT + STOP_TIMEOUT)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 4, stdout + stderr
    _scenario, controller, observers, _params = GRAPHS[graph]
    # the launcher names the dead node alone, and the last step every node completed
    launcher = [ln for ln in stderr.splitlines() if ln.startswith('vswt run:')]
    assert len(launcher) == 1, stderr
    assert f"node '{victim}' died (killed by SIGKILL)" in launcher[0], launcher
    for other in {'wind', 'plant', controller, *observers} - {victim}:
        assert f"'{other}'" not in launcher[0]
    last = re.search(r'the run stopped after step (\d+) ', launcher[0])
    assert last, launcher
    last = int(last.group(1))
    assert last >= 10, launcher                     # killed while stepping
    # the clock names the step it waited for (the next one), the last completed one, and
    # every node that did not finish it: the victim and the nodes it left without inputs
    clock = [ln for ln in stderr.splitlines() if ln.startswith('vswt-clock:')]
    assert len(clock) == 1, stderr
    late = re.match(r'vswt-clock: node\(s\) (.+) did not finish step (\d+) \(t = [0-9.]+ s\) '
                    r'within (\S+) s; last completed step: (\d+);', clock[0])
    assert late, clock
    assert (int(late.group(2)), float(late.group(3)), int(late.group(4))) == \
        (last + 1, HEALTHY_STEP_TIMEOUT, last), clock
    late = set(re.findall(r"'([^']+)'", late.group(1)))
    assert victim in late, clock
    # every other process is gone
    for _name, pid in json.loads((out / 'processes.json').read_text()).items():
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
    # the bag was closed cleanly; every topic holds each step 0 .. last once, and at most
    # the recorder window beyond
    counts = closed_bag_counts(out / 'bag')
    steps = _bag_steps(out / 'bag')
    assert {t: len(got) for t, got in steps.items()} == {t: counts[t] for t in steps}
    producers = {**PRODUCERS, '/command': controller}
    nodes = {'wind', 'plant', controller, *observers}
    assert set(steps) == {t for t, n in producers.items() if n in nodes | {'clock'}}
    for topic, got in steps.items():
        assert sorted(got) == list(range(len(got))), (topic, sorted(got)[-3:])
        assert last + 1 <= len(got) <= last + 2 + RECORDER_WINDOW, (topic, len(got), last)
    # the bag and the clock agree on who did not publish for step K + 1
    missing = {t for t, got in steps.items() if len(got) == last + 1}
    assert missing, steps
    assert late == {producers[t] for t in missing}, (clock, missing)

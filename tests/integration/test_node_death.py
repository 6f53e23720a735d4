"""A node that dies mid-run: the clock names it and the step, the bag stays readable.

What the bag must hold follows from the lockstep protocol (``vswt_common.lockstep``) and
the recorder: the launcher reports the last step K every node acknowledged, so the clock
has published ``/clock`` for steps 0 .. K + 1 (it starts K + 1 only once K is done) and
never K + 2. Every node published each output of steps 0 .. K before acknowledging them,
and the recorder, alive throughout, holds every message the graph published. Of step
K + 1 the bag holds exactly what the live nodes could compute from the inputs they got:
an output of a live node whose inputs of K + 1 all certainly exist certainly exists; an
output of the victim, or of a node fed by one, may exist (it depends on where in the step
the kill lands); nothing downstream of a missing input exists.
"""

import json
import os
import re
import signal
import subprocess
import time

import pytest
import yaml

from conftest import BIN, ROOT, ros_env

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

#: topic -> (node publishing it, the topics of step k that node waits for before it
#: publishes it at step k); ``/command`` is the controller's, see CONTROLLER_INPUTS.
PRODUCERS = {
    '/clock': ('clock', ()),
    '/wind': ('wind', ('/clock',)),
    '/rotor_speed': ('plant', ('/wind',)),
    '/truth/plant_state': ('plant', ('/wind',)),
    '/state_estimate': ('smo', ('/rotor_speed', '/wind')),
    '/disturbance_estimate': ('nfdo', ('/state_estimate', '/wind')),
}

#: controller -> the topics of step k it computes the command of step k from
CONTROLLER_INPUTS = {
    'swtc': ('/rotor_speed',),
    'openloop': ('/rotor_speed',),
    'qsmc': ('/rotor_speed', '/wind', '/state_estimate', '/disturbance_estimate'),
}

#: node -> the topics of step k it waits for before acknowledging step k (the plant
#: acknowledges only after integrating the command; the controllers' are theirs)
ACK_INPUTS = {
    'wind': ('/clock',),
    'plant': ('/wind', '/command'),
    'smo': ('/rotor_speed', '/wind'),
    'nfdo': ('/state_estimate', '/wind'),
}

#: case -> (scenario file, controller, observers, extra parameter files)
GRAPHS = {
    'region2': ('region2', 'swtc', (), ()),
    'table1': ('table1', 'openloop', ('smo', 'nfdo'), ()),
    'region3-qsmc': ('region3', 'qsmc', ('smo', 'nfdo'),
                     ('config/variants/corrected/qsmc_region3.yaml',)),
}

YES, MAYBE, NO = 'present', 'may be present', 'absent'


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


def next_step_expectations(graph, victim):
    """Return what the bag holds of step K + 1 when ``victim`` died during it.

    Parameters
    ----------
    graph : str
        Key of :data:`GRAPHS`.
    victim : str
        Node killed during step K + 1.

    Returns
    -------
    topics : dict
        Recorded step topic -> ``YES``, ``MAYBE`` or ``NO`` (its message of K + 1).
    acks : dict
        Node -> ``YES``, ``MAYBE`` or ``NO`` (its ``STEP_DONE`` of K + 1); the victim's is
        ``NO``, as the clock reports it did not finish the step.
    """
    _scenario, controller, observers, _params = GRAPHS[graph]
    nodes = {'wind', 'plant', controller, *observers}
    producers = {t: p for t, p in PRODUCERS.items() if p[0] in nodes | {'clock'}}
    producers['/command'] = (controller, CONTROLLER_INPUTS[controller])

    def combine(node, inputs):
        got = [topic_status(t) for t in inputs]
        if NO in got:
            return NO
        return MAYBE if node == victim or MAYBE in got else YES

    def topic_status(topic):
        node, inputs = producers[topic]
        return YES if node == 'clock' else combine(node, inputs)

    topics = {t: topic_status(t) for t in producers}
    ack_inputs = {**ACK_INPUTS, controller: CONTROLLER_INPUTS[controller]}
    acks = {n: NO if n == victim else combine(n, ack_inputs[n]) for n in nodes}
    return topics, acks


def test_next_step_expectations_follow_the_data_flow():
    """The expectations of step K + 1 for a few victims, written out by hand."""
    topics, acks = next_step_expectations('region2', 'plant')
    assert topics == {'/clock': YES, '/wind': YES, '/rotor_speed': MAYBE,
                      '/truth/plant_state': MAYBE, '/command': MAYBE}
    assert acks == {'wind': YES, 'plant': NO, 'swtc': MAYBE}
    topics, acks = next_step_expectations('table1', 'smo')
    assert topics == {'/clock': YES, '/wind': YES, '/rotor_speed': YES,
                      '/truth/plant_state': YES, '/command': YES, '/state_estimate': MAYBE,
                      '/disturbance_estimate': MAYBE}
    assert acks == {'wind': YES, 'plant': YES, 'openloop': YES, 'smo': NO, 'nfdo': MAYBE}
    topics, acks = next_step_expectations('region3-qsmc', 'qsmc')
    assert topics['/command'] == MAYBE and topics['/disturbance_estimate'] == YES
    assert acks == {'wind': YES, 'plant': MAYBE, 'smo': YES, 'nfdo': YES, 'qsmc': NO}


def _bag_steps(bag_dir):
    """Return the steps of every message per topic and of the STEP_DONE acknowledgements.

    Steps from the log time, which the recorder takes from the header stamp; the acknowledgements as
    ``{node: [steps]}``.
    """
    from rosbags.highlevel import AnyReader
    steps, acks = {}, {}
    with AnyReader([bag_dir]) as reader:
        for conn, log_ns, raw in reader.messages():
            if conn.topic == '/vswt/step_ack':
                msg = reader.deserialize(raw, conn.msgtype)
                assert msg.kind == 1, msg            # STEP_DONE: no node reported a FAULT
                acks.setdefault(msg.node, []).append(int(msg.step))
            elif conn.topic in PRODUCERS or conn.topic == '/command':
                assert log_ns % PERIOD_NS == 0, (conn.topic, log_ns)
                steps.setdefault(conn.topic, []).append(log_ns // PERIOD_NS)
    return steps, acks


def _assert_steps(what, got, last, status):
    """``got`` is steps 0 .. last, plus last + 1 as ``status`` allows, each once."""
    allowed = {YES: [last + 1], NO: [last], MAYBE: [last, last + 1]}[status]
    assert sorted(got) in [list(range(end + 1)) for end in allowed], \
        (what, status, last, sorted(got)[-3:], len(got))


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
    for name, pid in json.loads((out / 'processes.json').read_text()).items():
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
    # the bag was closed cleanly and holds every step up to the last completed one, and of
    # the next exactly what the live nodes could compute (module docstring)
    assert (out / 'bag' / 'metadata.yaml').exists()
    steps, acks = _bag_steps(out / 'bag')
    topics, next_acks = next_step_expectations(graph, victim)
    assert set(steps) == set(topics)
    for topic, status in topics.items():
        _assert_steps(topic, steps[topic], last, status)
    assert set(acks) == set(next_acks)
    for node, status in next_acks.items():
        _assert_steps(f'STEP_DONE of {node}', acks[node], last, status)
    # the bag and the clock agree on who did not finish step K + 1
    assert late == {n for n in next_acks if last + 1 not in acks[n]}, (clock, acks)

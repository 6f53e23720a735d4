"""A step topic declared ``/topic@N`` is expected, counted and recorded every N steps.

A user's controller (``--controller-cmd``, plain rclpy: every_n_controller.py) publishes
``/command`` every step and one more topic every 3 steps; the scenario declares it
``vswt.external_publishes: [/command, "/every_n/estimate@3"]``. The recorder counts it at
the steps ``k % 3 == 0`` only, so the run completes; declared without ``@3`` the same
controller leaves step 1 incomplete and the clock names it.
"""

import json
import sys
from pathlib import Path

from helpers import run_cli, scenario_copy

HELPER = Path(__file__).resolve().parent / 'every_n_controller.py'
TOPIC = '/every_n/estimate'
EVERY = 3
#: Steps of the run (0.2 s at 0.01 s): not a multiple of EVERY, the last message is step 18.
N_STEPS = 20
PERIOD_NS = 10_000_000
#: Wall-time bound of one short run [s]: discovery of five processes, the steps, the stop.
RUN_TIMEOUT = 180.0
#: Step timeout of the run whose declaration is wrong [wall s]: the run waits it out once.
#: Long enough that no healthy node misses it on a loaded 2-core machine (3 s did there,
#: and blamed healthy nodes: tests/integration/test_node_death.py measures the same).
STEP_TIMEOUT = 20.0


def _run(tmp_path, declared, clock=None):
    scenario = scenario_copy(tmp_path, clock={'horizon': N_STEPS * 0.01, **(clock or {})},
                             sections={'vswt': {'external_publishes': ['/command', declared]}})
    cmd = f'{sys.executable} {HELPER} --topic {TOPIC} --every {EVERY}'
    return run_cli(['run', '--scenario', scenario, '--out', tmp_path / 'run', '--no-progress',
                    '--controller-cmd', cmd], timeout=RUN_TIMEOUT)


def test_a_topic_every_n_steps_is_counted_and_the_run_completes(tmp_path):
    from rosbags.highlevel import AnyReader
    proc = _run(tmp_path, f'{TOPIC}@{EVERY}')
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / 'run' / 'summary.json').read_text())
    assert summary['steps_completed'] == N_STEPS
    with AnyReader([tmp_path / 'run' / 'bag']) as reader:
        conns = [c for c in reader.connections if c.topic == TOPIC]
        stamps = [t for _c, t, _raw in reader.messages(connections=conns)]
        commands = [c for c in reader.connections if c.topic == '/command']
        n_commands = sum(1 for _ in reader.messages(connections=commands))
    assert stamps == [k * PERIOD_NS for k in range(0, N_STEPS, EVERY)]
    assert n_commands == N_STEPS


def test_declared_every_step_the_same_topic_leaves_step_1_incomplete(tmp_path):
    proc = _run(tmp_path, TOPIC, clock={'step_timeout': STEP_TIMEOUT})
    assert proc.returncode == 4, proc.stderr
    line = [ln for ln in proc.stderr.splitlines() if ln.startswith('vswt-clock:')]
    assert line == [f"vswt-clock: node(s) 'every_n' did not finish step 1 (t = 0.010 s) "
                    f'within {STEP_TIMEOUT:g} s; last completed step: 0; no {TOPIC} '
                    f"(published by 'every_n'); stopping the run"], proc.stderr

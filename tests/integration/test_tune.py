"""``vswt tune``: a tiny study on a local cluster and on a scheduler with two workers.

The same file and seed give the same trials wherever the cases run; ``--resume`` continues
a study to more trials with the trials it had; bad input is one line with exit 2.
"""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from helpers import BIN, ROOT, assert_one_line_error, ros_env, run_cli

TINY = {
    'name': 'tiny', 'controller': 'swtc', 'region': 2,
    'parameters': {'efficiency': {'low': 0.85, 'high': 1.0},
                   'drivetrain_damping': {'low': 0.0, 'high': 2.0e4}},
    'cases': {'scenario': 'scenarios/turbulent.yaml', 'mean_speeds': [8.0], 'seeds': [3],
              'horizon': 12.0, 'transient': 4.0},
    'objectives': [{'tracking_rms': 'minimize'}, {'aep': 'maximize'}],
    'constraints': {'max_rotor_speed_ratio': 1.2},
    'sampler': 'tpe', 'seed': 5, 'trials': 3,
}


def _file(tmp_path, **changes):
    data = {**TINY, **changes}
    path = tmp_path / 'tiny.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def _trials(out):
    with open(out / 'trials.csv', encoding='utf-8') as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r.pop('wall_s')
    return rows


def _start_dask(args, tmp_path, name):
    log = open(tmp_path / f'{name}.log', 'w')  # noqa: SIM115 (the child's log, kept open)
    return subprocess.Popen([str(BIN / 'dask')] + args, cwd=ROOT, env=ros_env(),
                            stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            start_new_session=True)


@pytest.fixture(scope='module')
def local_study(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('tune')
    path = _file(tmp)
    out = tmp / 'local'
    first = run_cli(['tune', str(path), '--workers', '1', '--trials', '2', '--out', out,
                     '--no-plots'], timeout=600)
    assert first.returncode == 0, first.stdout + first.stderr
    two = _trials(out)
    resumed = run_cli(['tune', str(path), '--workers', '1', '--resume', '--out', out,
                       '--no-plots'], timeout=600)
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    return path, out, two, first, resumed


def test_a_study_writes_its_trials_front_and_variant(local_study):
    _path, out, _two, first, _resumed = local_study
    rows = _trials(out)
    assert [r['number'] for r in rows] == ['0', '1', '2']
    assert all(r['state'] == 'COMPLETE' for r in rows)
    for r in rows:
        assert 0.85 <= float(r['param_efficiency']) <= 1.0
        assert 0.0 <= float(r['param_drivetrain_damping']) <= 2.0e4
        assert float(r['tracking_rms']) > 0 and float(r['aep']) > 0
        assert float(r['measured_max_rotor_speed_ratio']) < 1.2
    info = json.loads((out / 'tuning.json').read_text())
    assert info['trials'] == 3 and info['feasible'] == 3
    assert info['chosen'] in info['pareto']
    variant = yaml.safe_load(Path(info['variant_file']).read_text(encoding='utf-8'))
    section = variant['swtc']['ros__parameters']
    chosen = rows[info['chosen']]
    assert section['efficiency'] == float(chosen['param_efficiency'])
    line = next(ln for ln in first.stdout.splitlines() if 'vswt tune: trial 0: ' in ln)
    assert f"efficiency = {float(rows[0]['param_efficiency']):.4g}" in line
    assert 'FutureWarning' not in first.stderr


def test_resume_continues_with_the_trials_it_had(local_study):
    _path, out, two, _first, resumed = local_study
    assert _trials(out)[:2] == two
    assert '2 trial(s) done, 1 to run' in resumed.stdout


def test_a_scheduler_with_two_workers_gives_the_same_trials(local_study, tmp_path):
    path, out, _two, _first, _resumed = local_study
    sched_file = tmp_path / 'scheduler.json'
    procs = [_start_dask(['scheduler', '--host', '127.0.0.1', '--port', '0', '--no-dashboard',
                          '--scheduler-file', str(sched_file)], tmp_path, 'scheduler')]
    try:
        deadline = time.monotonic() + 60
        address = None
        while address is None and time.monotonic() < deadline:
            if sched_file.is_file():
                address = json.loads(sched_file.read_text() or '{}').get('address')
            time.sleep(0.2)
        assert address, 'the scheduler did not start'
        for i in range(2):
            procs.append(_start_dask(['worker', address, '--nthreads', '1', '--no-nanny',
                                      '--no-dashboard', '--name', f'w{i}',
                                      '--local-directory', str(tmp_path / f'w{i}')],
                                     tmp_path, f'worker{i}'))
        cluster_out = tmp_path / 'cluster'
        proc = run_cli(['tune', str(path), '--scheduler', address, '--out', cluster_out,
                        '--no-plots'], timeout=600)
        assert proc.returncode == 0, proc.stdout + proc.stderr
    finally:
        for p in procs:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait(timeout=30)
    assert _trials(cluster_out) == _trials(out)


def test_report_trial_writes_the_variant_of_the_trial_asked_for(local_study, tmp_path):
    import shutil
    _path, out, _two, _first, _resumed = local_study
    copy = tmp_path / 'study'
    shutil.copytree(out, copy)
    rows = _trials(copy)
    chosen = json.loads((copy / 'tuning.json').read_text())['chosen']
    other = next(int(r['number']) for r in rows if int(r['number']) != chosen)
    proc = run_cli(['tune', '--report', copy, '--trial', other, '--no-plots'], timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f'trial {other} (--trial; the chosen one: {chosen})' in proc.stdout
    info = json.loads((copy / 'tuning.json').read_text())
    assert info['variant_trial'] == other and info['chosen'] == chosen
    section = yaml.safe_load(Path(info['variant_file']).read_text())['swtc']['ros__parameters']
    assert section['efficiency'] == float(rows[other]['param_efficiency'])
    assert_one_line_error(run_cli(['tune', '--report', copy, '--trial', 99], timeout=120),
                          '--trial 99: not a completed trial')
    assert_one_line_error(run_cli(['tune', 'qsmc', '--trial', 1], timeout=120),
                          '--trial N picks the trial whose variant --report DIR writes')


def test_your_own_controller_is_tuned_through_its_node_parameters(local_study, tmp_path):
    """The examples/ SWTC node, tuned on the graph: its trials equal the built-in SWTC's.

    The same file with ``controller: {name, cmd, node}`` and the same seed asks for the same
    values; the example computes eq. (84) as the built-in law does, so each trial's
    figures match the built-in study's. They could not if the values did not reach the
    node: the two trials' figures differ from each other.
    """
    _path, _out, two, _first, _resumed = local_study
    example = ROOT / 'examples' / 'swtc_controller.py'
    path = _file(tmp_path, controller={'name': 'mine', 'node': 'swtc_example',
                                       'cmd': f'{sys.executable} {example}'})
    out = tmp_path / 'mine'
    proc = run_cli(['tune', str(path), '--workers', '1', '--trials', '2', '--out', out,
                    '--no-plots'], timeout=900)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    rows = _trials(out)
    assert [r['state'] for r in rows] == ['COMPLETE', 'COMPLETE']
    for mine, builtin in zip(rows, two, strict=True):
        for key in ('param_efficiency', 'param_drivetrain_damping'):
            assert mine[key] == builtin[key]
        for key in ('tracking_rms', 'aep'):
            assert float(mine[key]) == pytest.approx(float(builtin[key]), rel=1e-6), key
    assert rows[0]['tracking_rms'] != rows[1]['tracking_rms']
    trial = yaml.safe_load((out / 'trials' / '0000' / 'params.yaml').read_text())
    assert set(trial) == {'swtc_example'}
    assert trial['swtc_example']['ros__parameters']['efficiency'] == \
        float(rows[0]['param_efficiency'])
    info = json.loads((out / 'tuning.json').read_text())
    variant = yaml.safe_load(Path(info['variant_file']).read_text(encoding='utf-8'))
    assert Path(info['variant_file']).name == 'mine.yaml'
    assert variant['swtc_example']['ros__parameters']['drivetrain_damping'] == \
        float(rows[info['chosen']]['param_drivetrain_damping'])
    manifest = json.loads((out / 'trials' / '0001' / 'manifest.json').read_text())
    assert [c['engine'] for c in manifest['cases']] == ['graph']


@pytest.mark.parametrize('changes, expected', [
    ({'controller': 'nosuch'}, "controller 'nosuch': tune one of"),
    ({'controller': {'name': 'mine', 'cmd': 'python3 examples/swtc_controller.py'}},
     'your own controller is {name: NAME, cmd: "COMMAND", node: NODE}'),
    ({'parameters': {'kp': {'low': 0, 'high': 1}}},
     'parameters.kp: not a numeric parameter of swtc'),
    ({'parameters': {'drivetrain_damping': {}}},
     'parameters.drivetrain_damping: needs a finite range low < high'),
    ({'parameters': {'efficiency': {'low': 0.5, 'high': 1.5}}},
     'parameters.efficiency: high 1.5 is above its maximum 1'),
    ({'objectives': [{'speed': 'minimize'}]}, 'objectives:'),
    ({'cases': {**TINY['cases'], 'mean_speeds': [14.0]}},
     'swtc is tuned as its Region 2 law'),
    ({'sampler': 'grid'}, 'sampler must be one of tpe, nsga2, random'),
    ({'colour': 'red'}, 'unknown key(s) colour'),
])
def test_a_bad_tuning_file_is_one_line_exit_2_and_creates_nothing(tmp_path, changes,
                                                                  expected):
    out = tmp_path / 'out'
    proc = run_cli(['tune', str(_file(tmp_path, **changes)), '--out', out], timeout=120)
    assert_one_line_error(proc, expected)
    assert not out.exists()

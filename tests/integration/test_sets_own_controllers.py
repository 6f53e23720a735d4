"""A user's controller and the control-side winds in sets, campaigns and ``vswt compare``.

* a set (a campaign file) naming the examples/ controller by its command, under two
  control-side winds: one column per (controller, wind), on the campaign engine;
* ``vswt compare --controller external``: the run waits for the example, started by hand;
* bad input: one line, exit 2, nothing created.
"""

import json
import queue
import re
import shlex
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
import yaml
from helpers import ROOT, assert_one_line_error, kill_group, ros_env, run_cli, start_vswt
from wind_checks import assert_wind_is_the_anemometers, recorded_wind

EXAMPLE = ROOT / 'examples' / 'swtc_controller.py'

#: Simulated seconds of every run here.
HORIZON = 5.0

#: Wall-time bound of one command here [s] (a few short runs on a loaded machine).
TIMEOUT = 400.0


def _set_file(tmp_path, controllers, **changes):
    data = {'scenario': 'scenarios/turbulent.yaml', 'horizon': HORIZON, 'transient': 1.0,
            'mean_speeds': [8.0], 'seeds': [5], 'controllers': controllers}
    data.update(changes)
    path = tmp_path / 'own.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def test_set_with_a_file_named_command_and_two_winds(tmp_path):
    """The example (eq. 84, plain rclpy) by its command in the set file, beside SWTC."""
    # a relative path in the command: relative to where vswt runs (the repository root)
    mine = {'name': 'mine', 'cmd': f'{sys.executable} {EXAMPLE.relative_to(ROOT)}'}
    path = _set_file(tmp_path, {'region2': ['swtc', mine], 'region3': ['pi']},
                     wind_measurements=[True, 'estimator'])
    out = tmp_path / 'set'
    proc = run_cli(['compare', '--set', path, '--composed', '--jobs', '2', '--out', out,
                    '--no-plots'], timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    report = json.loads((out / 'compare.json').read_text())
    runs = {r['column']: r for r in report['runs']}
    assert set(runs) == {'swtc/true', 'swtc/estimator', 'mine/true', 'mine/estimator'}
    assert all(r['status'] == 'completed' for r in runs.values()), runs
    assert [r['controller'] for r in report['table']] == [
        'swtc/true', 'swtc/estimator', 'mine/true', 'mine/estimator']
    assert runs['mine/true']['controller_cmd'] == f'{sys.executable} {EXAMPLE}'
    for r in runs.values():
        summary = json.loads((Path(r['run_dir']) / 'summary.json').read_text())
        assert summary['wind_measurement'] == r['wind_measurement']
        assert summary['controller'] == r['controller']
    # SWTC needs no wind: the same law gives the same numbers under either wind, and the
    # user's node gives vswt-swtc's
    key = 'rms_error_capped_reference_after_transient'
    values = {c: runs[c]['metrics'][key] for c in runs}
    assert len(set(values.values())) == 1, values
    for c in runs:
        assert runs[c]['metrics']['loads'] == runs['swtc/true']['metrics']['loads'], c
    table = proc.stdout
    assert re.search(r'^\s*8\s+2\s+mine/estimator\s+1/1\s', table, re.M), table
    # the campaign's tables group by controller and wind too
    with open(out / 'results' / 'controllers.csv') as f:
        labels = [ln.split(',')[2] for ln in f.read().splitlines()[1:]]
    assert labels == ['swtc/true', 'swtc/estimator', 'mine/true', 'mine/estimator']
    assert 'MINE/estimator' in (out / 'summary.md').read_text()
    # the table by control-side wind: a row per law, the two winds side by side, the
    # same RMS error under both (SWTC reads no wind), as in the runs
    md = (out / 'compare.md').read_text()
    by_wind = md.split('## By control-side wind')[1].split('## Seed by seed')[0]
    rows = {ln.split('|')[2].strip(): [c.strip() for c in ln.split('|')[1:-1]]
            for ln in by_wind.splitlines() if ln.startswith('| 8 ')}
    assert set(rows) == {'SWTC', 'MINE'}, by_wind
    rms = f'{values["swtc/true"]:.4f}'
    assert rows['MINE'][2:5] == ['1/1', rms, rms], rows
    assert '| seed 5: true | seed 5: esti |' in md.split('## Seed by seed')[1]


def _reader(stream, lines: queue.Queue):
    for line in stream:
        lines.put(line)
    lines.put(None)


def test_compare_controller_external_waits_for_the_users_node(tmp_path):
    out = tmp_path / 'cmp'
    proc = start_vswt(['compare', '--region', '2', '--uncertainty', 'off', '--variant',
                       'corrected', '--controllers', 'swtc,external', '--controller',
                       'external', '--horizon', 2.0, '--jobs', '1', '--no-plots', '--out',
                       out])
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=_reader, args=(proc.stderr, lines), daemon=True).start()
    controller = None
    seen = []
    try:
        while True:
            line = lines.get(timeout=TIMEOUT)
            assert line is not None, ''.join(seen)
            seen.append(line)
            if 'waiting up to' in line:
                break
        match = re.search(r'on ROS_DOMAIN_ID (\d+) .*its parameters: (.*)$', line)
        assert match, line
        controller = subprocess.Popen(
            [sys.executable, str(EXAMPLE), *shlex.split(match.group(2))], cwd=ROOT,
            env=ros_env(int(match.group(1))), stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, text=True, start_new_session=True)
        stdout, _ = proc.communicate(timeout=TIMEOUT)
        log, _ = controller.communicate(timeout=30)          # it ends with its run
    finally:
        for p in (controller, proc):
            if p is not None and p.poll() is None:
                kill_group(p)
    assert proc.returncode == 0, stdout + ''.join(seen)
    assert controller.returncode == 0, log
    runs = {r['controller']: r for r in json.loads((out / 'compare.json').read_text())['runs']}
    assert set(runs) == {'swtc', 'external'}
    assert runs['external']['status'] == 'completed', runs['external']
    assert runs['external']['metrics']['rms_tracking_error'] == \
        runs['swtc']['metrics']['rms_tracking_error']
    assert 'EXTERNAL' in stdout


@pytest.mark.parametrize('command', ['campaign', 'set'])
@pytest.mark.parametrize('controllers, expected', [
    (['rosco', 'nosuch'], 'unknown controller(s) nosuch'),
    (['rosco', {'name': 'mine'}], 'controller mine: cmd is missing or empty'),
    (['rosco', {'name': 'mine', 'cmd': 'no-such-program-x run.py'}],
     "program 'no-such-program-x'"),
])
def test_bad_controllers_are_one_line_exit_2_and_create_nothing(tmp_path, command,
                                                                controllers, expected):
    path = _set_file(tmp_path, controllers)
    out = tmp_path / 'never'
    args = ['campaign', path] if command == 'campaign' else ['compare', '--set', path]
    assert_one_line_error(run_cli(args + ['--out', out], timeout=60), expected, out)


def test_bad_wind_measurement_and_external_options_are_one_line(tmp_path):
    out = tmp_path / 'never'
    for args, expected in (
            (['campaign', 'smoke', '--wind-measurement', 'lidar'],
             '--wind-measurement lidar: unknown lidar; choose from true, anemometer, '
             'estimator'),
            (['compare', '--region', '2', '--wind-measurement', 'true', 'lidar'],
             '--wind-measurement true lidar: unknown lidar'),
            (['compare', '--region', '2', '--controller', 'external', '--composed'],
             '--controller external runs through the distributed graph')):
        assert_one_line_error(run_cli(args + ['--out', out], timeout=60), expected, out)


def test_compare_several_winds_gives_a_column_per_controller_and_wind(tmp_path):
    out = tmp_path / 'cmp'
    proc = run_cli(['compare', '--region', '2', '--uncertainty', 'off', '--variant',
                    'corrected', '--controllers', 'swtc,qsmc', '--horizon', 2.0, '--jobs', '2',
                    '--composed', '--no-plots', '--out', out, '--wind-measurement', 'true',
                    'anemometer'], timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    report = json.loads((out / 'compare.json').read_text())
    runs = {r['column']: r for r in report['runs']}
    assert set(runs) == {'swtc/true', 'swtc/anemometer', 'qsmc/true', 'qsmc/anemometer'}
    assert len({r['run_dir'] for r in runs.values()}) == 4
    for column, r in runs.items():
        assert r['status'] == 'completed', r
        summary = json.loads((Path(r['run_dir']) / 'summary.json').read_text())
        assert summary['wind_measurement'] == column.split('/')[1]
    # Table 2: every Region II controller once per wind, side by side
    head = next(ln for ln in proc.stdout.splitlines() if 'SWTC/true' in ln)
    columns = head.split('|')[1].split()
    assert columns[:2] == ['SWTC/true', 'SWTC/anemometer'] and len(columns) == 10
    row = next(ln for ln in proc.stdout.splitlines() if ln.strip().startswith('ours, corrected'))
    cells = dict(zip(columns, row.split('|')[1].split(), strict=False))
    for c in runs:
        name, wind = c.split('/')
        assert cells[f'{name.upper()}/{wind}'] == \
            f'{runs[c]["metrics"]["rms_tracking_error"]:.4f}', c
    assert cells['QFT/true'] == cells['QFT/anemometer'] == '-'     # not run
    # SWTC reads no wind; QSMC's reference is built from /wind, so the anemometer's shows
    assert runs['swtc/true']['metrics']['rms_tracking_error'] == \
        runs['swtc/anemometer']['metrics']['rms_tracking_error']
    # the anemometer runs' /wind is the anemometer's reading of their own plant state, bit
    # for bit, and the true runs' /wind the true wind; the control side reads what it says
    for name in ('swtc', 'qsmc'):
        bag_dir = Path(runs[f'{name}/anemometer']['run_dir']) / 'bag'
        readings = assert_wind_is_the_anemometers(bag_dir, what=f'{name}/anemometer')
        truth = recorded_wind(bag_dir)[1][:readings.size]
        assert np.mean(readings - truth) < 0.0, 'no wake deficit behind the rotor'
        true_bag = Path(runs[f'{name}/true']['run_dir']) / 'bag'
        np.testing.assert_array_equal(recorded_wind(true_bag, '/wind')[1],
                                      recorded_wind(true_bag)[1])
    # QSMC under the anemometer tracks the reference of the true wind worse than under it
    assert runs['qsmc/anemometer']['metrics']['rms_tracking_error'] > \
        runs['qsmc/true']['metrics']['rms_tracking_error']
    assert report['settings']['wind_measurements'] == ['true', 'anemometer']

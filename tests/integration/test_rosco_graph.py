"""ROSCO through the distributed graph: both regions, and parallel runs equal runs alone."""

import json
from concurrent.futures import ThreadPoolExecutor

import pytest
import yaml
from helpers import ROOT, STEP_TOPICS, assert_one_line_error, payloads, run_cli


def _scenario(tmp_path, region, horizon):
    with open(ROOT / 'config' / 'scenarios' / f'region{region}.yaml') as f:
        data = yaml.safe_load(f)
    data['clock']['ros__parameters']['horizon'] = horizon
    path = tmp_path / f'region{region}.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def _run(scenario, out, *extra):
    proc = run_cli(['run', '--scenario', scenario, '--controller', 'rosco', '--out', out,
                    '--no-progress', '--json', *extra])
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout)


@pytest.mark.parametrize('region', [2, 3])
def test_rosco_runs_in_both_regions(tmp_path, region):
    from vswt_analysis.series import load_series
    from vswt_common import topics
    summary = _run(_scenario(tmp_path, region, 3.0), tmp_path / 'run')
    assert summary['status'] == 'completed'
    series = load_series(tmp_path / 'run' / 'bag')
    cmd = series[topics.COMMAND]
    assert len(cmd.time) == 300
    torque, pitch = cmd['generator_torque_ref'], cmd['pitch_ref_deg']
    assert (torque > 0).all() and (torque <= 7.12656e4).all()
    if region == 3:
        # 18-19 m/s from a rated-speed start: the pitch loop is opening the blades
        assert pitch[-1] > pitch[0] + 1.0
    else:
        assert abs(pitch).max() < 1.0                 # 7-8 m/s: fine pitch


def test_rosco_commands_change_only_at_its_own_period(tmp_path):
    from vswt_analysis.series import load_series
    from vswt_common import topics
    _run(_scenario(tmp_path, 3, 3.0), tmp_path / 'slow', '--params',
         _rosco_period(tmp_path, 0.05))
    cmd = load_series(tmp_path / 'slow' / 'bag')[topics.COMMAND]
    pitch = cmd['pitch_ref_deg']
    assert len(pitch) == 300
    changes = [k for k in range(1, len(pitch)) if pitch[k] != pitch[k - 1]]
    assert len(changes) >= 10 and all(k % 5 == 0 for k in changes), changes


def _rosco_period(tmp_path, period):
    path = tmp_path / 'rosco_period.yaml'
    path.write_text(yaml.safe_dump({'rosco': {'ros__parameters': {'rosco_period': period}}}))
    return path


def test_parallel_rosco_runs_equal_runs_alone(tmp_path):
    scenario = _scenario(tmp_path, 3, 1.0)
    _run(scenario, tmp_path / 'alone')
    with ThreadPoolExecutor(2) as pool:
        list(pool.map(lambda name: _run(scenario, tmp_path / name), ['p1', 'p2']))
    reference = payloads(tmp_path / 'alone' / 'bag')
    for name in ('p1', 'p2'):
        got = payloads(tmp_path / name / 'bag')
        for topic in STEP_TOPICS:
            assert got[topic] == reference[topic], (name, topic)


def test_rosco_period_not_a_multiple_is_refused(tmp_path):
    proc = run_cli(['run', '--scenario', _scenario(tmp_path, 2, 1.0), '--controller', 'rosco',
                    '--out', tmp_path / 'bad', '--params', _rosco_period(tmp_path, 0.015)])
    assert proc.returncode == 2
    assert 'not a whole multiple of control_period' in proc.stderr


def test_missing_discon_file_is_one_line_and_exit_2(tmp_path):
    params = tmp_path / 'bad_discon.yaml'
    params.write_text(yaml.safe_dump({'rosco': {'ros__parameters': {
        'discon_file': str(tmp_path / 'nowhere' / 'DISCON.IN')}}}))
    proc = run_cli(['run', '--scenario', _scenario(tmp_path, 2, 1.0), '--controller', 'rosco',
                    '--out', tmp_path / 'run', '--params', params, '--no-progress'])
    assert proc.returncode == 2
    assert 'DISCON file' in proc.stderr and 'run vswt rosco-tune' in proc.stderr


def test_rosco_tune_writes_and_rejects_bad_tuning_files(tmp_path):
    out = tmp_path / 'tuned'
    proc = run_cli(['rosco-tune', '--out', out])
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (out / 'DISCON.IN').is_file() and (out / 'Cp_Ct_Cq.vswt.txt').is_file()
    assert 'VS_Rgn2K' in proc.stdout and 'PC_GS_angles' in proc.stdout
    bad = tmp_path / 'tuning.yaml'
    bad.write_text(yaml.safe_dump({'controller_params': {}, 'blade_params': {}}))
    proc = run_cli(['rosco-tune', '--tuning', bad, '--out', tmp_path / 'never'])
    assert_one_line_error(proc, 'turbine_params and controller_params only', tmp_path / 'never')

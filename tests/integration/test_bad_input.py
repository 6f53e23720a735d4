"""Bad input gets one line naming the problem and the fix, exit code 2, no traceback."""

import subprocess

import pytest
import yaml
from helpers import BIN, ROOT, ros_env, run_cli


def _scenario(tmp_path, edit):
    with open(ROOT / 'config' / 'scenarios' / 'region2.yaml') as f:
        data = yaml.safe_load(f)
    edit(data)
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


#: Exit code of every bad-input error (the CLI's and the node console scripts').
EXIT_BAD_INPUT = 2


def _assert_one_line_error(proc, *needles):
    assert proc.returncode == EXIT_BAD_INPUT, proc.stdout + proc.stderr
    err = proc.stderr.strip()
    assert 'Traceback' not in proc.stderr + proc.stdout
    assert len(err.splitlines()) == 1, err
    for needle in needles:
        assert needle in err, err


def _set(section, key, value):
    def edit(data):
        data.setdefault(section, {'ros__parameters': {}})['ros__parameters'][key] = value
    return edit


@pytest.mark.parametrize('edit, needles', [
    (_set('wind', 'profile', 'hurricane'), ['profile', 'hurricane', 'sinusoid']),
    (_set('vswt', 'controller', 'magic'), ['controller', 'magic', 'swtc']),
    (_set('plant', 'substeps', 0), ['substeps', '>= 1']),
    (_set('plant', 'initial_state', [1.0, 2.0]), ['initial_state', '8']),
    (_set('plant', 'substepz', 3), ['unknown parameter', 'substepz']),
    (_set('clock', 'horizon', -1.0), ['horizon', '> 0']),
    (_set('/**', 'control_period', 'fast'), ['control_period', 'number']),
    (_set('plnat', 'substeps', 3), ['unknown node section', 'plnat']),
    (_set('wind', 'plant_wind', 'blade_tip'), ['plant_wind', 'blade_tip', 'rotor_effective',
                                               'hub_point']),
])
def test_vswt_run_rejects_bad_scenario(tmp_path, edit, needles):
    scenario = _scenario(tmp_path, edit)
    proc = run_cli(['run', '--scenario', scenario, '--out', tmp_path / 'run'], timeout=60)
    _assert_one_line_error(proc, str(scenario), *needles)
    assert not (tmp_path / 'run').exists()      # nothing started, nothing half-written


def _drop(section, key):
    def edit(data):
        del data[section]['ros__parameters'][key]
    return edit


@pytest.mark.parametrize('edit, needles', [
    (_drop('wind', 'profile'), ['wind profile', "'profile'"]),
    (_drop('vswt', 'controller'), ['controller', "'controller'"]),
    (_drop('clock', 'horizon'), ['horizon']),
    (_drop('/**', 'uncertainty'), ['uncertainty']),
    (_drop('plant', 'initial_state'), ['initial state', 'initial_state']),
])
def test_scenario_missing_a_field(tmp_path, edit, needles):
    scenario = _scenario(tmp_path, edit)
    proc = run_cli(['run', '--scenario', scenario, '--out', tmp_path / 'run'], timeout=60)
    _assert_one_line_error(proc, str(scenario), 'scenario does not name', *needles)
    assert not (tmp_path / 'run').exists()


def test_missing_and_invalid_files(tmp_path):
    proc = run_cli(['run', '--scenario', tmp_path / 'nope.yaml'], timeout=60)
    _assert_one_line_error(proc, 'nope.yaml', 'does not exist')
    broken = tmp_path / 'broken.yaml'
    broken.write_text('clock: {ros__parameters: {horizon: [1, }\n')
    proc = run_cli(['run', '--scenario', broken], timeout=60)
    _assert_one_line_error(proc, 'broken.yaml', 'not valid YAML')


def test_negative_inertia_is_rejected(tmp_path):
    turbine = yaml.safe_load((ROOT / 'config' / 'turbine.yaml').read_text())
    turbine['/**']['ros__parameters']['turbine']['rotor_inertia'] = -5.0
    path = tmp_path / 'turbine.yaml'
    path.write_text(yaml.safe_dump(turbine))
    proc = run_cli(['run', '--turbine', path, '--out', tmp_path / 'run'], timeout=60)
    _assert_one_line_error(proc, 'rotor_inertia', '-5', str(path))


def test_unknown_controller_option(tmp_path):
    proc = run_cli(['run', '--controller', 'pid9000', '--out', tmp_path / 'run'], timeout=60)
    _assert_one_line_error(proc, 'pid9000', 'swtc')


def test_node_console_script_rejects_bad_params(tmp_path):
    """A node started by hand checks its parameter files the same way."""
    path = _scenario(tmp_path, _set('plant', 'substeps', -3))
    proc = subprocess.run([str(BIN / 'vswt-plant'), '--ros-args', '--params-file',
                           str(ROOT / 'config' / 'turbine.yaml'), '--params-file', str(path)],
                          env=ros_env(99), capture_output=True, text=True, timeout=60)
    _assert_one_line_error(proc, 'vswt-plant', str(path), 'substeps')
    proc = subprocess.run([str(BIN / 'vswt-plant'), '--ros-args', '--params-file',
                           str(tmp_path / 'missing.yaml')],
                          env=ros_env(99), capture_output=True, text=True, timeout=60)
    _assert_one_line_error(proc, 'missing.yaml', 'does not exist')


def test_existing_run_directory_is_not_overwritten(tmp_path):
    out = tmp_path / 'run'
    out.mkdir()
    (out / 'keep.txt').write_text('earlier results')
    proc = run_cli(['run', '--out', out], timeout=60)
    _assert_one_line_error(proc, str(out), 'not empty')
    assert (out / 'keep.txt').read_text() == 'earlier results'

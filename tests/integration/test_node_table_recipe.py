"""Adding a controller is one row of the node table: the recipe of docs/architecture.md.

The law (``constant_torque/law.py``), its node (``constant_torque/node.py``), one
``NodeSpec`` (``constant_torque/__init__.py``, registered on import) and its console script
(written here into a directory on PATH, as a package's setup.py would install it) are all
it takes: the launcher validates its section, wires its topics from the row and starts it,
and its /command is in the bag, every step, with the torque it was given.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import ROOT, kill_group, ros_env

HELPERS = Path(__file__).resolve().parent
TORQUE_NM = 2345.5
HORIZON_S = 0.5


def _script(path: Path, body: str) -> Path:
    path.write_text(f'#!{sys.executable}\nimport constant_torque  # its node table row\n{body}')
    path.chmod(0o755)
    return path


@pytest.mark.parametrize('mode', ['composed', 'distributed'])
def test_a_controller_added_by_its_row_runs_and_its_command_is_recorded(tmp_path, mode):
    bindir = tmp_path / 'bin'
    bindir.mkdir()
    vswt = _script(bindir / 'vswt', 'from vswt_bringup.cli import main\n'
                                    'raise SystemExit(main())\n')
    _script(bindir / 'vswt-constant_torque', 'from constant_torque.node import main\nmain()\n')
    params = tmp_path / 'constant_torque.yaml'
    params.write_text(f'constant_torque:\n  ros__parameters:\n'
                      f'    generator_torque_nm: {TORQUE_NM}\n')
    out = tmp_path / 'run'
    env = ros_env()
    env['PATH'] = f'{bindir}{os.pathsep}{env.get("PATH", "")}'
    env['PYTHONPATH'] = os.pathsep.join([str(HELPERS), env.get('PYTHONPATH', '')]).rstrip(
        os.pathsep)
    args = [str(vswt), 'run', '--scenario', str(ROOT / 'config' / 'scenarios' / 'region2.yaml'),
            '--controller', 'constant_torque', '--params', str(params), '--horizon',
            str(HORIZON_S), '--out', str(out), '--no-progress', '--json']
    if mode == 'composed':
        args.append('--composed')
    proc = subprocess.Popen(args, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        stdout, stderr = proc.communicate(timeout=240)
    except subprocess.TimeoutExpired:
        kill_group(proc)
        pytest.fail('the constant-torque run did not end within 240 s')
    assert proc.returncode == 0, stdout + stderr

    from vswt_analysis.series import load_series
    from vswt_bringup.launch import summary_from_output
    summary = summary_from_output(stdout)
    assert summary['controller'] == 'constant_torque'
    assert summary['mode'] == mode
    series = load_series(out / 'bag')
    command = series['/command']
    assert len(command.stamps) == summary['steps_expected'] > 1
    assert set(command.values['generator_torque_ref'].tolist()) == {TORQUE_NM}
    assert set(command.values['pitch_ref_deg'].tolist()) == {0.0}
    launch = (out / 'launch.yaml').read_text()
    assert '/command=constant_torque' in launch       # its publisher, from its row
    assert '/rotor_speed=constant_torque' in launch   # its law's input, from its row

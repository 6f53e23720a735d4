"""A user's controller gets its own section of the run's parameter files.

``vswt run --controller-cmd CMD --controller-name NODE --params mine.yaml`` with a
``NODE:`` section in mine.yaml: the run accepts the section and the files reach the node,
which reads its own parameters from it (the examples/ SWTC's ``efficiency`` divides its
torque). Without ``--controller-name`` the section is refused in one line, exit 2.
"""

import sys

import yaml
from helpers import ROOT, assert_one_line_error, run_cli, scenario_copy

EXAMPLE = ROOT / 'examples' / 'swtc_controller.py'
NODE = 'swtc_example'          # the example's node name
N_STEPS = 100


def _torques(bag_dir):
    from rosbags.highlevel import AnyReader
    with AnyReader([bag_dir]) as reader:
        conns = [c for c in reader.connections if c.topic == '/command']
        return [reader.deserialize(raw, c.msgtype).generator_torque_ref
                for c, _t, raw in reader.messages(connections=conns)]


def _run(tmp_path, name, params, label=NODE):
    scenario = scenario_copy(tmp_path, clock={'horizon': N_STEPS * 0.01})
    args = ['run', '--scenario', scenario, '--out', tmp_path / name, '--no-progress',
            '--controller-cmd', f'{sys.executable} {EXAMPLE}']
    if label is not None:
        args += ['--controller-name', label]
    if params is not None:
        path = tmp_path / f'{name}.yaml'
        path.write_text(yaml.safe_dump(params))
        args += ['--params', path]
    return run_cli(args, timeout=180)


def test_the_users_section_reaches_its_node(tmp_path):
    default = _run(tmp_path, 'default', None)
    assert default.returncode == 0, default.stderr
    mine = _run(tmp_path, 'mine', {NODE: {'ros__parameters': {'efficiency': 0.5}}})
    assert mine.returncode == 0, mine.stderr
    a, b = _torques(tmp_path / 'default' / 'bag'), _torques(tmp_path / 'mine' / 'bag')
    assert len(a) == len(b) == N_STEPS
    # the same first measurement; the example divides its torque by its efficiency
    assert b[0] == a[0] / 0.5


def test_a_section_for_an_unnamed_node_is_one_line(tmp_path):
    out = tmp_path / 'bad'
    proc = _run(tmp_path, 'bad', {NODE: {'ros__parameters': {'efficiency': 0.5}}},
                label=None)
    assert_one_line_error(proc, f"unknown node section '{NODE}'")
    assert '--controller-name NODE' in proc.stderr
    assert not out.exists()

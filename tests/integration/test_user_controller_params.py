"""A user's controller gets its own section of the run's parameter files, checked.

``vswt run --controller-cmd CMD --controller-name NODE --params mine.yaml`` with a
``NODE:`` section in mine.yaml: the run accepts the section and the files reach the node,
which reads its own parameters from it (the examples/ SWTC's ``efficiency`` divides its
torque). Without ``--controller-name`` (or ``vswt.controller_node``) the section is refused
in one line, exit 2. Once the node is up, the clock asks it for the parameters it declares
(``list_parameters``): a name it does not declare stops the run before step 0 in one line,
exit 2; a node without parameter services is a one-line warning and the run goes on. A
campaign's ``cmd:`` entry names its node (``node:``), observers and variant files.
"""

import json
import sys
from pathlib import Path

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


def _run(tmp_path, name, params, label=NODE, program=EXAMPLE, clock=None):
    scenario = scenario_copy(tmp_path, clock={'horizon': N_STEPS * 0.01, **(clock or {})})
    args = ['run', '--scenario', scenario, '--out', tmp_path / name, '--no-progress',
            '--controller-cmd', f'{sys.executable} {program}']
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


def _stderr_lines(proc):
    return [ln for ln in proc.stderr.splitlines() if ln.strip()]


def test_a_name_the_node_does_not_declare_stops_the_run_before_step_0(tmp_path):
    proc = _run(tmp_path, 'typo', {NODE: {'ros__parameters': {'efficency': 0.5}}})
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = _stderr_lines(proc)
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"vswt run: {tmp_path / 'typo.yaml'}: section '{NODE}' sets "
                               f"'efficency', which node {NODE} does not declare (it "
                               f"declares: drivetrain_damping, efficiency, turbine."), lines
    assert lines[0].endswith("(did you mean 'efficiency'?); fix the name or declare it in "
                             "the node"), lines
    summary = json.loads((tmp_path / 'typo' / 'summary.json').read_text())
    assert summary['exit_code'] == 2 and summary['steps_completed'] == 0
    assert _torques(tmp_path / 'typo' / 'bag') == []           # no step was run


def test_a_section_for_a_node_not_in_the_graph_stops_the_run_before_step_0(tmp_path):
    """--controller-name mine, but the node is swtc_example: rcl would ignore the section."""
    proc = _run(tmp_path, 'other', {'mine': {'ros__parameters': {'efficiency': 0.5}}},
                label='mine', clock={'parameter_check_timeout': 1.0})
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = _stderr_lines(proc)
    assert len(lines) == 1 and lines[0].startswith(
        f"vswt run: {tmp_path / 'other.yaml'}: section 'mine' is for node mine, which is not "
        f"in the ROS graph (its nodes: "), proc.stderr
    assert f'{NODE}, wind); name the section and --controller-name' in lines[0]
    assert _torques(tmp_path / 'other' / 'bag') == []


#: The example with its parameter services off (a plain node may run without them).
NO_SERVICES = f"""
import runpy
import rclpy.node
init = rclpy.node.Node.__init__
def no_services(self, *args, **kwargs):
    kwargs['start_parameter_services'] = False
    init(self, *args, **kwargs)
rclpy.node.Node.__init__ = no_services
runpy.run_path({str(EXAMPLE)!r}, run_name='__main__')
"""


def test_a_node_without_parameter_services_is_a_warning_and_the_run_goes_on(tmp_path):
    program = tmp_path / 'quiet_swtc.py'
    program.write_text(NO_SERVICES)
    proc = _run(tmp_path, 'quiet', {NODE: {'ros__parameters': {'efficiency': 0.5}}},
                program=program, clock={'parameter_check_timeout': 1.0})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = _stderr_lines(proc)
    assert lines == [f'vswt-clock: warning: node {NODE} did not answer list_parameters '
                     f'within 1 s (no parameter services?); its section in '
                     f'{tmp_path / "quiet.yaml"} is not checked '
                     f'(clock.parameter_check_timeout)'], proc.stderr
    assert len(_torques(tmp_path / 'quiet' / 'bag')) == N_STEPS    # its section still reached it


def test_the_section_of_a_node_named_in_the_files_reaches_it(tmp_path):
    """``vswt: controller_node:`` names the node; --controller-name is the summary's name."""
    default = _run(tmp_path, 'default', None)
    assert default.returncode == 0, default.stderr
    mine = _run(tmp_path, 'named', {'vswt': {'ros__parameters': {'controller_node': NODE}},
                                    NODE: {'ros__parameters': {'efficiency': 0.5}}},
                label='mine')
    assert mine.returncode == 0, mine.stderr
    a, b = _torques(tmp_path / 'default' / 'bag'), _torques(tmp_path / 'named' / 'bag')
    assert len(b) == N_STEPS and b[0] == a[0] / 0.5
    assert json.loads((tmp_path / 'named' / 'summary.json').read_text())['controller'] == 'mine'


def test_a_campaign_cmd_entry_names_its_node_observers_and_variant_files(tmp_path):
    """Two entries run the example: one with a variant file setting its efficiency, and smo."""
    half = tmp_path / 'half.yaml'
    half.write_text(yaml.safe_dump({NODE: {'ros__parameters': {'efficiency': 0.5}}}))
    cmd = f'{sys.executable} {EXAMPLE}'
    data = {'scenario': 'scenarios/turbulent.yaml', 'horizon': 1.0, 'transient': 0.5,
            'mean_speeds': [8.0], 'seeds': [5],
            'controllers': {'region2': [
                {'name': 'half', 'cmd': cmd, 'node': NODE, 'observers': ['smo'],
                 'variants': {'corrected': str(half)}},
                {'name': 'full', 'cmd': cmd, 'node': NODE}], 'region3': []}}
    path = tmp_path / 'own.yaml'
    path.write_text(yaml.safe_dump(data))
    out = tmp_path / 'set'
    proc = run_cli(['compare', '--set', path, '--composed', '--jobs', '2', '--out', out,
                    '--no-plots'], timeout=400)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    runs = {r['column']: r for r in json.loads((out / 'compare.json').read_text())['runs']}
    assert {c: r['status'] for c, r in runs.items()} == {'half': 'completed',
                                                         'full': 'completed'}
    bags = {c: Path(r['run_dir']) / 'bag' for c, r in runs.items()}
    a, b = _torques(bags['full']), _torques(bags['half'])
    assert len(a) == len(b) == 100 and b[0] == a[0] / 0.5     # the same first measurement
    assert _topics(bags['half']) >= {'/state_estimate'}        # the smo it asked for ran
    assert '/state_estimate' not in _topics(bags['full'])


def _topics(bag_dir):
    from rosbags.highlevel import AnyReader
    with AnyReader([bag_dir]) as reader:
        return {c.topic for c in reader.connections}

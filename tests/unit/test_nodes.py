"""The node table (vswt_common.nodes): every row names what exists, and steps need no ROS."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from vswt_common.nodes import CONTROLLER_NODES, NODES, law_step_class, step_class

ROOT = Path(__file__).resolve().parents[2]


def _console_scripts() -> dict[str, str]:
    scripts = {}
    for setup in ROOT.glob('src/*/setup.py'):
        for name, target in re.findall(r"'(vswt-[\w-]+) = ([\w.]+:\w+)'", setup.read_text()):
            scripts[name] = target
    return scripts


@pytest.mark.parametrize('name', sorted(NODES))
def test_each_node_has_its_console_script(name):
    spec = NODES[name]
    scripts = _console_scripts()
    assert spec.script in scripts, f'{spec.script} is in no setup.py'
    # the script runs the module of the node's class
    assert scripts[spec.script].split(':')[0] == spec.node.split(':')[0]


def test_the_steps_load_without_ros():
    code = ('import sys\n'
            'from vswt_common.nodes import NODES, step_class\n'
            'for name, spec in NODES.items():\n'
            '    if spec.step:\n'
            '        step_class(name)\n'
            'bad = [m for m in sys.modules if m.startswith(("rclpy", "vswt_interfaces"))]\n'
            'print(bad)\n'
            'sys.exit(1 if bad else 0)\n')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=300, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_controllers_have_law_steps_with_inputs():
    assert set(CONTROLLER_NODES) == {'swtc', 'qsmc', 'smc', 'pi', 'qft', 'openloop', 'rosco',
                                     'swtc_pi', 'qft_full', 'smc_full', 'qsmc_full'}
    for name in CONTROLLER_NODES:
        inputs = law_step_class(name).inputs
        assert inputs and set(inputs) <= {'rotor_speed', 'wind', 'state_estimate',
                                          'disturbance_estimate'}
    with pytest.raises(KeyError, match='not a built-in controller'):
        law_step_class('plant')
    with pytest.raises(KeyError, match='no ROS-free step'):
        step_class('clock')


def test_the_docs_node_table_is_the_one_generated_from_the_table():
    proc = subprocess.run([sys.executable, str(ROOT / 'tools' / 'node_table.py'), '--check'],
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    text = (ROOT / 'docs' / 'architecture.md').read_text()
    from vswt_common.nodes import markdown_table
    table = markdown_table()
    assert table in text
    for name in NODES:                        # a row per node
        assert f'| `{name}` |' in table


def test_node_table_check_fails_on_a_drifted_document(tmp_path, monkeypatch):
    import importlib.util
    spec = importlib.util.spec_from_file_location('node_table', ROOT / 'tools' / 'node_table.py')
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    doc = tmp_path / 'architecture.md'
    text = (ROOT / 'docs' / 'architecture.md').read_text()
    doc.write_text(text.replace('| `smo` | observer |', '| `smo` | controller |'))
    monkeypatch.setattr(tool, 'DOC', doc)
    assert tool.main(['--check']) == 1
    assert tool.main([]) == 0                 # the generator writes it back
    assert doc.read_text() == text


def test_the_launchers_topology_comes_from_the_rows():
    from vswt_common import topics
    pubs, subs = NODES['wind'].endpoints({'publish_control_wind': False})
    assert pubs == [topics.TRUE_WIND] and subs == [topics.CLOCK]
    assert NODES['wind'].endpoints({})[0] == [topics.TRUE_WIND, topics.WIND]
    assert topics.DISTURBANCE_ESTIMATE in NODES['smo'].endpoints(
        {'disturbance_feedback': True})[1]
    assert topics.DISTURBANCE_ESTIMATE not in NODES['smo'].endpoints({})[1]
    from vswt_controller.steps import INPUT_TOPICS
    for name in CONTROLLER_NODES:             # a controller: /command from its law's inputs
        pubs, subs = NODES[name].endpoints({})
        assert pubs == [topics.COMMAND]
        assert subs == [INPUT_TOPICS[i] for i in law_step_class(name).inputs]


def test_schemas_and_required_observers_are_derived_from_the_rows():
    from vswt_common import schemas
    from vswt_common.schemas_controllers import REQUIRED_OBSERVERS
    assert schemas.CONTROLLERS == CONTROLLER_NODES
    assert tuple(n for n, s in NODES.items() if s.kind == 'observer') == schemas.OBSERVERS
    for name in schemas.CONTROLLERS + schemas.OBSERVERS:
        assert schemas.settings_class(name).__name__ == NODES[name].settings.split(':')[1]
    assert {n: s.observers for n, s in NODES.items() if s.observers} == REQUIRED_OBSERVERS
    assert set(REQUIRED_OBSERVERS) == {'qsmc', 'smc', 'qsmc_full', 'smc_full'}


def test_register_refuses_a_taken_name_and_a_late_call():
    from vswt_common import nodes
    with pytest.raises(ValueError, match='already in the node table'):
        nodes.register(NODES['swtc'])
    import vswt_common.schemas  # noqa: F401  (the tables are derived now)
    with pytest.raises(RuntimeError, match='before importing vswt_common.schemas'):
        nodes.register(nodes.controller('late', 'm:N', 'm:S', 'm:P'))
    assert 'late' not in NODES


def test_replays_rerun_choices_and_outputs_come_from_the_rows():
    from vswt_bringup.replay_rerun import outputs_of, rerun_choices
    from vswt_common import topics
    kinds = [NODES[n].kind for n in rerun_choices()]
    assert kinds == sorted(kinds, key=('observer', 'controller').index)   # observers first
    assert set(rerun_choices()) == {n for n, s in NODES.items()
                                    if s.kind in ('observer', 'controller')}
    assert outputs_of('smo') == (topics.STATE_ESTIMATE,)
    assert outputs_of('nfdo') == (topics.DISTURBANCE_ESTIMATE,)
    assert outputs_of('qsmc') == (topics.COMMAND,)
    assert outputs_of('plant') == () and outputs_of('nonesuch') == ()

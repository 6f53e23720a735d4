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

"""Integration tests start real processes: the installed console scripts of the venv."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent


def ros_env(domain_id=None):
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    return env


def run_cli(args, timeout=240, cwd=ROOT):
    """Run ``vswt ARGS`` and return the CompletedProcess (text)."""
    return subprocess.run([str(BIN / 'vswt')] + [str(a) for a in args], cwd=cwd,
                          env=ros_env(), capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


@pytest.fixture
def short_region2(tmp_path):
    """A 1.5 s copy of the Region II scenario (150 steps)."""
    import yaml
    with open(ROOT / 'config' / 'scenarios' / 'region2.yaml') as f:
        data = yaml.safe_load(f)
    data['clock']['ros__parameters']['horizon'] = 1.5
    path = tmp_path / 'region2_short.yaml'
    with open(path, 'w') as f:
        yaml.safe_dump(data, f)
    return path

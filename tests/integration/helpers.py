"""Helpers of the integration tests: run the installed console scripts, check what is left.

Test modules import these at module level (``from helpers import ...``); the fixtures are
in conftest.py. Every process a test starts must be gone when the test ends
(conftest's ``no_process_left``). Tests start ``vswt`` in a session of its own
(:func:`start_vswt`) so that a clean-up can kill the whole process group. Only this test
session's processes count: each carries ``VSWT_TEST_SESSION`` (set here, inherited by
every process a test starts), so a campaign or run of the same venv going on beside the
tests is neither reported nor killed.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from skip_policy import require  # noqa: F401  (the integration tests import it from here)

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent

#: Marks every process this test session starts (inherited through the environment).
SESSION_MARK = f'VSWT_TEST_SESSION={os.getpid()}-{time.time_ns()}'
os.environ['VSWT_TEST_SESSION'] = SESSION_MARK.split('=', 1)[1]

#: Seconds a finished test's processes may take to exit before the test fails.
LEFTOVER_GRACE_S = float(os.environ.get('VSWT_LEFTOVER_GRACE_S', '20'))


def ros_env(domain_id=None):
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    return env


def scenario_copy(tmp_path, name='region2', clock=None, sections=None) -> Path:
    """Write a copy of ``config/scenarios/NAME.yaml`` with parameters changed; return its path.

    ``clock`` updates the clock's parameters (``horizon``, ``step_timeout``, ...);
    ``sections`` maps other node sections to the parameters to set there.
    """
    import yaml
    with open(ROOT / 'config' / 'scenarios' / f'{name}.yaml') as f:
        data = yaml.safe_load(f)
    data['clock']['ros__parameters'].update(clock or {})
    for section, values in (sections or {}).items():
        data.setdefault(section, {}).setdefault('ros__parameters', {}).update(values)
    path = tmp_path / f'{name}_copy.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def default_stop_signals() -> None:
    """``preexec_fn``: the child starts with SIGINT, SIGTERM and SIGHUP at their defaults.

    A test runner started under ``nohup`` (or as a background job) ignores SIGHUP (or
    SIGINT), and an ignored signal stays ignored across exec: ``vswt`` then keeps it
    ignored on purpose (:func:`vswt_bringup.children.install`). A test that sends
    a stop signal must not depend on how the suite was started.
    """
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_DFL)


def start_vswt(args, env=None, **kwargs) -> subprocess.Popen:
    """``vswt ARGS`` in a new session (its own process group), text pipes by default.

    Its stop signals start at their defaults (:func:`default_stop_signals`) unless
    ``preexec_fn`` is given.
    """
    kwargs.setdefault('stdout', subprocess.PIPE)
    kwargs.setdefault('stderr', subprocess.PIPE)
    kwargs.setdefault('stdin', subprocess.DEVNULL)
    kwargs.setdefault('text', True)
    kwargs.setdefault('preexec_fn', default_stop_signals)
    return subprocess.Popen([str(BIN / 'vswt')] + [str(a) for a in args], cwd=ROOT,
                            env=env or ros_env(), start_new_session=True, **kwargs)


def kill_group(proc: subprocess.Popen) -> None:
    """SIGKILL the process group of ``proc`` (started with :func:`start_vswt`) and reap it."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    try:
        proc.communicate(timeout=30)
    except (subprocess.TimeoutExpired, ValueError, OSError):
        pass


def run_cli(args, timeout=240, cwd=ROOT):
    """Run ``vswt ARGS`` and return the CompletedProcess (text).

    On a timeout its whole process group is killed before the test fails.
    """
    proc = subprocess.Popen([str(BIN / 'vswt')] + [str(a) for a in args], cwd=cwd,
                            env=ros_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        stdout, stderr = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        kill_group(proc)
        pytest.fail(f'vswt {" ".join(map(str, args))} did not end within {timeout} s')
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


def assert_one_line_error(proc: subprocess.CompletedProcess, text: str, out=None) -> None:
    """Assert a refused command: exit 2, ``text`` in a single stderr line, ``out`` not made."""
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert text in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    if out is not None:
        assert not Path(out).exists(), f'{out} was created'


def vswt_processes() -> dict[int, str]:
    """pid -> command line of every live process of this session's vswt programs.

    This venv's programs whose environment holds :data:`SESSION_MARK`.
    """
    prefix = str(BIN / 'vswt')
    mark = SESSION_MARK.encode()
    found = {}
    for entry in os.listdir('/proc'):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        try:
            with open(f'/proc/{entry}/cmdline', 'rb') as f:
                argv = f.read().split(b'\0')
            with open(f'/proc/{entry}/stat', 'rb') as f:
                state = f.read().rsplit(b')', 1)[1].split()[0]
            head = [a.decode(errors='replace') for a in argv[:2]]
            if state == b'Z' or not any(a.startswith(prefix) for a in head):
                continue                  # exited (a zombie), or not a vswt program
            with open(f'/proc/{entry}/environ', 'rb') as f:
                if mark not in f.read().split(b'\0'):
                    continue              # not started by this session
        except OSError:
            continue
        found[int(entry)] = ' '.join(a.decode(errors='replace') for a in argv if a)
    return found


#: The step topics of a Region II SWTC run and their types.
STEP_TOPICS = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/wind': 'vswt_interfaces/msg/Wind',
    '/rotor_speed': 'vswt_interfaces/msg/RotorSpeed',
    '/command': 'vswt_interfaces/msg/Command',
    '/truth/plant_state': 'vswt_interfaces/msg/PlantState',
    '/truth/wind': 'vswt_interfaces/msg/Wind',
}


def payloads(bag_dir) -> dict[str, list[bytes]]:
    """Return topic -> the raw CDR payloads of a bag, in log-time order (vswt_bag's reader)."""
    from vswt_bag import iter_messages
    out: dict[str, list[bytes]] = {}
    for topic, _type, _log_ns, data in iter_messages(bag_dir):
        out.setdefault(topic, []).append(bytes(data))
    return out


def timed_payloads(bag_dir) -> dict[str, list[tuple[int, bytes]]]:
    """Return topic -> ``[(log time ns, raw CDR)]`` of a bag, in log-time order."""
    from vswt_bag import iter_messages
    out: dict[str, list[tuple[int, bytes]]] = {}
    for topic, _type, log_ns, data in iter_messages(bag_dir):
        out.setdefault(topic, []).append((log_ns, bytes(data)))
    return out

"""Runs of vswt's own graph for the benchmarks.

Distributed, composed, and with extra controllers listening on the same inputs (the scaling figure).

Every run goes through the installed launcher (``vswt run``) or, for the scaling figure,
through the same pieces of :mod:`vswt_bringup.launch` with extra ``vswt-swtc`` processes
renamed ``swtc2``, ``swtc3``, ... (``-r __node:=swtcN``) whose commands go to
``/bench/command_swtcN`` (so the plant still gets exactly one command per step), and
which the clock and the recorder expect like every other node. Figures come from the
clock's ``clock_stats.json`` (the stepping phase, discovery excluded).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

import proc as children_of_bench  # bench/proc.py: children die with the bench

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.dirname(sys.executable)


def loadavg() -> float:
    """1-minute load average of the machine."""
    with open('/proc/loadavg', encoding='ascii') as f:
        return float(f.read().split()[0])


def _dir_size(path: str) -> int:
    total = 0
    for base, _dirs, files in os.walk(path):
        for name in files:
            total += os.path.getsize(os.path.join(base, name))
    return total


def _result(out: str, horizon: float, wall: float, rc: int, text: str) -> dict:
    stats_file = os.path.join(out, 'clock_stats.json')
    stats = {}
    if os.path.exists(stats_file):
        with open(stats_file, encoding='utf-8') as f:
            stats = json.load(f)
    summary = {}
    if os.path.exists(os.path.join(out, 'summary.json')):
        with open(os.path.join(out, 'summary.json'), encoding='utf-8') as f:
            summary = json.load(f)
    sps = stats.get('steps_per_second') or summary.get('steps_per_second') or 0.0
    bag = os.path.join(out, 'bag')
    return {'rc': rc, 'steps_per_second': sps, 'steps': stats.get('steps'),
            'stepping_s': stats.get('wall_time') or summary.get('stepping_time_s'),
            'wall_s': wall, 'bag_bytes': _dir_size(bag) if os.path.isdir(bag) else 0,
            'horizon': horizon, 'error': '' if rc == 0 else text.strip().splitlines()[-3:]}


def other_library_path(path: str, prefix: str) -> str:
    """``LD_LIBRARY_PATH`` ``path`` with this venv's directories moved to venv ``prefix``."""
    return os.pathsep.join(prefix + d[len(sys.prefix):] if d.startswith(sys.prefix) else d
                           for d in path.split(os.pathsep) if d)


def run_graph(horizon: float, composed: bool = False, scenario: str | None = None,
              controller: str | None = None, env: dict | None = None,
              keep: str | None = None, params: tuple = (), vswt: str | None = None) -> dict:
    """One ``vswt run`` (Region II by default); steps/s of its stepping phase.

    ``params``: extra parameter files (``--params``); ``vswt``: the ``vswt`` program of
    another install (the protocol before, for the before/after table).
    """
    tmp = tempfile.mkdtemp(prefix='vswt-bench-')
    out = keep or os.path.join(tmp, 'run')
    program = [vswt] if vswt else [sys.executable, os.path.join(BIN, 'vswt')]
    cmd = program + ['run', '--horizon', str(horizon), '--out', out, '--no-progress']
    for path in params:
        cmd += ['--params', path]
    if scenario:
        cmd += ['--scenario', scenario]
    if controller:
        cmd += ['--controller', controller]
    if composed:
        cmd.append('--composed')
    penv = dict(os.environ if env is None else env)
    penv.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    cwd = ROOT
    if vswt:                          # that install's own prefix, and its own config/
        prefix = os.path.dirname(os.path.dirname(vswt))
        penv['AMENT_PREFIX_PATH'] = prefix
        # the ROS wheels of this process put their library directories on
        # LD_LIBRARY_PATH; the other install's processes must load their own (its messages)
        penv['LD_LIBRARY_PATH'] = other_library_path(penv.get('LD_LIBRARY_PATH', ''), prefix)
        if os.path.isdir(os.path.join(os.path.dirname(prefix), 'config')):
            cwd = os.path.dirname(prefix)
    t0 = time.monotonic()
    proc = children_of_bench.run(cmd, cwd=cwd, env=penv, capture_output=True, text=True,
                          stdin=subprocess.DEVNULL, timeout=max(600.0, horizon * 20))
    res = _result(out, horizon, time.monotonic() - t0, proc.returncode,
                  proc.stdout + proc.stderr)
    if keep is None:
        import shutil
        shutil.rmtree(tmp, ignore_errors=True)
    return res


def run_parallel_controllers(n_controllers: int, horizon: float,
                             scenario: str | None = None) -> dict:
    """Run Region II distributed, with ``n_controllers`` SWTC nodes on /rotor_speed."""
    import yaml

    from vswt_bringup import launch as L
    graph = L.Graph(L.RunOptions(scenario=scenario, horizon=horizon))
    tmp = tempfile.mkdtemp(prefix='vswt-bench-scaling-')
    out = os.path.join(tmp, 'run')
    os.makedirs(os.path.join(out, 'logs'))
    bag_dir = os.path.join(out, 'bag')
    stats_file = os.path.join(out, 'clock_stats.json')
    params = graph.launch_params(bag_dir, False, stats_file)
    extra = [f'{graph.controller}{i}' for i in range(2, n_controllers + 1)]
    clock = params['clock']['ros__parameters']
    for name in extra:                # each extra command topic: expected and recorded
        topic = f'/bench/command_{name}'
        for section in ('clock', 'recorder'):
            params[section]['ros__parameters']['step_topics'].append(topic)
        clock['publishers'].append(f'{topic}={name}')
        clock['subscribers'].append(f'{topic}=recorder')
    launch_file = os.path.join(out, 'launch.yaml')
    with open(launch_file, 'w', encoding='utf-8') as f:
        yaml.dump(params, f, Dumper=L.NoAliasDumper, sort_keys=False)
    args = graph.param_args(launch_file)
    reservation = L.DomainReservation()
    env = L.ros_environment(reservation.domain_id)
    procs: dict[str, subprocess.Popen] = {}
    t0 = time.monotonic()
    rc = -1
    try:
        commands = [(name, [L.program(name)] + args) for name in graph.control_nodes]
        commands += [(name, [L.program(graph.controller)] + args +
                      ['-r', f'__node:={name}', '-r', f'/command:=/bench/command_{name}'])
                     for name in extra]
        commands += [(name, [L.program(name)] + args) for name in ('recorder', 'clock')]
        for name, cmd in commands:
            with open(os.path.join(out, 'logs', f'{name}.log'), 'w', encoding='utf-8') as log:
                procs[name] = children_of_bench.popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                               stdin=subprocess.DEVNULL, env=env)
        deadline = time.monotonic() + max(600.0, horizon * 20)
        while procs['clock'].poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        rc = procs['clock'].poll()
        if rc is None:
            rc = -9
    finally:
        L.stop_processes(procs)
        reservation.release()
    with open(os.path.join(out, 'logs', 'clock.log'), encoding='utf-8', errors='replace') as f:
        text = f.read()
    res = _result(out, horizon, time.monotonic() - t0, rc, text or 'no output')
    res['controllers'] = n_controllers
    import shutil
    shutil.rmtree(tmp, ignore_errors=True)
    return res

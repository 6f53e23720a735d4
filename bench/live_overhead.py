#!/usr/bin/env python3
"""Cost of the live view: distributed steps/s with one Foxglove client at 20 Hz against none.

    .venv/bin/python bench/live_overhead.py [--horizon 30] [--repeats 3]

Interleaves, in one session, runs of the Region II SWTC scenario through the distributed
graph without ``--live`` and with ``--live --live-rate 20`` and a client (written to the
Foxglove WebSocket spec, tests/unit/foxglove_ws_client.py) subscribed to every channel.
Prints the median steps/s of each and the slowdown. Target: <= 5 % slower.
"""

import argparse
import importlib.util
import json
import os
import socket
import statistics
import sys
import tempfile
from pathlib import Path

import proc as children_of_bench  # bench/proc.py: children die with the bench

ROOT = Path(__file__).resolve().parents[1]
VSWT = Path(sys.executable).parent / 'vswt'


def _client():
    spec = importlib.util.spec_from_file_location(
        'foxglove_ws_client', ROOT / 'tests' / 'unit' / 'foxglove_ws_client.py')
    module = importlib.util.module_from_spec(spec)
    sys.modules['foxglove_ws_client'] = module
    spec.loader.exec_module(module)
    return module


def run(horizon: float, out: Path, live: bool) -> float:
    """One run; return its stepping speed [steps/s]."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    cmd = [str(VSWT), 'run', '--horizon', repr(horizon), '--out', str(out), '--no-progress',
           '--json']
    client = None
    if live:
        with socket.socket() as s:
            s.bind(('127.0.0.1', 0))
            port = s.getsockname()[1]
        cmd += ['--live', '--live-port', str(port), '--live-rate', '20']
        topics = ['/clock', '/wind', '/truth/wind', '/rotor_speed', '/command',
                  '/truth/plant_state', '/live/rotor_speed_ref']
        client = _client().FoxgloveClient(f'ws://127.0.0.1:{port}', topics,
                                          connect_timeout=120).start()
    proc = children_of_bench.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    got = client.stop() if client else None
    if proc.returncode != 0:
        raise SystemExit(f'run failed: {proc.stderr.strip().splitlines()[-1:]}')
    s = json.loads(proc.stdout)
    if got is not None and not sum(len(v) for v in got.messages.values()):
        raise SystemExit('the client received nothing')
    return s['steps_per_second']


def main(argv=None) -> int:
    """Run the benchmark; see the module docstring."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--horizon', type=float, default=30.0)
    p.add_argument('--repeats', type=int, default=3)
    args = p.parse_args(argv)
    speeds: dict[bool, list[float]] = {False: [], True: []}
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix='vswt-bench-live-') as tmp:
        for i in range(args.repeats):
            for live in (False, True):
                speeds[live].append(run(args.horizon, Path(tmp) / f'{i}-{live}', live))
    none, one = statistics.median(speeds[False]), statistics.median(speeds[True])
    print(f'Region II SWTC, distributed, {args.horizon:g} s simulated, {args.repeats} interleaved '
          f'repeats, load {load0:.1f} -> {os.getloadavg()[0]:.1f}')
    print(f'  no live view          {none:8.0f} steps/s  (runs: '
          f'{", ".join(f"{v:.0f}" for v in speeds[False])})')
    print(f'  one client at 20 Hz   {one:8.0f} steps/s  (runs: '
          f'{", ".join(f"{v:.0f}" for v in speeds[True])})')
    print(f'slowdown with a live client: {100 * (1 - one / none):.1f} %')
    return 0


if __name__ == '__main__':
    sys.exit(main())

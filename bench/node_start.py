"""The start of a QSMC controller node, with an empty and with a filled compile cache.

A node process starts by importing its modules, validating its parameters, creating the
rclpy node and, on its first step, running its law for the first time: with the compiled
kernels (:mod:`vswt_common.jit`) that first call loads each kernel from the compile cache
(warm) or compiles it (cold, an empty ``VSWT_CACHE_DIR``). Each figure is a fresh Python
process of the install's own interpreter that does exactly that, with the launcher's
parameter files of the paper's Region II QSMC scenario (corrected variant), and times:

* ``start``: imports, parameter validation, rclpy init and the node's construction;
* ``first step``: the node's first ``_step`` (its law on the inputs of one stamp, then the
  publication of ``/command``);
* ``total``: both.

``--python`` names the interpreter of another install (e.g. a clone of an earlier commit
with its own ``make setup``), so one run prints both installs side by side.

    python bench/node_start.py [--repeats 3] [--python OTHER/.venv/bin/python]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile

import proc as children_of_bench  # bench/proc.py: children die with the bench

#: What the measured process runs (it prints one JSON line of seconds).
CHILD = r'''
import json, os, sys, tempfile, time
t0 = time.perf_counter()
import yaml
import rclpy
from vswt_bringup.compare import variant_files
from vswt_bringup.launch import Graph, RunOptions, NoAliasDumper
from vswt_common.runner import load_parameter_sources
from vswt_common.lockstep import NodeSetup
from vswt_controller.qsmc_node import QsmcNode
from vswt_interfaces.msg import DisturbanceEstimate, RotorSpeed, StateEstimate, Wind
files = variant_files('corrected', ['qsmc', 'smo', 'nfdo'], 2)
graph = Graph(RunOptions(controller='qsmc', extra_files=files))
tmp = tempfile.mkdtemp(prefix='vswt-bench-start-')
launch_file = os.path.join(tmp, 'launch.yaml')
with open(launch_file, 'w', encoding='utf-8') as f:
    yaml.dump(graph.launch_params(tmp, False, ''), f, Dumper=NoAliasDumper, sort_keys=False)
setup = NodeSetup('qsmc', load_parameter_sources(graph.param_args(launch_file)))
rclpy.init()
node = QsmcNode(setup)
t1 = time.perf_counter()
rs = RotorSpeed(); rs.rotor_speed = 0.9
w = Wind(); w.wind_speed = 7.0
se = StateEstimate(); se.rotor_speed = 0.9; se.generator_speed = 0.9 * 97.0
de = DisturbanceEstimate()
msgs = {'rotor_speed': rs, 'wind': w, 'state_estimate': se, 'disturbance_estimate': de}
node._step(0, {k: msgs[k] for k in node.inputs})
t2 = time.perf_counter()
node.destroy_node()
rclpy.shutdown()
print(json.dumps({'start': t1 - t0, 'first_step': t2 - t1, 'total': t2 - t0}))
'''


def start_times(python: str, cache: str) -> dict:
    """Seconds of one node start by ``python`` with compile cache ``cache``."""
    prefix = os.path.dirname(os.path.dirname(python))
    env = dict(os.environ, VSWT_CACHE_DIR=cache, AMENT_PREFIX_PATH=prefix)
    # this process's ROS wheels put their library directories on LD_LIBRARY_PATH: another
    # install's process must load its own
    env['LD_LIBRARY_PATH'] = os.pathsep.join(
        prefix + d[len(sys.prefix):] if d.startswith(sys.prefix) else d
        for d in env.get('LD_LIBRARY_PATH', '').split(os.pathsep) if d)
    env.pop('NUMBA_CACHE_DIR', None)
    out = children_of_bench.run([python, '-c', CHILD], env=env, capture_output=True, text=True,
                         timeout=300)
    if out.returncode != 0:
        tail = (out.stderr.strip().splitlines() or ['?'])[-1]
        raise RuntimeError(f'{python}: node start failed: {tail}')
    return json.loads(out.stdout.strip().splitlines()[-1])


def measure(python: str = sys.executable, repeats: int = 3) -> dict:
    """{'cold': [...], 'warm': [...]}: each a list of start-time dicts, one per repeat.

    Each cold start has an empty compile cache of its own; the warm starts reuse the
    cache the first cold start filled.
    """
    cold, warm = [], []
    with tempfile.TemporaryDirectory(prefix='vswt-bench-cache-') as root:
        for i in range(repeats):
            cache = os.path.join(root, f'cold{i}')
            cold.append(start_times(python, cache))
        for _ in range(repeats):
            warm.append(start_times(python, os.path.join(root, 'cold0')))
    return {'cold': cold, 'warm': warm}


def lines(label: str, figures: dict) -> list[str]:
    """Rows ``cold``/``warm`` of one install: medians of start, first step and total [s]."""
    rows = []
    for kind in ('cold', 'warm'):
        runs = figures[kind]
        med = {k: statistics.median(r[k] for r in runs) for k in ('start', 'first_step',
                                                                    'total')}
        rows.append(f'  {label:26s} {kind + " cache":11s} {med["start"]:7.2f} '
                    f'{med["first_step"]:11.2f} {med["total"]:7.2f}   s (median of {len(runs)})')
    return rows


HEADER = f'  {"install":26s} {"":11s} {"start":>7s} {"first step":>11s} {"total":>7s}'


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--python', default='', help='interpreter of another install to '
                    'measure beside this one')
    a = ap.parse_args(argv)
    print('QSMC node start (imports, parameters, rclpy node; then its first step):')
    print(HEADER)
    if a.python:
        for ln in lines('other install', measure(a.python, a.repeats)):
            print(ln)
    for ln in lines('this install', measure(sys.executable, a.repeats)):
        print(ln)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

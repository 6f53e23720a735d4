"""vswt benchmarks (``make bench``).

The lockstep graph against bare rclpy messaging, and the numerical core alone, measured side by side
in one run.

Figures, each as min / median / max over ``--repeats`` (the repeats of the ring, the
distributed and the composed graph are interleaved, so a change of machine load hits all
of them alike):

1. bare rclpy ring: N processes passing one stamped message in lockstep, N = the critical
   path's hop count of our graph per step (derived below from the node classes), vswt's
   executor, spin loop and step QoS (``bench/ring.py``);
2. our distributed graph on the Region II scenario (every node a process), steps/s of the
   stepping phase (the clock's ``clock_stats.json``);
3. our composed graph (every node in one process, one executor);
4. the ROS-free numerical core in a plain loop, steps/s and the cost of each piece
   (``bench/core.py``);
5. ratios (2)/(1), (3)/(4) and the real-time factors of (2) and (3).

Then the executor and QoS checks (SingleThreadedExecutor, volatile QoS, composed without
the local bus), the scaling figure (1, 2, 4 SWTC controllers on the same inputs, and bag
size per simulated second) and, once its nodes exist, the paper's 100 s QSMC scenario.
The last three lines printed are ``ratio distributed/ring: X.XX``,
``ratio core/composed-graph: X`` (the core engine's SWTC steps/s, bench/engine.py, against
the composed graph's) and ``ratio distributed/bare-graph: X.XX``.

    python bench/run.py [--horizon 100] [--repeats 3] [--quick] [--json FILE]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import bare_graph  # noqa: E402
import core  # noqa: E402
import graph  # noqa: E402
import node_start  # noqa: E402
import ring  # noqa: E402

#: The ``vswt`` of another install to compare against (e.g. a clone of an earlier commit
#: with its own ``make setup``): ``VSWT_BENCH_BEFORE=/path/to/clone/.venv/bin/vswt``, and
#: what it is, for the table (``VSWT_BENCH_BEFORE_LABEL``, e.g. "without the kernels").
BEFORE_VSWT = os.environ.get('VSWT_BENCH_BEFORE', '')
BEFORE_LABEL = os.environ.get('VSWT_BENCH_BEFORE_LABEL', 'the other install')

#: Control periods of the QSMC table [s].
QSMC_PERIODS = (0.01, 0.005, 0.002, 0.001)


def deliveries(controller: str | None = None) -> dict:
    """DDS deliveries per step of our graph, now and with per-node StepAcks (before).

    One delivery per (step topic, subscription) pair, from the launcher's wiring
    (``subscribers`` of the clock's parameters), plus the recorder's acknowledgement every
    ``ack_every`` steps. Before: the same data deliveries without the clock's ``/command``
    reader, plus a StepAck per control node to the clock and the recorder, plus the
    recorder's acknowledgement every step.
    """
    from vswt_bringup.launch import Graph, RunOptions
    g = Graph(RunOptions(controller=controller))
    p = g.launch_params('/tmp/unused', False, '')
    clock, rec = p['clock']['ros__parameters'], p['recorder']['ros__parameters']
    data = len(clock['subscribers'])
    now = data + 1.0 / rec['ack_every']
    before = (data - 1) + 2 * len(g.control_nodes) + 1
    return {'now': now, 'data': data, 'before': before}

ESTIMATE_INPUTS = ('state_estimate', 'disturbance_estimate')


def critical_path(controller: str | None = None, scenario: str | None = None) -> list[str]:
    """Return the nodes one step passes through in order, from the node classes of the graph.

    clock -> wind (on /clock) -> plant (on /wind: measurement) -> [observers, in pipeline
    order, when the controller takes an estimate] -> controller -> plant (on /command:
    integration, acknowledgement) -> clock.
    """
    from vswt_bringup.launch import Graph, RunOptions, node_class
    g = Graph(RunOptions(scenario=scenario, controller=controller))
    inputs = tuple(getattr(node_class(g.controller), 'inputs', ('rotor_speed',)))
    observers = g.observers if any(i in inputs for i in ESTIMATE_INPUTS) else []
    return ['clock', 'wind', 'plant'] + list(observers) + [g.controller, 'plant', 'clock']


def machine() -> dict:
    import importlib.metadata as md
    cpu = ''
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as f:
            cpu = next((ln.split(':', 1)[1].strip() for ln in f if ln.startswith('model name')),
                       '')
    except OSError:
        pass

    def version(dist):
        try:
            return md.version(dist)
        except md.PackageNotFoundError:
            return 'not installed'
    return {'nproc': os.cpu_count(), 'cpu': cpu, 'python': platform.python_version(),
            'rclpy': version('ros-jazzy-rclpy'), 'rmw': os.environ.get(
                'RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp') + ' ' +
            version('ros-jazzy-rmw-fastrtps-cpp'),
            'executor': os.environ.get('VSWT_EXECUTOR', 'events'),
            'kernel': platform.release()}


def mmm(values) -> tuple[float, float, float]:
    values = [v for v in values if v]
    if not values:
        return (0.0, 0.0, 0.0)
    return (min(values), statistics.median(values), max(values))


def row(label: str, values, unit: str = 'steps/s') -> str:
    """One line of the table: a label padded to 52 columns, then min / median / max."""
    return f'{label:52s} {fmt(values, unit)}'


def fmt(values, unit: str = 'steps/s') -> str:
    lo, med, hi = mmm(values)
    if not med:
        return 'failed'
    return f'{lo:8.0f} {med:8.0f} {hi:8.0f}  {unit}'


def _ok(results):
    return [r['steps_per_second'] for r in results if r.get('rc') == 0]


def _note_failures(name, results):
    for r in results:
        if r.get('rc') != 0:
            print(f'  ({name}: a run failed, rc {r.get("rc")}: {r.get("error")})', flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--horizon', type=float, default=100.0,
                    help='simulated seconds of each graph run (Region II: 100)')
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--ring-steps', type=int, default=5000)
    ap.add_argument('--core-steps', type=int, default=10_000)
    ap.add_argument('--scaling-horizon', type=float, default=20.0)
    ap.add_argument('--quick', action='store_true',
                    help='20 s runs, 2 repeats, short scaling (a look, not a record)')
    ap.add_argument('--skip', default='', help='comma list: graphs (the interleaved table '
                    'and the core), checks, scaling, qsmc, before, start')
    ap.add_argument('--qsmc-horizon', type=float, default=100.0,
                    help='simulated seconds of each QSMC run (the paper: 100)')
    ap.add_argument('--qsmc-periods', type=lambda t: [float(x) for x in t.split(',')],
                    default=list(QSMC_PERIODS), help='control periods of the QSMC table [s]')
    ap.add_argument('--json', default='', help='also write every figure to this file')
    a = ap.parse_args(argv)
    if a.quick:
        a.horizon, a.repeats, a.ring_steps, a.core_steps = 20.0, 2, 3000, 5000
        a.scaling_horizon = 10.0
    skip = set(filter(None, a.skip.split(',')))
    os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    period = 0.01
    figures: dict = {'machine': machine(), 'load': {}}
    m = figures['machine']
    print(f"machine: {m['nproc']} cores, {m['cpu']}, Linux {m['kernel']}, Python {m['python']},"
          f" ros-jazzy-rclpy {m['rclpy']}, {m['rmw']}, executor {m['executor']}", flush=True)
    figures['load']['start'] = graph.loadavg()
    print(f'load average at start: {figures["load"]["start"]:.2f}', flush=True)

    path = critical_path()
    hops = len(path) - 1
    figures['critical_path'] = path
    print(f'critical path per step: {" -> ".join(path)} = {hops} hops', flush=True)

    dl = deliveries()
    figures['deliveries'] = dl
    print(f'deliveries per step (SWTC): {dl["now"]:.1f} now ({dl["data"]} data + the '
          f'recorder\'s acknowledgement every few steps), {dl["before"]} with per-node '
          f'StepAcks, {bare_graph.DELIVERIES} bare graph, {hops} ring', flush=True)
    before = BEFORE_VSWT if BEFORE_VSWT and os.path.exists(BEFORE_VSWT) \
        and 'before' not in skip else None
    t_bench = time.monotonic()
    ring_r, dist_r, comp_r, bare_r, before_r, before_c = [], [], [], [], [], []
    bag_bytes = []
    for i in range(a.repeats if 'graphs' not in skip else 0):
        print(f'repeat {i + 1}/{a.repeats}: ring ...', end='', flush=True)
        try:
            ring_r.append({'rc': 0, **ring.run_ring(hops, a.ring_steps)})
        except Exception as exc:
            ring_r.append({'rc': 1, 'error': repr(exc), 'steps_per_second': 0})
        print(' bare graph ...', end='', flush=True)
        try:
            bare_r.append({'rc': 0, **bare_graph.run_bare(int(round(a.horizon / period)))})
            if not bare_r[-1]['steps_per_second']:
                bare_r[-1]['rc'] = 1
        except Exception as exc:
            bare_r.append({'rc': 1, 'error': repr(exc), 'steps_per_second': 0})
        print(' distributed ...', end='', flush=True)
        r = graph.run_graph(a.horizon)
        dist_r.append(r)
        if r['rc'] == 0:
            bag_bytes.append(r['bag_bytes'] / a.horizon)
        if before:
            print(' before ...', end='', flush=True)
            before_r.append(graph.run_graph(a.horizon, vswt=before))
        print(' composed ...', end='', flush=True)
        comp_r.append(graph.run_graph(a.horizon, composed=True))
        if before:
            print(' before composed ...', end='', flush=True)
            before_c.append(graph.run_graph(a.horizon, composed=True, vswt=before))
        print(f' load {graph.loadavg():.1f}', flush=True)
    print('core ...', flush=True)
    core_r = core.measure(a.core_steps, a.repeats) if 'graphs' not in skip else {}
    print('core engine ...', flush=True)
    import engine as engine_bench
    engine_r = engine_bench.measure(repeats=a.repeats) if 'graphs' not in skip else {}
    figures['engine'] = engine_r
    figures.update(ring=ring_r, distributed=dist_r, composed=comp_r, core=core_r,
                   bare_graph=bare_r, before_distributed=before_r, before_composed=before_c)
    for name, res in (('ring', ring_r), ('distributed', dist_r), ('composed', comp_r),
                      ('bare graph', bare_r), ('before', before_r),
                      ('before composed', before_c)):
        _note_failures(name, res)

    checks = {}
    if 'checks' not in skip:
        n = max(1, min(2, a.repeats))
        print('checks: ring with SingleThreadedExecutor, ring with volatile QoS, distributed '
              'with SingleThreadedExecutor, composed without the local bus ...', flush=True)
        env_single = dict(os.environ, VSWT_EXECUTOR='single')
        checks['ring_single'] = [ring.run_ring(hops, max(1000, a.ring_steps // 3), env=env_single)
                                 for _ in range(n)]
        checks['ring_step'], checks['ring_volatile'] = [], []
        for _ in range(n):           # alternated: the QoS difference, not the load's drift
            checks['ring_step'].append(ring.run_ring(hops, a.ring_steps))
            checks['ring_volatile'].append(ring.run_ring(hops, a.ring_steps, qos='volatile'))
        checks['distributed_single'] = [graph.run_graph(min(a.horizon, 20.0), env=env_single)
                                        for _ in range(n)]
        checks['composed_no_bus'] = [graph.run_graph(min(a.horizon, 20.0), composed=True,
                                                     env=dict(os.environ, VSWT_LOCAL_BUS='0'))
                                     for _ in range(n)]
        figures['checks'] = checks

    scaling = {}
    if 'scaling' not in skip:
        print('scaling: 1, 2, 4 SWTC controllers on /rotor_speed ...', flush=True)
        for n_ctl in (1, 2, 4):
            scaling[n_ctl] = [graph.run_parallel_controllers(n_ctl, a.scaling_horizon)
                              for _ in range(max(1, min(2, a.repeats)))]
        figures['scaling'] = scaling

    qsmc = None
    if 'qsmc' not in skip and importlib.util.find_spec('vswt_controller.qsmc_node') is not None:
        print('the paper\'s Region II QSMC scenario, 100 s, distributed, control periods '
              f'{", ".join(f"{p * 1e3:g}" for p in a.qsmc_periods)} ms ...', flush=True)
        qpath = critical_path('qsmc')
        from vswt_bringup.compare import variant_files
        from vswt_common.schemas_controllers import REQUIRED_OBSERVERS
        # the corrected laws (config/variants/corrected/): the literal ones run away
        corrected = variant_files('corrected', ['qsmc', *REQUIRED_OBSERVERS['qsmc']], 2)
        qsmc = {'path': qpath, 'horizon': a.qsmc_horizon, 'runs': {}, 'files': corrected}
        tmp = os.path.join(os.environ.get('TMPDIR', '/tmp'), f'vswt-bench-{os.getpid()}')
        os.makedirs(tmp, exist_ok=True)
        for period_s in a.qsmc_periods:
            pfile = os.path.join(tmp, f'period_{period_s:g}.yaml')
            with open(pfile, 'w', encoding='utf-8') as f:
                f.write(f'/**:\n  ros__parameters:\n    control_period: {period_s!r}\n')
            keep = os.path.join(tmp, f'qsmc_{period_s:g}')
            r = graph.run_graph(a.qsmc_horizon, controller='qsmc', params=(*corrected, pfile),
                                keep=keep)
            r['metrics'] = _metrics(keep)
            qsmc['runs'][period_s] = r
            print(f'  {period_s * 1e3:g} ms: rc {r["rc"]}, {r["wall_s"]:.1f} s wall', flush=True)
        figures['qsmc'] = qsmc
    starts = {}
    if 'start' not in skip:
        print('QSMC node start, empty and filled compile cache ...', flush=True)
        n = max(1, min(3, a.repeats))
        if before:
            starts[BEFORE_LABEL] = node_start.measure(
                os.path.join(os.path.dirname(before), 'python'), n)
        starts['this install'] = node_start.measure(sys.executable, n)
        figures['node_start'] = starts
    figures['load']['end'] = graph.loadavg()
    figures['bench_wall_s'] = time.monotonic() - t_bench

    # -- the table ------------------------------------------------------------------------
    ring_sps, dist_sps, comp_sps = _ok(ring_r), _ok(dist_r), _ok(comp_r)
    print()
    print(f'{"":52s} {"min":>8s} {"median":>8s} {"max":>8s}')
    print(row(f'(1) bare rclpy ring, {hops} processes, {hops} hops/step', ring_sps))
    procs = len(set(path)) + 1      # and the recorder
    print(row(f'(2) distributed graph, Region II, {procs} processes', dist_sps))
    print(row('(3) composed graph, one process', comp_sps))
    core_sps = []
    for name in ('swtc', 'qsmc') if core_r else ():
        c = core_r.get(name, {})
        if 'skipped' in c:
            print(f'(4) core, {name}: skipped ({c["skipped"]})')
            continue
        label = 'plant + SWTC' if name == 'swtc' else 'plant + SMO + NFDO + QSMC'
        print(row(f'(4) numerical core, {label}', c['steps_per_second']))
        for piece, us in c['per_step_us'].items():
            print(f'      {piece:44s} {us:8.1f} us/step')
        if name == 'swtc':
            core_sps = c['steps_per_second']
    ratio = (statistics.median(dist_sps) / statistics.median(ring_sps)
             if dist_sps and ring_sps else 0.0)
    comp_core = (statistics.median(comp_sps) / statistics.median(core_sps)
                 if comp_sps and core_sps else 0.0)
    print(f'(5) distributed/ring {ratio:.2f}   composed/core {comp_core:.2f}   real-time factor '
          f'at {period:g} s: distributed '
          f'{statistics.median(dist_sps) * period if dist_sps else 0:.1f}'
          f', composed {statistics.median(comp_sps) * period if comp_sps else 0:.1f}')
    if bag_bytes:
        print(f'    bag: {statistics.median(bag_bytes) / 1024:.1f} KiB per simulated second '
              f'(zstd chunks, every topic)')
    if checks:
        print()
        print(row('ring, SingleThreadedExecutor',
                  [r['steps_per_second'] for r in checks['ring_single']]))
        print(row('ring, step QoS (transient-local), beside the next',
                  [r['steps_per_second'] for r in checks['ring_step']]))
        print(row('ring, volatile QoS (reliable, keep-last 100)',
                  [r['steps_per_second'] for r in checks['ring_volatile']]))
        print(row('distributed, SingleThreadedExecutor (<= 20 s)',
                  _ok(checks['distributed_single'])))
        print(row('composed without the local bus (<= 20 s)', _ok(checks['composed_no_bus'])))
    if scaling:
        print()
        print(f'scaling ({a.scaling_horizon:g} s runs): SWTC controllers on the same inputs')
        for n_ctl, res in scaling.items():
            ok = [r for r in res if r.get('rc') == 0]
            kib = (statistics.median([r['bag_bytes'] / r['horizon'] for r in ok]) / 1024
                   if ok else 0.0)
            print(row(f'  {n_ctl} controller(s), {procs + n_ctl - 1} processes', _ok(res))
                  + f'   bag {kib:6.1f} KiB per simulated s')
    if bare_r or before_r:
        print()
        print(row(f'(6) bare rclpy graph, same topology, {bare_graph.DELIVERIES} deliveries/step',
                  _ok(bare_r)))
        if before_r:
            print(row(f'(7) before ({BEFORE_LABEL}), distributed', _ok(before_r)))
            print(row(f'(7) before ({BEFORE_LABEL}), composed', _ok(before_c)))
            b, d, bc = _ok(before_r), dist_sps, _ok(before_c)
            if b and d and bc and comp_sps:
                print(f'    after/before: distributed '
                      f'{statistics.median(d) / statistics.median(b):.2f}, composed '
                      f'{statistics.median(comp_sps) / statistics.median(bc):.2f}')
    if qsmc is not None:
        h = qsmc['horizon']
        print()
        print(f'QSMC, Region II, distributed, {h:g} s, {len(qsmc["path"]) - 1} hops '
              f'({" -> ".join(qsmc["path"])}):')
        print(f'  {"period":>8s} {"steps":>7s} {"wall s":>8s} {"stepping s":>10s} '
              f'{"steps/s":>8s} {"RMS t>10 s":>11s} {"RMS whole":>10s}  rad/s')
        for period_s, r in qsmc['runs'].items():
            met = r.get('metrics') or {}
            if r['rc'] != 0:
                print(f'  {period_s * 1e3:6g} ms  failed: {r["error"]}')
                continue
            print(f'  {period_s * 1e3:6g} ms {r["steps"] or 0:7d} {r["wall_s"]:8.1f} '
                  f'{r["stepping_s"] or 0:10.1f} {r["steps_per_second"]:8.0f} '
                  f'{met.get("rms_tracking_error_after_transient", float("nan")):11.3e} '
                  f'{met.get("rms_tracking_error", float("nan")):10.3e}')
        print('  target: 100 s at 2 ms <= 60 s wall')
    if starts:
        print()
        print('QSMC node start (imports, parameters, rclpy node; then its first step):')
        print(node_start.HEADER)
        for label, fig in starts.items():
            for ln in node_start.lines(label, fig):
                print(ln)
    print()
    print(f'load average: {figures["load"]["start"]:.2f} at start, {figures["load"]["end"]:.2f} '
          f'at end ({m["nproc"]} cores); bench took {figures["bench_wall_s"]:.0f} s')
    if a.json:
        with open(a.json, 'w', encoding='utf-8') as f:
            json.dump(figures, f, indent=1, default=str)
    if engine_r:
        print('\n'.join(engine_bench.lines(engine_r)))
    print(f'ratio distributed/ring: {ratio:.2f}')
    swtc_core = engine_r.get('swtc (Region II)', {}).get('steps_per_second') if engine_r else None
    core_ratio = (statistics.median(swtc_core) / statistics.median(comp_sps)
                  if swtc_core and comp_sps else 0.0)
    print(f'ratio core/composed-graph: {core_ratio:.1f}')
    bare_sps = _ok(bare_r)
    bare_ratio = (statistics.median(dist_sps) / statistics.median(bare_sps)
                  if dist_sps and bare_sps else 0.0)
    print(f'ratio distributed/bare-graph: {bare_ratio:.2f}')
    return 0


def _metrics(run_dir: str) -> dict:
    """Return the run's tracking metrics from its summary.json (empty if none)."""
    path = os.path.join(run_dir, 'summary.json')
    if not os.path.exists(path):
        return {}
    with open(path, encoding='utf-8') as f:
        return json.load(f).get('metrics') or {}


if __name__ == '__main__':
    raise SystemExit(main())

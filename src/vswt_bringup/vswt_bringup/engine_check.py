"""The core engine against the graph: the same case run both ways, compared bit for bit.

A case is a built-in controller in one region (a full-range law in both: region 0), with
the plant's uncertainty on or off and one control-side wind. :func:`check_case` runs it
through the graph (``vswt run``, distributed and/or composed), records it in the core
engine in this process, and compares every step topic both hold (``/command``,
``/rotor_speed``, ``/truth/plant_state``, ``/truth/wind``, ``/wind``, ``/state_estimate``,
``/disturbance_estimate``) message by message, every float64 field bit for bit
(:func:`vswt_bringup.engine.compare_to_bag`).

``python -m vswt_bringup.engine_check [--horizon 20] [--modes distributed composed]``
checks every case of :data:`CASES` (the tests check a subset that covers each law, each
region, each wind and both uncertainty settings).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass

import yaml

from vswt_common.config import find_config

#: (controller, regions) of the built-in laws; open loop runs the Table 1 test; region 0 is
#: a full-range law's (both regions, config/scenarios/through_rated.yaml's wind compressed
#: into the horizon: :data:`FULL_RANGE_WIND`).
LAW_REGIONS = (('swtc', (2,)), ('pi', (3,)), ('qft', (2, 3)), ('smc', (2, 3)),
               ('qsmc', (2, 3)), ('rosco', (2, 3)), ('openloop', (2,)),
               ('swtc_pi', (0,)), ('qft_full', (0,)), ('smc_full', (0,)),
               ('qsmc_full', (0,)))
#: (time s, wind m/s) of a full-range case: 9 -> 14 m/s at 2 s -> 9 m/s at 10 s, so that
#: a 20 s case switches up (about 5 s) and back down (about 16 s).
FULL_RANGE_WIND = ((0.0, 9.0), (2.0, 9.0), (2.01, 14.0), (10.0, 14.0), (10.01, 9.0),
                   (600.0, 9.0))
WINDS = ('true', 'anemometer', 'estimator')
#: The wind profiles of the cases: the paper's sinusoids (uniform over the rotor), or the
#: turbulent scenario's IEC turbulence, whose rotor-effective wind the plant feels while
#: the anemometer reads the hub point (docs/rotor_wind.md).
PROFILES = ('paper', 'turbulent')


@dataclass(frozen=True)
class Case:
    """One law, region (0: both, a full-range law), uncertainty, control-side wind, profile."""

    controller: str
    region: int
    uncertainty: bool
    wind_measurement: str
    profile: str = 'paper'

    @property
    def name(self) -> str:
        """Return a short name (``qsmc-r3-unc-estimator``, ``smc_full-full-nom-true``)."""
        region = f'r{self.region}' if self.region else 'full'
        return (f'{self.controller}-{region}-{"unc" if self.uncertainty else "nom"}-'
                f'{self.wind_measurement}' + ('' if self.profile == 'paper'
                                              else f'-{self.profile}'))


#: Every case: each law in each of its regions, uncertainty on and off, each wind; then
#: ROSCO and QSMC in Region III under the turbulent scenario's rotor-effective wind.
CASES = tuple(Case(c, r, u, w) for c, regions in LAW_REGIONS for r in regions
              for u in (False, True) for w in WINDS) + tuple(
    Case(c, 3, False, w, 'turbulent') for c in ('rosco', 'qsmc') for w in WINDS)


def scenario_files(case: Case, horizon: float, directory: str) -> tuple[str, list[str]]:
    """Return the scenario and the extra parameter files of ``case`` (written in ``directory``).

    The paper's scenario of the region (Table 1's for open loop; the through-rated step
    for a full-range law, its wind :data:`FULL_RANGE_WIND`; the turbulent scenario for a
    ``turbulent`` case), the corrected variant of the law (``config/variants/corrected``;
    a full-range law's composed from its sub-laws') and a file setting the horizon and the
    uncertainty (and a turbulent case's region).
    """
    from .compare import variant_files
    common: dict = {'uncertainty': case.uncertainty}
    own_params: dict = {'/**': {'ros__parameters': common},
                        'clock': {'ros__parameters': {'horizon': float(horizon)}}}
    if case.region == 0:
        scenario = find_config('scenarios/through_rated.yaml')
        wind = os.path.join(directory, f'{case.name}-wind.csv')
        with open(wind, 'w', encoding='utf-8') as f:
            f.write('time,wind_speed\n' + ''.join(f'{t},{v}\n' for t, v in FULL_RANGE_WIND))
        own_params['wind'] = {'ros__parameters': {'csv': {'file': wind}}}
    elif case.profile == 'turbulent':
        scenario = find_config('scenarios/turbulent.yaml')
        common['region'] = case.region
    else:
        scenario = find_config('scenarios/table1.yaml' if case.controller == 'openloop'
                               else f'scenarios/region{case.region}.yaml')
    extra = variant_files('corrected', [case.controller], case.region)
    own = os.path.join(directory, f'{case.name}.yaml')
    with open(own, 'w', encoding='utf-8') as f:
        yaml.safe_dump(own_params, f)
    extra.append(own)
    return scenario, extra


def core_loop(scenario: str, controller: str, extra: list[str], wind_measurement: str):
    """Build the core engine's loop of a case (:class:`.engine.CoreLoop`), not yet run."""
    from vswt_common.config import params_from_data

    from .engine import CoreLoop
    from .launch import Graph, RunOptions
    graph = Graph(RunOptions(scenario=scenario, controller=controller, extra_files=extra,
                             wind_measurement=wind_measurement))
    with tempfile.TemporaryDirectory(prefix='vswt-engine-') as tmp:
        launch = graph.launch_params(os.path.join(tmp, 'bag'), False,
                                     os.path.join(tmp, 'stats.json'))
    return CoreLoop(graph, graph.setups(params_from_data(launch, '<launcher>')))


def record_core(scenario: str, controller: str, extra: list[str], wind_measurement: str,
                stats: dict | None = None):
    """Run a case in the core engine in this process; return (code, message, recording, ns).

    ``ns`` is the control period in ns (the recording's step grid); ``stats``, when given,
    receives the engine's (``wall_time`` of the stepping alone, ``steps_per_second``,
    ``loop``: ``compiled`` or ``python (why)``).
    """
    from vswt_common.config import params_from_data
    from vswt_common.simtime import period_to_ns

    from .engine import run_core
    from .launch import Graph, RunOptions
    graph = Graph(RunOptions(scenario=scenario, controller=controller, extra_files=extra,
                             wind_measurement=wind_measurement))
    with tempfile.TemporaryDirectory(prefix='vswt-engine-') as tmp:
        launch = graph.launch_params(os.path.join(tmp, 'bag'), False,
                                     os.path.join(tmp, 'stats.json'))
    setups = graph.setups(params_from_data(launch, '<launcher>'))
    code, message, run_stats, recording = run_core(graph, setups)
    if stats is not None:
        stats.update(run_stats)
    return code, message, recording, period_to_ns(setups['clock'].values['control_period'])


def run_graph(scenario: str, controller: str, extra: list[str], wind_measurement: str,
              out: str, composed: bool, env=None, timeout: float = 600.0) -> dict:
    """Run a case through the graph with ``vswt run``; return its summary (``--json``)."""
    from .launch import summary_from_output
    args = [os.path.join(os.path.dirname(sys.executable), 'vswt'), 'run',
            '--scenario', scenario, '--controller', controller, '--wind-measurement',
            wind_measurement, '--out', out, '--no-progress', '--json']
    for path in extra:
        args += ['--params', path]
    if composed:
        args.append('--composed')
    proc = subprocess.run(args, capture_output=True, text=True, timeout=timeout, env=env,
                          check=False)
    summary = summary_from_output(proc.stdout)
    if not summary:
        raise RuntimeError(f'vswt run {controller} exited {proc.returncode}: '
                           f'{proc.stderr.strip()[-800:]}')
    return summary


def check_case(case: Case, directory: str, horizon: float = 20.0,
               modes=('distributed', 'composed'), env=None) -> dict:
    """Run ``case`` through the graph (each of ``modes``) and the core engine; compare.

    Returns ``{mode: {'messages', 'values', 'mismatches', 'status', 'core_status'}}``.
    """
    from .engine import compare_to_bag
    os.makedirs(directory, exist_ok=True)
    scenario, extra = scenario_files(case, horizon, directory)
    code, message, recording, period_ns = record_core(scenario, case.controller, extra,
                                                      case.wind_measurement)
    results = {}
    for mode in modes:
        out = os.path.join(directory, f'{case.name}-{mode}')
        summary = run_graph(scenario, case.controller, extra, case.wind_measurement, out,
                            mode == 'composed', env)
        result = compare_to_bag(recording, os.path.join(out, 'bag'), period_ns)
        result['status'] = summary['status']
        result['core_status'] = 'completed' if code == 0 else f'FAILED ({message})'
        results[mode] = result
    return results


def warm(horizon: float = 0.05) -> int:
    """Compile every kernel into the cache: each law, region, wind and uncertainty, briefly.

    Returns the number of short core-engine runs made (``make setup`` calls this once).
    """
    import contextlib
    import io
    n = 0
    with tempfile.TemporaryDirectory(prefix='vswt-warm-') as tmp:
        for case in CASES:
            scenario, extra = scenario_files(case, horizon, tmp)
            with contextlib.redirect_stdout(io.StringIO()):      # ROSCO's banner
                record_core(scenario, case.controller, extra, case.wind_measurement)
            n += 1
    return n


def main(argv=None) -> int:
    """Check every case of :data:`CASES`; print a line per case and the totals."""
    ap = argparse.ArgumentParser(prog='python -m vswt_bringup.engine_check',
                                 description=__doc__.splitlines()[0])
    ap.add_argument('--horizon', type=float, default=20.0)
    ap.add_argument('--modes', nargs='+', choices=('distributed', 'composed'),
                    default=['distributed', 'composed'])
    ap.add_argument('--only', nargs='*', default=None, help='case names to check')
    ap.add_argument('--out', default=None, help='directory of the runs (default: a temporary one)')
    ap.add_argument('--warm', action='store_true',
                    help='only compile every kernel into the cache (short core-engine runs)')
    a = ap.parse_args(argv)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    if a.warm:
        import time
        t0 = time.monotonic()
        print(f'{warm()} short core-engine runs in {time.monotonic() - t0:.1f} s: every kernel '
              f'compiled into the cache')
        return 0
    cases = [c for c in CASES if not a.only or c.name in a.only]
    messages = values = bad = 0
    with tempfile.TemporaryDirectory(prefix='vswt-engine-check-') as tmp:
        base = a.out or tmp
        for case in cases:
            results = check_case(case, os.path.join(base, case.name), a.horizon, a.modes)
            for mode, r in results.items():
                messages += r['messages']
                values += r['values']
                bad += bool(r['mismatches'])
                print(f'{case.name:32s} {mode:11s} {r["messages"]:7d} messages '
                      f'{r["values"]:8d} values  {"EQUAL" if not r["mismatches"] else "DIFFER"}'
                      f'  graph: {r["status"]}  core: {r["core_status"]}', flush=True)
                for line in r['mismatches'][:5]:
                    print(f'    {line}', flush=True)
    print(f'{len(cases)} cases, {messages} messages and {values} values compared, '
          f'{bad} comparisons differ')
    return 1 if bad else 0


if __name__ == '__main__':
    raise SystemExit(main())

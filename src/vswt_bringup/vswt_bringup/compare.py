"""``vswt compare``: Table 2 of the paper, reproduced through the distributed node graph.

Every controller of a region (Region II: SWTC, QFT, SMC, QSMC; Region III: PI, QFT, SMC,
QSMC) is run on the paper's scenario (``config/scenarios/region{2,3}.yaml``) with and
without uncertainty, once with each parameter variant:

* ``literal``: the paper's printed values (``config/variants/literal/<node>.yaml``);
* ``corrected``: the smallest documented changes that make the law work as the paper
  intends (``config/variants/corrected/<node>.yaml``, every key commented).

Beside them, NREL's ROSCO (``vswt-rosco``, tuned by ``vswt rosco-tune``) runs once per
region and uncertainty case: it controls torque and pitch together and has no variants.

A variant file of a node is ``<node>.yaml``, plus ``<node>_region<r>.yaml`` when that
exists; the files of the controller and of the observers it needs are passed to the run
after the scenario (later files win). Runs go through :func:`launch.run_scenario`, each in
its own process graph, ROS domain and run directory, ``--jobs`` at a time. Every number
is computed afterwards from the run's bag (:mod:`vswt_bringup.analysis`):

* Table 2: RMS of omega_r - omega_ref over the whole run, three rows per case (the
  paper's, ours literal, ours corrected);
* a second table: RMS after the start-up transient (t > ``--transient``), the largest
  error there, the RMS against min(reference, rated speed) (the paper's Region II
  reference exceeds the rated speed, where ROSCO holds it), the largest rotor speed and
  electrical power, the time above rated power and at the actuator limits, and for
  Region III the RMS over the samples whose wind lets the rated torque be held at the
  rated speed within the pitch range (and over the others);
* a loads table (:mod:`vswt_bringup.loads`): DELs, pitch travel, torque rate, energy;
* ``--convergence``: every case again at half the control period, and the relative change
  of each RMS.

Outputs in ``--out``: ``runs/<case>/`` (bag, logs, summary of each run), ``compare.json``,
``compare.md`` and PNG plots equivalent to the paper's Figs 15-22 under ``plots/``.
Controllers whose node is not installed are listed as not available. ``--set NAME`` runs
a scenario set instead (:mod:`vswt_bringup.compare_set`).
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import signal
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor
from concurrent.futures import wait as futures_wait
from dataclasses import dataclass, field

import numpy as np

from vswt_common.config import ConfigError, load_params_file
from vswt_plant.model import holdable_wind_range

from . import children

#: Controllers of each region, in the column order of the paper's Table 2.
PAPER_CONTROLLERS = {2: ('swtc', 'qft', 'smc', 'qsmc'), 3: ('pi', 'qft', 'smc', 'qsmc')}
#: Beyond the paper: NREL's ROSCO (torque and pitch together, one run per wind case, tuned
#: by ``vswt rosco-tune``; it has no literal/corrected variants).
REFERENCE_CONTROLLERS = ('rosco',)
REFERENCE_VARIANT = 'tuned'
#: Columns of each region: the paper's controllers, then ROSCO.
REGION_CONTROLLERS = {r: c + REFERENCE_CONTROLLERS for r, c in PAPER_CONTROLLERS.items()}

#: The user's own controllers of this invocation (``--controller-cmd NAME=CMD``): name ->
#: command line. Each runs through ``vswt run --controller-cmd`` and gets a column.
USER_CONTROLLERS: dict[str, str] = {}


def add_user_controllers(specs) -> None:
    """Register ``NAME=CMD`` controllers, each as a column of every region."""
    for spec in specs or ():
        name, sep, cmd = spec.partition('=')
        name = name.strip()
        if not sep or not name or not cmd.strip() or not name.isidentifier():
            raise ConfigError(f'--controller-cmd {spec!r}: write NAME="CMD ...", e.g. '
                              f'mine="python examples/swtc_controller.py"')
        USER_CONTROLLERS[name] = cmd
        for region, names in REGION_CONTROLLERS.items():
            if name not in names:
                REGION_CONTROLLERS[region] = names + (name,)

#: The paper's Table 2 [rad/s]: (region, uncertainty) -> controller -> RMS.
PAPER_TABLE2 = {
    (2, True): {'swtc': 0.3904, 'qft': 0.0959, 'smc': 0.0120, 'qsmc': 0.0113},
    (2, False): {'swtc': 0.3735, 'qft': 0.0245, 'smc': 0.0115, 'qsmc': 0.0101},
    (3, True): {'pi': 0.2797, 'qft': 0.2146, 'smc': 0.1470, 'qsmc': 0.0298},
    (3, False): {'pi': 0.2618, 'qft': 0.1294, 'smc': 0.1427, 'qsmc': 0.0259},
}

VARIANTS = ('literal', 'corrected')
REGION_TITLE = {2: 'Torque control (Region II)', 3: 'Pitch control (Region III)'}


def paper_rms(region: int, uncertainty: bool, controller: str):
    """Return the paper's Table 2 value, or None for a controller the paper does not run."""
    return PAPER_TABLE2[(region, uncertainty)].get(controller)
CONVERGENCE_TOLERANCE = 0.02
#: Clock exit codes of a step timeout (4) and a discovery timeout (5): retried.
RETRY_EXIT_CODES = (4, 5)
DEFAULT_HORIZON = 100.0


# ----------------------------------------------------------------------------- command line
def _choice_list(text: str, allowed: tuple, what: str) -> list:
    items = [t.strip() for t in text.split(',') if t.strip()]
    bad = [t for t in items if t not in allowed]
    if bad or not items:
        raise ConfigError(f'--{what} {text!r}: unknown {", ".join(bad) or "(empty)"}; '
                          f'choose from {", ".join(allowed)}')
    return items


def register(subparsers) -> None:
    """Add the ``compare`` subcommand."""
    p = subparsers.add_parser(
        'compare', help="the paper's Table 2 with ROSCO beside it, or a scenario set "
                        "(--set turbulent), from the bags",
        description='Run every controller of each region through the distributed graph, '
                    'with the paper\'s printed parameters ("literal") and the documented '
                    'corrections ("corrected"), and ROSCO, and print Table 2, the capped-'
                    'reference errors and the loads from the bags; or, with --set NAME, '
                    'every controller of a scenario set (config/sets/NAME.yaml).')
    p.add_argument('--region', choices=('2', '3', 'both'), default='both')
    p.add_argument('--uncertainty', choices=('on', 'off', 'both'), default='both')
    p.add_argument('--variant', choices=('literal', 'corrected', 'both'), default='both')
    p.add_argument('--controllers', default=None,
                   help='comma-separated subset, e.g. swtc,qft (default: every controller '
                        'of the region)')
    p.add_argument('--controller-cmd', action='append', default=[], metavar='NAME="CMD"',
                   help='also run your own controller node, started by CMD (see vswt run '
                        '--controller-cmd), as column NAME; repeatable')
    p.add_argument('--set', default=None, metavar='NAME',
                   help='run a scenario set instead of Table 2: config/sets/NAME.yaml, e.g. '
                        'turbulent (every controller x mean speed x seed, tracking and loads)')
    p.add_argument('--horizon', type=float, default=None,
                   help='simulated seconds per run (default 100, the paper does not say; '
                        'with --set: the set\'s)')
    p.add_argument('--period', type=float, default=None,
                   help='control period [s] (default: the scenario\'s, 0.01)')
    p.add_argument('--convergence', action='store_true',
                   help='also run every case at half the period and report the RMS change')
    p.add_argument('--jobs', type=int, default=2, help='runs in parallel (default 2)')
    p.add_argument('--transient', type=float, default=10.0,
                   help='start-up transient excluded from the second table [s] (default 10)')
    p.add_argument('--step-timeout', type=float, default=120.0,
                   help='wall seconds a node may take for one step before a run is aborted '
                        '(default 120: a batch of parallel runs on a loaded machine)')
    p.add_argument('--retries', type=int, default=1,
                   help='runs stopped by a step or discovery timeout are run again up to '
                        'this many times (default 1)')
    p.add_argument('--params', action='append', default=[], metavar='FILE',
                   help='extra parameter file for every run, after the variant files '
                        '(repeatable)')
    p.add_argument('--out', default=None,
                   help='directory to create (default: runs/compare-<time>)')
    p.add_argument('--composed', action='store_true',
                   help='each run\'s nodes in one process (same bags, less wall time)')
    p.add_argument('--no-plots', action='store_true', help='skip the PNG figures')
    p.set_defaults(func=_cmd_compare)


# ----------------------------------------------------------------------------- the runs
@dataclass
class Case:
    """One run of the comparison."""

    region: int
    uncertainty: bool
    variant: str
    controller: str
    period: float
    half: bool = False                    # the convergence twin at period / 2
    files: list = field(default_factory=list)
    out: str = ''
    status: str = 'not run'
    exit_code: int | None = None
    reason: str = ''
    metrics: dict = field(default_factory=dict)
    wall_time_s: float = 0.0
    series: dict | None = None
    attempts: list = field(default_factory=list)    # statuses of timed-out attempts
    mean_speed: float | None = None       # turbulent set: V_hub of the turbulence [m/s]
    seed: int | None = None               # turbulent set: seed of the turbulence

    @property
    def key(self) -> str:
        """Name of the case, unique within a comparison (its run directory)."""
        unc = 'with' if self.uncertainty else 'without'
        if self.mean_speed is not None:
            return f'v{self.mean_speed:g}_seed{self.seed}_{self.controller}'
        return (f'region{self.region}_{unc}_uncertainty_{self.variant}_{self.controller}'
                + ('_half_period' if self.half else ''))

    def label(self) -> str:
        """Return the case as a fixed-width label (progress lines and notes)."""
        if self.mean_speed is not None:
            return (f'{self.mean_speed:g} m/s seed {self.seed} region {self.region} '
                    f'{self.controller:<5}')
        return (f'region {self.region} {self.controller:<5} uncertainty '
                f'{"on " if self.uncertainty else "off"} {self.variant:<9}'
                + (f' period {self.period:g} s' if self.half else ''))


def controller_availability(name: str) -> tuple[bool, str]:
    """Whether controller node ``name`` can run here, and if not, why (one line)."""
    from vswt_common import schemas

    from . import launch
    if name in USER_CONTROLLERS:
        return True, ''
    if name not in schemas.CONTROLLERS:
        return False, (f'no parameter schema declares node {name!r} '
                       f'(vswt_common.schemas_*)')
    target = launch.NODE_CLASSES.get(name)
    if target is None:
        return False, f'the launcher has no node class for {name!r}'
    module = target.partition(':')[0]
    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        return False, f'module {module} is not installed'
    try:
        launch._program(name)
    except ConfigError:
        return False, f'console script vswt-{name} is not installed'
    return True, ''


def variant_files(variant: str, nodes, region: int) -> list[str]:
    """Return the parameter files of a variant for the given nodes (those that exist)."""
    from .launch import find_config
    files = []
    for node in nodes:
        for name in (f'{node}.yaml', f'{node}_region{region}.yaml'):
            try:
                files.append(find_config(os.path.join('variants', variant, name)))
            except ConfigError:
                pass
    return files


def scenario_period(scenario: str) -> float:
    """Return the scenario's control period (its ``/**`` section, else the schema default)."""
    from vswt_common import schemas
    params = load_params_file(scenario)
    for section in ('/**', '**'):
        if 'control_period' in params.sections.get(section, {}):
            return float(params.sections[section]['control_period'])
    return next(p.default for p in schemas.COMMON if p.name == 'control_period')


def _fault_reason(run_dir: str) -> str:
    """Return the plant's (or any node's) last error line of a stopped run."""
    logs = os.path.join(run_dir, 'logs')
    best = ''
    if not os.path.isdir(logs):
        return best
    for name in sorted(os.listdir(logs)):
        try:
            with open(os.path.join(logs, name), encoding='utf-8', errors='replace') as f:
                lines = [ln.strip() for ln in f if 'ERROR' in ln or 'fault' in ln.lower()]
        except OSError:
            continue
        if lines:
            text = lines[-1]
            text = text.split(']: ', 1)[-1] if ']: ' in text else text
            if name.startswith('plant') or not best:
                best = text
    return best


def _execute(case: Case, scenario: str, horizon: float, extra_files: list,
             turbine, transient: float, progress, step_timeout: float = 120.0,
             retries: int = 1, composed: bool = False) -> Case:
    """Run one case through the graph, then decode its bag and compute its metrics."""
    from .launch import RunOptions, run_scenario
    t0 = time.monotonic()
    overrides = {'/**': {'uncertainty': case.uncertainty, 'control_period': case.period},
                 'clock': {'step_timeout': step_timeout,
                           'discovery_timeout': max(60.0, step_timeout)}}
    if case.mean_speed is not None:
        overrides['/**']['region'] = case.region
        overrides['wind'] = {'turbulence.mean_speed': case.mean_speed,
                             'turbulence.seed': case.seed}
    try:
        for attempt in range(retries + 1):
            if composed:
                result = _run_composed(case, scenario, horizon, overrides,
                                       list(case.files) + list(extra_files))
            else:
                user = USER_CONTROLLERS.get(case.controller)
                result = run_scenario(RunOptions(
                    scenario=scenario, controller=None if user else case.controller,
                    controller_cmd=user, controller_label=case.controller if user else None,
                    out=case.out,
                    horizon=horizon, progress=False, extra_params=overrides,
                    extra_files=list(case.files) + list(extra_files)))
            if result.exit_code not in RETRY_EXIT_CODES or attempt == retries \
                    or children.stop_requested():
                break
            # a step or discovery timeout says nothing about the law (runs are
            # deterministic): keep the directory for inspection and run the case again
            os.rename(case.out, f'{case.out}.timeout{attempt + 1}')
            case.attempts.append(result.summary.get('status', ''))
        case.exit_code = result.exit_code
        case.status = 'completed' if result.exit_code == 0 else (
            'stopped' if result.exit_code == 3 else
            'interrupted' if result.exit_code in _STOP_CODES else 'failed')
        if result.exit_code != 0:
            case.reason = _fault_reason(case.out) or result.summary.get('status', '')
    except ConfigError as exc:
        case.status, case.exit_code, case.reason = 'failed', 2, str(exc)
    except Exception as exc:   # one broken run must not lose the others
        case.status, case.exit_code, case.reason = 'failed', 1, f'{type(exc).__name__}: {exc}'
    bag_dir = os.path.join(case.out, 'bag')
    if os.path.isdir(bag_dir):                      # every number from the bag
        from .analysis import load_series
        try:
            case.series = load_series(bag_dir)
            case.metrics = case_metrics(case.series, turbine, case.region, transient)
            simulated = case.metrics.get('horizon_s', 0.0)
            if case.status == 'completed' and simulated < horizon - 0.5 * case.period:
                case.status = 'failed'       # e.g. interrupted: the bag ends early
                case.reason = (f'the bag ends at {simulated:g} s of the {horizon:g} s '
                               f'horizon')
        except Exception as exc:  # an unreadable bag leaves the case without numbers
            case.reason = (case.reason + '; ' if case.reason else '') + \
                f'bag not analysed: {exc}'
            case.series = None
    case.wall_time_s = time.monotonic() - t0
    progress(case)
    return case


def _run_composed(case: Case, scenario: str, horizon: float, overrides: dict, files: list):
    """One composed run (all nodes in one process) as a child ``vswt run --composed``.

    rclpy allows one composed graph per process at a time, so parallel composed runs each
    get their own process; the overrides go to a parameter file beside the run directory.
    """
    import subprocess

    import yaml

    from .launch import RunResult
    params = f'{case.out}.params.yaml'
    with open(params, 'w', encoding='utf-8') as f:
        yaml.safe_dump({section: {'ros__parameters': values}
                        for section, values in overrides.items()}, f)
    vswt = os.path.join(os.path.dirname(sys.executable), 'vswt')
    user = USER_CONTROLLERS.get(case.controller)
    who = ['--controller-cmd', user, '--controller-name', case.controller] if user else \
        ['--controller', case.controller]
    cmd = [vswt, 'run', '--composed', '--scenario', scenario, *who,
           '--out', case.out, '--horizon', repr(horizon), '--no-progress', '--json']
    for path in list(files) + [params]:
        cmd += ['--params', path]
    proc = children.popen(cmd, death_signal=signal.SIGTERM,    # it closes its own bag
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          stdin=subprocess.DEVNULL)
    stdout, stderr = children.communicate_until_stopped(proc)
    os.makedirs(case.out, exist_ok=True)
    with open(os.path.join(case.out, 'composed.log'), 'w', encoding='utf-8') as f:
        f.write(stderr)
    text = stdout
    start = text.find('{\n')
    try:
        summary = json.loads(text[start:]) if start >= 0 else {}
    except json.JSONDecodeError:
        summary = {}
    if not summary:
        last = (stderr.strip().splitlines() or [''])[-1]
        summary = {'status': f'vswt run exited {proc.returncode}: {last}'}
    return RunResult(proc.returncode, summary)


# ----------------------------------------------------------------------------- analysis
def case_metrics(series, turbine, region: int, transient: float) -> dict:
    """Table 2, second-table and load figures of one run, from its decoded bag.

    Besides :func:`analysis.tracking_metrics`: the RMS against min(reference, rated speed)
    (in Region II the paper's reference lambda_opt v / R exceeds the rated speed above
    8.4 m/s, where ROSCO, like any real turbine, holds the rated speed), the Region III
    holdable-wind split, and :func:`loads.load_metrics` over the whole run
    (``loads``) and after the transient (``loads_after_transient``).
    """
    from vswt_common import topics
    from vswt_common.reference import optimal_rotor_speed

    from .analysis import rms, tracking_metrics
    from .loads import load_metrics
    m = tracking_metrics(series, turbine, region, transient)
    wind = series[topics.WIND]
    meas = series[topics.ROTOR_SPEED]
    n = min(len(wind.time), len(meas.time))
    if n:
        v = wind['wind_speed'][:n]
        late = meas.time[:n] > transient
        capped = np.minimum(optimal_rotor_speed(v, turbine), turbine.rated_rotor_speed) \
            if region == 2 else np.full(n, turbine.rated_rotor_speed)
        err = meas['rotor_speed'][:n] - capped
        m.update(rms_error_capped_reference=rms(err),
                 rms_error_capped_reference_after_transient=rms(err[late]),
                 max_rotor_speed=float(np.max(meas['rotor_speed'][:n])))
    truth = series[topics.PLANT_STATE]
    if len(truth.time) > 1:
        power = truth['electrical_power']
        step = float(np.median(np.diff(truth.time)))
        m.update(max_electrical_power=float(np.max(power)),
                 time_above_rated_power_s=float(np.count_nonzero(
                     power > turbine.nominal_power) * step))
    if region == 3 and n:
        lo, hi = holdable_wind_range(turbine)
        err = meas['rotor_speed'][:n] - turbine.rated_rotor_speed
        ok = (v >= lo) & (v <= hi)
        period = float(np.median(np.diff(meas.time[:n]))) if n > 1 else 0.0
        m.update(holdable_wind_range_mps=[lo, hi], rms_where_holdable=rms(err[ok]),
                 rms_where_not_holdable=rms(err[~ok]),
                 time_not_holdable_s=float(np.count_nonzero(~ok) * period))
    m['loads'] = load_metrics(series, turbine)
    m['loads_after_transient'] = load_metrics(series, turbine, after=transient)
    return m


def _nan_to_none(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _nan_to_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_nan_to_none(v) for v in value]
    return value


# ----------------------------------------------------------------------------- tables
def _cell(case: Case | None, key: str = 'rms_tracking_error', digits: int = 4) -> str:
    if case is None:
        return '-'
    if case.status == 'not available':
        return 'n/a'
    value = case.metrics.get(key)
    if case.status == 'stopped' and case.metrics:
        return f'stop@{case.metrics.get("horizon_s", 0.0):.0f}s'
    if case.status != 'completed':
        return 'FAILED'
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return 'nan'
    return f'{value:.{digits}f}'


def table2_rows(cases: list[Case], regions, uncertainties, variants) -> list[tuple]:
    """(block title, row label, [cells per region per controller]) rows of Table 2."""
    index = {(c.region, c.uncertainty, c.variant, c.controller): c
             for c in cases if not c.half}
    rows = []
    for unc in uncertainties:
        block = 'With uncertainty' if unc else 'Without uncertainty'
        paper = []
        for r in regions:
            paper += [f'{paper_rms(r, unc, c):.4f}' if paper_rms(r, unc, c) is not None
                      else '-' for c in REGION_CONTROLLERS[r]]
        rows.append((block, 'paper', paper))
        for variant in variants:
            cells = []
            for r in regions:
                cells += [_cell(index.get((r, unc, REFERENCE_VARIANT if c in
                                           REFERENCE_CONTROLLERS else variant, c)))
                          for c in REGION_CONTROLLERS[r]]
            rows.append((block, f'ours, {variant}', cells))
    return rows


def format_table2(cases, regions, uncertainties, variants, horizon, period) -> str:
    """Return the Table 2 layout of the rotor speed tracking errors as text."""
    width, label = 9, 28
    head1 = ' ' * label
    head2 = f'{"Rotor speed tracking error":<{label}}'
    for r in regions:
        names = REGION_CONTROLLERS[r]
        span = width * len(names) + 1
        head1 += '|' + f'{REGION_TITLE[r]:^{span}}'
        head2 += '|' + ''.join(f'{n.upper():>{width}}' for n in names) + ' '
    lines = [f'Table 2. RMS of omega_r - omega_ref [rad/s] over the whole run '
             f'(horizon {horizon:g} s, control period {period:g} s)', head1.rstrip(),
             head2.rstrip()]
    last_block = None
    for block, row, cells in table2_rows(cases, regions, uncertainties, variants):
        if block != last_block:
            lines.append(block)
            last_block = block
        text = f'  {row:<{label - 2}}'
        i = 0
        for r in regions:
            k = len(REGION_CONTROLLERS[r])
            text += '|' + ''.join(f'{c:>{width}}' for c in cells[i:i + k]) + ' '
            i += k
        lines.append(text.rstrip())
    return '\n'.join(lines)


def details_rows(cases: list[Case], transient: float) -> tuple[list[str], list[list[str]]]:
    """Return the header and rows of the per-case details table."""
    head = ['region', 'controller', 'uncertainty', 'variant', 'status', 'simulated s',
            'RMS whole', f'RMS t>{transient:g}s', f'max abs e t>{transient:g}s',
            'RMS vs min(ref,rated)', f'same t>{transient:g}s', 'max omega_r', 'max P_e MW',
            'P_e > rated s',
            'torque limit s', 'pitch max s', 'pitch min s', 'RMS holdable wind',
            'RMS not holdable', 'not holdable s']
    rows = []
    for c in cases:
        if c.half or c.status == 'not available':
            continue
        m = c.metrics

        def f(key, digits=4):
            v = m.get(key)
            if v is None or (isinstance(v, float) and not math.isfinite(v)):
                return '-'
            return f'{v:.{digits}f}'

        def mw(v):
            return '-' if v is None or not math.isfinite(v) else f'{v / 1e6:.2f}'
        rows.append([str(c.region), c.controller, 'on' if c.uncertainty else 'off', c.variant,
                     c.status, f('horizon_s', 2), f('rms_tracking_error'),
                     f('rms_tracking_error_after_transient'),
                     f('max_abs_tracking_error_after_transient'),
                     f('rms_error_capped_reference'),
                     f('rms_error_capped_reference_after_transient'), f('max_rotor_speed'),
                     mw(m.get('max_electrical_power')), f('time_above_rated_power_s', 1),
                     f('time_at_torque_limit_s', 2), f('time_at_max_pitch_s', 2),
                     f('time_at_min_pitch_s', 2), f('rms_where_holdable'),
                     f('rms_where_not_holdable'), f('time_not_holdable_s', 2)])
    return head, rows


def _load_cell(metrics: dict, key: str, digits: int) -> str:
    v = (metrics or {}).get(key)
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return '-'
    return f'{v:,.{digits}f}' if abs(v) >= 1e4 else f'{v:.{digits}f}'


def loads_rows(cases: list[Case], transient: float) -> tuple[list[str], list[list[str]]]:
    """Load and actuator figures of every run (whole run, and DELs after the transient)."""
    from .loads import LOAD_COLUMNS
    head = ['region', 'controller', 'uncertainty', 'variant'] + [h for _, h, _ in LOAD_COLUMNS]
    head += [f'tower DEL t>{transient:g}s', f'shaft DEL t>{transient:g}s']
    rows = []
    for c in cases:
        if c.half or c.status == 'not available' or not c.metrics:
            continue
        whole = c.metrics.get('loads', {})
        late = c.metrics.get('loads_after_transient', {})
        rows.append([str(c.region), c.controller, 'on' if c.uncertainty else 'off', c.variant]
                    + [_load_cell(whole, k, d) for k, _, d in LOAD_COLUMNS]
                    + [_load_cell(late, 'tower_base_del_Nm', 0),
                       _load_cell(late, 'shaft_del_Nm', 0)])
    return head, rows


def convergence_rows(cases: list[Case]) -> tuple[list[str], list[list[str]]]:
    """Return the header and rows of the half-period convergence table."""
    full = {(c.region, c.uncertainty, c.variant, c.controller): c for c in cases if not c.half}
    head = ['region', 'controller', 'uncertainty', 'variant', 'period s', 'RMS', 'RMS at T/2',
            'change %', 'RMS t>10s', 'at T/2', 'change %', '< 2 %']
    rows = []
    for h in cases:
        if not h.half:
            continue
        c = full.get((h.region, h.uncertainty, h.variant, h.controller))
        if c is None:
            continue
        cells = [str(c.region), c.controller, 'on' if c.uncertainty else 'off', c.variant,
                 f'{c.period:g}']
        ok = c.status == 'completed' and h.status == 'completed'
        verdicts = []
        for key in ('rms_tracking_error', 'rms_tracking_error_after_transient'):
            a, b = c.metrics.get(key), h.metrics.get(key)
            if ok and a is not None and b is not None and math.isfinite(a) and math.isfinite(b) \
                    and a > 0:
                change = abs(b - a) / a
                verdicts.append(change < CONVERGENCE_TOLERANCE)
                cells += [f'{a:.4f}', f'{b:.4f}', f'{100 * change:.2f}']
            else:
                verdicts.append(False)
                cells += [_cell(c, key), _cell(h, key), '-']
        cells.append('yes' if all(verdicts) else 'NO')
        rows.append(cells)
    return head, rows


def _text_table(head, rows) -> str:
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h)
              for i, h in enumerate(head)]
    out = ['  '.join(h.ljust(w) for h, w in zip(head, widths))]
    out += ['  '.join(c.ljust(w) for c, w in zip(r, widths)) for r in rows]
    return '\n'.join(out)


def _md_table(head, rows) -> str:
    out = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    out += ['| ' + ' | '.join(r) + ' |' for r in rows]
    return '\n'.join(out)


def table2_markdown(cases, regions, uncertainties, variants) -> str:
    """Return the Table 2 layout of the rotor speed tracking errors as Markdown."""
    head = ['Rotor speed tracking error', '']
    for r in regions:
        head += [f'{c.upper()} (R{"II" if r == 2 else "III"})' for c in REGION_CONTROLLERS[r]]
    rows = [[block, label] + cells
            for block, label, cells in table2_rows(cases, regions, uncertainties, variants)]
    return _md_table(head, rows)


# ----------------------------------------------------------------------------- plots
_COLORS = {'swtc': 'tab:blue', 'pi': 'tab:brown', 'qft': 'tab:orange', 'smc': 'tab:green',
           'qsmc': 'tab:red', 'rosco': 'tab:purple'}


def make_plots(cases: list[Case], plot_dir: str, turbine) -> list[str]:
    """Figs 15-22 equivalents for every (uncertainty, variant) case; returns the files."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from vswt_common import topics
    from vswt_common.reference import optimal_rotor_speed

    written = []
    groups: dict = {}
    done = [c for c in cases if not c.half and c.series is not None]
    for c in done:
        if c.controller not in REFERENCE_CONTROLLERS:
            groups.setdefault((c.uncertainty, c.variant), {})[(c.region, c.controller)] = c
    for c in done:            # ROSCO's one run per case is drawn with every variant
        if c.controller in REFERENCE_CONTROLLERS:
            keys = [k for k in groups if k[0] == c.uncertainty] or [(c.uncertainty, c.variant)]
            for key in keys:
                groups.setdefault(key, {})[(c.region, c.controller)] = c
    for (unc, variant), runs in sorted(groups.items()):
        sub = os.path.join(plot_dir, f'{"with" if unc else "without"}_uncertainty_{variant}')
        os.makedirs(sub, exist_ok=True)
        tag = f'{"with" if unc else "without"} uncertainty, {variant}'

        def series(c, topic, name):
            s = c.series[topic]
            return s.time, s[name]

        def save(fig, name):
            path = os.path.join(sub, name)
            fig.tight_layout()
            fig.savefig(path, dpi=110)
            plt.close(fig)
            written.append(path)

        def region_runs(region):
            return [(ctrl, runs[(region, ctrl)]) for ctrl in REGION_CONTROLLERS[region]
                    if (region, ctrl) in runs]

        def note_missing(ax, region):
            missing = [c.upper() for c in REGION_CONTROLLERS[region]
                       if (region, c) not in runs]
            if missing:
                ax.text(0.01, 0.02, 'not run / not available: ' + ', '.join(missing),
                        transform=ax.transAxes, fontsize=8, color='gray')

        for region, fig_no, name in ((2, 15, 'fig15_rotor_speed_region2.png'),
                                     (3, 16, 'fig16_rotor_speed_region3.png')):
            rr = region_runs(region)
            if not rr:
                continue
            fig, ax = plt.subplots(figsize=(8, 4.5))
            t, v = series(rr[0][1], topics.WIND, 'wind_speed')
            ref = optimal_rotor_speed(v, turbine) if region == 2 else \
                np.full_like(t, turbine.rated_rotor_speed)
            ax.plot(t, ref, 'k--', lw=1.2, label='omega_opt' if region == 2 else 'omega_rated')
            for ctrl, c in rr:
                tt, w = series(c, topics.ROTOR_SPEED, 'rotor_speed')
                ax.plot(tt, w, color=_COLORS.get(ctrl), lw=1.0, label=ctrl.upper())
            ax.set(xlabel='t [s]', ylabel='omega_r [rad/s]',
                   title=f'Fig. {fig_no}: rotor speed tracking, '
                         f'Region {"II" if region == 2 else "III"} ({tag})')
            note_missing(ax, region)
            ax.legend(loc='upper right', fontsize=8)
            ax.grid(alpha=0.3)
            save(fig, name)

        rr = region_runs(2)
        if rr:
            fig, ax = plt.subplots(figsize=(8, 4.5))
            for ctrl, c in rr:
                tt, u = series(c, topics.COMMAND, 'generator_torque_ref')
                ax.plot(tt, u / 1e3, color=_COLORS.get(ctrl), lw=0.8, label=ctrl.upper())
            for s in (-1, 1):
                ax.axhline(s * turbine.max_generator_torque / 1e3, color='k', ls=':', lw=0.8)
            ax.set(xlabel='t [s]', ylabel='T_g,ref [kN m]',
                   title=f'Fig. 17: torque control effort u2 = T_g,ref, Region II ({tag})')
            note_missing(ax, 2)
            ax.legend(loc='upper right', fontsize=8)
            ax.grid(alpha=0.3)
            save(fig, 'fig17_torque_effort_region2.png')
        rr = region_runs(3)
        if rr:
            fig, ax = plt.subplots(figsize=(8, 4.5))
            for ctrl, c in rr:
                tt, u = series(c, topics.COMMAND, 'pitch_ref_deg')
                ax.plot(tt, u, color=_COLORS.get(ctrl), lw=0.8, label=ctrl.upper())
            for lim in (turbine.min_pitch_deg, turbine.max_pitch_deg):
                ax.axhline(lim, color='k', ls=':', lw=0.8)
            ax.set(xlabel='t [s]', ylabel='theta_ref [deg]',
                   title=f'Fig. 18: pitch control effort u1 = theta_ref, Region III ({tag})')
            note_missing(ax, 3)
            ax.legend(loc='upper right', fontsize=8)
            ax.grid(alpha=0.3)
            save(fig, 'fig18_pitch_effort_region3.png')

        for fig_no, name, pairs in (
                (19, 'fig19_power_vs_wind_qsmc.png', ((2, 'qsmc'), (3, 'qsmc'))),
                (20, 'fig20_power_vs_wind_swtc_pi.png', ((2, 'swtc'), (3, 'pi')))):
            fig, ax = plt.subplots(figsize=(8, 4.5))
            drawn = []
            for region, ctrl in pairs:
                c = runs.get((region, ctrl))
                if c is None:
                    continue
                s = c.series[topics.PLANT_STATE]
                ax.plot(s['wind_speed'], s['electrical_power'] / 1e6, '.', ms=1.5,
                        label=f'{ctrl.upper()} (Region {"II" if region == 2 else "III"})')
                drawn.append(ctrl)
            ax.axhline(turbine.nominal_power / 1e6, color='k', ls=':', lw=0.8,
                       label='P_e,nom')
            if not drawn:
                ax.text(0.5, 0.5, f'{"QSMC" if fig_no == 19 else "SWTC and PI"}: '
                        f'not run or not available', ha='center', transform=ax.transAxes)
            ax.set(xlabel='v_w [m/s]', ylabel='P_e [MW]',
                   title=f'Fig. {fig_no}: power output vs wind speed ({tag})')
            ax.legend(loc='upper left', fontsize=8, markerscale=6)
            ax.grid(alpha=0.3)
            save(fig, name)

        for region, fig_no, name in ((2, 21, 'fig21_tracking_error_region2.png'),
                                     (3, 22, 'fig22_tracking_error_region3.png')):
            rr = region_runs(region)
            if not rr:
                continue
            fig, ax = plt.subplots(figsize=(8, 4.5))
            for ctrl, c in rr:
                tt, w = series(c, topics.ROTOR_SPEED, 'rotor_speed')
                t2, v = series(c, topics.WIND, 'wind_speed')
                n = min(len(tt), len(t2))
                ref = optimal_rotor_speed(v[:n], turbine) if region == 2 else \
                    turbine.rated_rotor_speed
                ax.plot(tt[:n], w[:n] - ref, color=_COLORS.get(ctrl), lw=0.9, label=ctrl.upper())
            ax.axhline(0.0, color='k', lw=0.6)
            ax.set(xlabel='t [s]', ylabel='omega_r - omega_ref [rad/s]',
                   title=f'Fig. {fig_no}: rotor speed tracking error, Region '
                         f'{"II" if region == 2 else "III"} ({tag})')
            note_missing(ax, region)
            ax.legend(loc='upper right', fontsize=8)
            ax.grid(alpha=0.3)
            save(fig, name)
    return written


# ----------------------------------------------------------------------------- driver
def plan_cases(regions, uncertainties, variants, controllers, period, convergence):
    """Every case to run, and the unavailable controllers with their reasons."""
    from vswt_common.schemas_controllers import REQUIRED_OBSERVERS
    unavailable: dict[str, str] = {}
    cases = []
    for region in regions:
        for ctrl in REGION_CONTROLLERS[region]:
            if controllers is not None and ctrl not in controllers:
                continue
            if ctrl not in unavailable:
                ok, why = controller_availability(ctrl)
                if not ok:
                    unavailable[ctrl] = why
            for unc in uncertainties:
                for variant in ([REFERENCE_VARIANT] if ctrl in REFERENCE_CONTROLLERS
                                else variants):
                    for half in ((False, True) if convergence else (False,)):
                        c = Case(region, unc, variant, ctrl,
                                 period / 2.0 if half else period, half=half)
                        if ctrl in unavailable:
                            c.status, c.reason = 'not available', unavailable[ctrl]
                        else:
                            nodes = [ctrl] + list(REQUIRED_OBSERVERS.get(ctrl, ()))
                            c.files = variant_files(variant, nodes, region)
                        cases.append(c)
    return cases, unavailable


def run_cases(todo: list, jobs: int, run_one, describe, before_print=None) -> float:
    """Run ``run_one(case, progress)`` for every case, ``jobs`` at a time.

    Prints one progress line per finished case (``describe(case)`` adds its figures); returns the
    wall time [s]. ``before_print(case)`` runs first, outside the print lock.

    A stop signal (SIGINT, SIGTERM, SIGHUP) starts no further case: the runs in flight
    stop within their step timeout (each stops its processes and closes its bag), and
    every case that did not finish is marked ``interrupted``, never counted as done.
    """
    lock = threading.Lock()
    done = [0]

    def progress(case):
        if before_print is not None:
            before_print(case)
        with lock:
            done[0] += 1
            why = f': {case.reason}' if case.reason else ''
            print(f'  [{done[0]}/{len(todo)}] {case.label()} {case.status} in '
                  f'{case.wall_time_s:.1f} s{describe(case)}{why}', flush=True)

    def guarded(case):
        if children.stop_requested():
            return case                 # never started: marked below
        return run_one(case, progress)

    t0 = time.monotonic()
    pool = ThreadPoolExecutor(max_workers=jobs)
    with children.supervising():
        try:
            futures = {pool.submit(guarded, c): c for c in todo}
            pending = set(futures)
            while pending and not children.stop_requested():
                finished, pending = futures_wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                for fut in finished:
                    fut.result()
            if children.stop_requested():
                print(f'vswt compare: stopped by {children.signal_name(children.stop_signal())}'
                      f': no further run starts; stopping the runs in flight', flush=True)
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
    if children.stop_requested():
        for c in todo:
            if c.status in ('not run',) or c.exit_code in _STOP_CODES:
                c.status = 'interrupted'
                c.reason = f'stopped by {children.signal_name(children.stop_signal())}'
    return time.monotonic() - t0


#: Exit codes of a run stopped by SIGINT, SIGTERM or SIGHUP (128 + signal number).
_STOP_CODES = tuple(128 + int(s) for s in children.STOP_SIGNALS)


def extra_params_files(args) -> list[str]:
    """Absolute paths of ``--params`` files, each checked now (not in every run)."""
    extra = []
    for path in args.params:
        load_params_file(path)
        extra.append(os.path.abspath(path))
    return extra


def output_dir(args, name: str) -> str:
    """``--out`` or ``runs/<name>-<time>``; refused when it exists and is not empty."""
    out = args.out or os.path.join('runs', f'{name}-{time.strftime("%Y%m%d-%H%M%S")}')
    if os.path.exists(out) and os.listdir(out):
        raise ConfigError(f'output directory {out} exists and is not empty; choose another '
                          f'--out or remove it')
    from .launch import make_output_dir
    make_output_dir(out)
    return out


def start_cases(cases: list, out: str, unavailable: dict, what: str) -> list:
    """Create ``out/runs`` and give every case its run directory.

    Names the unavailable controllers; returns the cases to run.
    """
    os.makedirs(os.path.join(out, 'runs'), exist_ok=True)
    for c in cases:
        c.out = os.path.join(out, 'runs', c.key)
    for name, why in unavailable.items():
        print(f'vswt compare: {name.upper()} not available ({why}); its {what} show n/a',
              flush=True)
    return [c for c in cases if c.status != 'not available']


def _check_run_options(args) -> None:
    if not args.step_timeout > 0.0:
        raise ConfigError(f'--step-timeout {args.step_timeout:g} must be > 0 [s]')
    if args.retries < 0:
        raise ConfigError(f'--retries {args.retries} must be >= 0')
    if args.jobs < 1:
        raise ConfigError(f'--jobs {args.jobs} must be >= 1')
    if args.period is not None and not 0.0 < args.period <= 1.0:
        raise ConfigError(f'--period {args.period:g} must be in (0, 1] [s]')


def _cmd_compare(args) -> int:
    from vswt_common.turbine import load_turbine_parameters

    from .launch import find_config

    add_user_controllers(getattr(args, 'controller_cmd', ()))
    args.horizon_given = args.horizon is not None
    if args.horizon_given and not args.horizon > 0.0:
        raise ConfigError(f'--horizon {args.horizon:g} must be > 0 [s]')
    if args.set is not None:
        for name, value, default in (('region', args.region, 'both'),
                                     ('uncertainty', args.uncertainty, 'both'),
                                     ('variant', args.variant, 'both')):
            if value != default:
                raise ConfigError(f'--{name} does not apply to --set (the set file names '
                                  f'its regions, uncertainty and variant)')
        if args.convergence:
            raise ConfigError('--convergence does not apply to --set')
        _check_run_options(args)
        from .compare_set import run_set
        return run_set(args)
    if not args.horizon_given:
        args.horizon = DEFAULT_HORIZON
    regions = [2, 3] if args.region == 'both' else [int(args.region)]
    uncertainties = {'on': [True], 'off': [False], 'both': [True, False]}[args.uncertainty]
    variants = list(VARIANTS) if args.variant == 'both' else [args.variant]
    allowed = tuple(dict.fromkeys(c for r in regions for c in REGION_CONTROLLERS[r]))
    controllers = None if args.controllers is None else \
        _choice_list(args.controllers, allowed, 'controllers')
    _check_run_options(args)
    scenarios = {r: find_config(f'scenarios/region{r}.yaml') for r in regions}
    period = args.period if args.period is not None else scenario_period(scenarios[regions[0]])
    if not 0.0 < period <= 1.0:
        raise ConfigError(f'--period {period:g} must be in (0, 1] [s]')
    extra = extra_params_files(args)
    out = output_dir(args, 'compare')
    turbine = load_turbine_parameters(find_config('turbine.yaml'))

    cases, unavailable = plan_cases(regions, uncertainties, variants, controllers, period,
                                    args.convergence)
    todo = start_cases(cases, out, unavailable, 'cells')
    print(f'vswt compare: {len(todo)} runs, {args.jobs} at a time, horizon {args.horizon:g} s, '
          f'control period {period:g} s' + (f' (and {period / 2:g} s)' if args.convergence
                                             else '') + f', output {out}', flush=True)
    def describe(case):
        if not case.metrics:
            return ''
        return (f', {case.metrics["horizon_s"]:g} s simulated, RMS '
                f'{case.metrics["rms_tracking_error"]:.4f} rad/s')

    wall = run_cases(todo, args.jobs, lambda c, progress: _execute(
        c, scenarios[c.region], args.horizon, extra, turbine, args.transient, progress,
        args.step_timeout, args.retries, args.composed), describe)

    text = format_table2(cases, regions, uncertainties, variants, args.horizon, period)
    notes = []
    if any(c.status == 'not available' for c in cases):
        notes.append('n/a: controller not available here: ' + '; '.join(
            f'{k.upper()}: {v}' for k, v in unavailable.items()))
    if any(c.status in ('stopped', 'failed') for c in cases if not c.half):
        notes.append('stop@Ns: a node stopped the run with a fault at N s (e.g. the plant '
                     'on an overspeed); FAILED: the run did not complete (reason below)')
    for c in cases:
        if not c.half and c.status in ('stopped', 'failed'):
            notes.append(f'{c.label()}: {c.status}: {c.reason}')
    if 3 in regions:
        lo, hi = holdable_wind_range(turbine)
        notes.append(f'Region III: the rated torque is reachable at {turbine.rated_rotor_speed:g}'
                     f' rad/s within {turbine.min_pitch_deg:g}-{turbine.max_pitch_deg:g} deg '
                     f'only for winds {lo:.2f}-{hi:.2f} m/s; "holdable" columns below split '
                     f'the error by that range')
    if any(c.controller in REFERENCE_CONTROLLERS for c in cases):
        notes.append('ROSCO: NREL\'s reference controller (not in the paper), tuned for this '
                     'plant by vswt rosco-tune; one run per case, shown in every variant row. '
                     'It holds the rated speed where the paper\'s Region II reference '
                     'lambda_opt v / R exceeds it (v > 8.4 m/s): "RMS vs min(ref,rated)" below '
                     'scores every controller against that capped reference')
    head, rows = details_rows(cases, args.transient)
    lhead, lrows = loads_rows(cases, args.transient)
    conv = convergence_rows(cases) if args.convergence else None

    print()
    print(text)
    for n in notes:
        print('  ' + n)
    print()
    print(f'Per run (t > {args.transient:g} s excludes the start-up transient; times at the '
          f'actuator limits in s):')
    print(_text_table(head, rows))
    print()
    print('Loads and actuators (whole run; docs/loads.md): tower-base fore-aft moment K_t xi H '
          'and shaft torque DELs (m = 4, 1 Hz equivalent cycles), pitch travel, RMS of dT_g/dt, '
          'energy, mean power')
    print(_text_table(lhead, lrows))
    if conv is not None:
        print()
        print(f'Control period convergence: RMS at T = {period:g} s and T/2 = {period / 2:g} s '
              f'(converged if each changes by < {100 * CONVERGENCE_TOLERANCE:g} %)')
        print(_text_table(*conv))

    plots = []
    if not args.no_plots and not children.stop_requested():
        plots = make_plots(cases, os.path.join(out, 'plots'), turbine)
        print(f'\n{len(plots)} plots in {os.path.join(out, "plots")}')

    settings = {'regions': regions, 'uncertainty': uncertainties, 'variants': variants,
                'controllers': controllers, 'horizon_s': args.horizon, 'control_period_s': period,
                'convergence': args.convergence, 'jobs': args.jobs, 'transient_s': args.transient,
                'composed': args.composed,
                'step_timeout_s': args.step_timeout, 'retries': args.retries,
                'extra_params_files': extra, 'wall_time_s': wall,
                'command': 'vswt ' + ' '.join(sys.argv[1:]) if sys.argv else ''}
    report = {
        'settings': settings,
        'paper_table2': {f'region{r}_{"with" if u else "without"}_uncertainty': v
                         for (r, u), v in PAPER_TABLE2.items()},
        'not_available': unavailable,
        'runs': [{'region': c.region, 'controller': c.controller, 'uncertainty': c.uncertainty,
                  'variant': c.variant, 'control_period_s': c.period, 'half_period': c.half,
                  'status': c.status, 'exit_code': c.exit_code, 'reason': c.reason,
                  'run_dir': c.out, 'bag': os.path.join(c.out, 'bag') if c.out else '',
                  'params_files': c.files + extra, 'wall_time_s': c.wall_time_s,
                  'timed_out_attempts': c.attempts,
                  'paper_rms': paper_rms(c.region, c.uncertainty, c.controller),
                  'metrics': c.metrics} for c in cases],
        'plots': plots,
    }
    md = ['# vswt compare', '', f'Horizon {args.horizon:g} s, control period {period:g} s, '
          f'{len(todo)} runs through the {"composed" if args.composed else "distributed"} '
          f'graph; every number from the bags.', '',
          '## Table 2: RMS of omega_r - omega_ref [rad/s], whole run', '',
          table2_markdown(cases, regions, uncertainties, variants), '']
    md += [f'- {n}' for n in notes] + ['', f'## Per run (t > {args.transient:g} s, times at the '
                                          f'actuator limits in s)', '', _md_table(head, rows), '',
                                          '## Loads and actuators (whole run)', '',
                                          _md_table(lhead, lrows), '']
    if conv is not None:
        md += [f'## Control period convergence (T = {period:g} s vs T/2)', '',
               _md_table(*conv), '']
    return write_outputs(out, report, md, plots, wall, todo)


def write_outputs(out: str, report: dict, md: list, plots: list, wall: float,
                  todo: list) -> int:
    """Write ``compare.json`` (NaN as null) and ``compare.md`` (with the plot list) into ``out``.

    Returns the exit code: 1 if a run failed, else 0.
    """
    with open(os.path.join(out, 'compare.json'), 'w', encoding='utf-8') as f:
        json.dump(_nan_to_none(report), f, indent=2)
    if plots:
        md = md + ['## Plots', ''] + [f'- {os.path.relpath(p, out)}' for p in plots] + ['']
    with open(os.path.join(out, 'compare.md'), 'w', encoding='utf-8') as f:
        f.write('\n'.join(md))
    print(f'wrote {os.path.join(out, "compare.json")} and {os.path.join(out, "compare.md")} '
          f'({wall:.0f} s of runs)')
    if children.stop_requested():
        left = sum(c.status == 'interrupted' for c in todo)
        print(f'vswt compare: stopped by {children.signal_name(children.stop_signal())}; '
              f'{left} of {len(todo)} runs interrupted (status "interrupted" in compare.json)',
              file=sys.stderr, flush=True)
        return children.stop_exit_code()
    return 1 if any(c.status == 'failed' for c in todo) else 0

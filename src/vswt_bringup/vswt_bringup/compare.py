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
is computed afterwards from the run's bag (:mod:`vswt_analysis.table2`):

* Table 2: RMS of omega_r - omega_ref over the whole run, three rows per case (the
  paper's, ours literal, ours corrected);
* a second table: RMS after the start-up transient (t > ``--transient``), the largest
  error there, the RMS against min(reference, rated speed) (the paper's Region II
  reference exceeds the rated speed, where ROSCO holds it), the largest rotor speed and
  electrical power, the time above rated power and at the actuator limits, and for
  Region III the RMS over the samples whose wind lets the rated torque be held at the
  rated speed within the pitch range (and over the others);
* a loads table (:mod:`vswt_analysis.loads`): DELs, pitch travel, torque rate, energy;
* ``--convergence``: every case again at half the control period, and the relative change
  of each RMS.

Outputs in ``--out``: ``runs/<case>/`` (bag, logs, summary of each run), ``compare.json``,
``compare.md`` and PNG plots equivalent to the paper's Figs 15-22 under ``plots/``.
Controllers whose node is not installed are listed as not available. A user's controller
gets a column too: ``--controller-cmd NAME=CMD`` (started by the run) or ``--controller
external`` (started by hand; each run waits for it). Several ``--wind-measurement`` values
give one column per (controller, control-side wind). ``--set NAME`` runs a scenario set
instead, a campaign file on the campaign engine (:mod:`vswt_bringup.compare_set`). This
module starts the runs; the command line is :mod:`vswt_bringup.commands.compare`.
"""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor
from concurrent.futures import wait as futures_wait

from vswt_analysis.cases import Case
from vswt_analysis.series import load_series, read_series
from vswt_analysis.table2 import (
    REFERENCE_CONTROLLERS,
    REFERENCE_VARIANT,
    REGION_CONTROLLERS,
    case_metrics,
    nan_to_none,
)
from vswt_common.config import ConfigError, load_params_file
from vswt_common.exit_codes import RETRY_CODES, ExitCode

from . import children
from .progress import EXIT_FROZEN

#: Clock exit codes of a step timeout (4) and a discovery timeout (5), and a run whose
#: process froze (7, :data:`ExitCode.FROZEN`): retried.
RETRY_EXIT_CODES = RETRY_CODES
DEFAULT_HORIZON = 100.0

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


def add_external_controller() -> None:
    """Add the column ``external`` (``--controller external``) to every region.

    Its runs start every node but the controller and wait, within the discovery timeout,
    for a node publishing ``/command`` that the user starts (like ``vswt run --controller
    external``; each run prints its ROS_DOMAIN_ID and parameter files on stderr).
    """
    from vswt_common.schemas import EXTERNAL
    for region, names in REGION_CONTROLLERS.items():
        if EXTERNAL not in names:
            REGION_CONTROLLERS[region] = names + (EXTERNAL,)


# ----------------------------------------------------------------------------- command line


# ----------------------------------------------------------------------------- the runs


def controller_availability(name: str) -> tuple[bool, str]:
    """Whether controller node ``name`` can run here, and if not, why (one line)."""
    from vswt_common import schemas

    from . import launch
    if name in USER_CONTROLLERS or name == schemas.EXTERNAL:
        return True, ''
    if name not in schemas.CONTROLLERS:
        return False, (f'no parameter schema declares node {name!r} '
                       f'(vswt_common.schemas.CONTROLLER_PARAMETERS)')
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
        launch.program(name)
    except ConfigError:
        return False, f'console script vswt-{name} is not installed'
    return True, ''


def variant_files(variant: str, nodes, region: int) -> list[str]:
    """Return the parameter files of a variant for the given nodes (those that exist).

    A full-range law's file is composed from its sub-laws' files
    (:func:`full_range_variant_file`).
    """
    from vswt_controller.full_range import FULL_RANGE_LAWS

    from .launch import find_config
    files = []
    for node in nodes:
        if node in FULL_RANGE_LAWS:
            files.append(full_range_variant_file(variant, node))
            continue
        for name in (f'{node}.yaml', f'{node}_region{region}.yaml'):
            try:
                files.append(find_config(os.path.join('variants', variant, name)))
            except ConfigError:
                pass
    return files


def full_range_variant_file(variant: str, law: str, directory: str | None = None) -> str:
    """Write full-range ``law``'s parameters of ``variant`` as a parameter file; return it.

    The file (``<directory>/<variant>/<law>.yaml``, by default under the temporary
    directory) holds :func:`vswt_controller.full_range.variant_parameters`, written
    atomically, so parallel runs may ask for it at once.
    """
    import tempfile

    import yaml

    from vswt_controller.full_range import variant_parameters
    root = directory or os.path.join(tempfile.gettempdir(), f'vswt-variants-{os.getuid()}')
    folder = os.path.join(root, variant)
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, f'{law}.yaml')
    text = yaml.safe_dump({law: {'ros__parameters': variant_parameters(law, variant)}},
                          sort_keys=True)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f'.{law}-', suffix='.yaml')
    with os.fdopen(fd, 'w', encoding='utf-8') as f:
        f.write(text)
    os.replace(tmp, path)
    return path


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


def execute(case: Case, scenario: str, horizon: float, extra_files: list,
            turbine, transient: float, progress, step_timeout: float = 120.0,
            retries: int = 1, composed: bool = False,
            wind_measurement: str | None = None, child: bool = False,
            engine: str = 'graph', bag: str = 'always') -> Case:
    """Run one case through the graph, then decode its bag and compute its metrics.

    ``wind_measurement`` overrides the scenario's control-side wind (None: the scenario's,
    or the case's own). ``composed`` runs all nodes in one process, always a child
    ``vswt run --composed``; ``child`` runs a distributed graph as a child ``vswt run``
    too (a campaign's worker, whose thread cannot take signals). The controller is a
    user's command when the case has one (``case.controller_cmd``, else the
    ``--controller-cmd`` of this invocation). ``engine='core'`` runs it in the core engine
    (:mod:`.engine`; the numbers come from its series, and it writes the graph's bag as
    ``bag`` says: ``always``, ``failed`` (a run that did not complete) or ``never``), in
    this process also for a campaign's worker: it has no ROS and no signal handler to
    need, it stops at the next 1000 steps when :func:`children.request_stop` is called
    (the campaign's stop file), and it saves the start of a process per case.
    """
    wind_measurement = wind_measurement or case.wind_measurement
    if case.controller_cmd or USER_CONTROLLERS.get(case.controller):
        engine = 'graph'              # a user's node joins a graph; the engine has no ROS
    from .launch import RunOptions, run_scenario
    t0 = time.monotonic()
    overrides = {'/**': {'uncertainty': case.uncertainty, 'control_period': case.period},
                 'clock': {'step_timeout': step_timeout,
                           'discovery_timeout': max(60.0, step_timeout)}}
    if case.mean_speed is not None:
        overrides['/**']['region'] = case.region
        overrides['wind'] = {'turbulence.mean_speed': case.mean_speed,
                             'turbulence.seed': case.seed}
    result = None
    try:
        for attempt in range(retries + 1):
            if (composed or child) and engine != 'core':
                result = _run_child(case, scenario, horizon, overrides,
                                    list(case.files) + list(extra_files), wind_measurement,
                                    composed and engine == 'graph', engine, bag)
            else:
                user = case.controller_cmd or USER_CONTROLLERS.get(case.controller)
                result = run_scenario(RunOptions(
                    scenario=scenario, controller=None if user else case.controller,
                    controller_cmd=user, controller_label=case.controller if user else None,
                    out=case.out,
                    horizon=horizon, progress=False, extra_params=overrides,
                    extra_files=list(case.files) + list(extra_files),
                    wind_measurement=wind_measurement, engine=engine, bag=bag))
            if result.exit_code not in RETRY_EXIT_CODES or attempt == retries \
                    or children.stop_requested():
                break
            # a step or discovery timeout, or a frozen process, says nothing about the
            # law (runs are deterministic): keep the directory for inspection and run the case again
            os.rename(case.out, f'{case.out}.timeout{attempt + 1}')
            case.attempts.append(result.summary.get('status', ''))
        case.exit_code = result.exit_code
        case.status = 'completed' if result.exit_code == 0 else (
            'stopped' if result.exit_code == ExitCode.FAULT else
            'interrupted' if result.exit_code in _STOP_CODES else 'failed')
        if result.exit_code == EXIT_FROZEN:     # a process froze: its line, not a log's
            case.reason = result.summary.get('stop_reason', '')
        elif result.exit_code != 0:
            case.reason = _fault_reason(case.out) or result.summary.get('status', '')
    except ConfigError as exc:
        case.status, case.exit_code, case.reason = 'failed', 2, str(exc)
    except Exception as exc:   # one broken run must not lose the others
        case.status, case.exit_code, case.reason = 'failed', 1, f'{type(exc).__name__}: {exc}'
    bag_dir = os.path.join(case.out, 'bag')
    decoded = result.series if result is not None else None
    if os.path.isdir(bag_dir) or decoded is not None:   # every number from the bag (or the
        # core engine's series, the same values)
        try:
            case.series = decoded if decoded is not None else load_series(bag_dir)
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


def _run_child(case: Case, scenario: str, horizon: float, overrides: dict, files: list,
               wind_measurement: str | None = None, composed: bool = True,
               engine: str = 'graph', bag: str = 'always'):
    """One run as a child ``vswt run`` (``--composed``: all nodes in one process).

    rclpy allows one composed graph per process at a time, so parallel composed runs each
    get their own process; the overrides go to a parameter file beside the run directory.
    """
    import subprocess

    import yaml

    from .launch import RunResult, summary_from_output
    params = f'{case.out}.params.yaml'
    with open(params, 'w', encoding='utf-8') as f:
        yaml.safe_dump({section: {'ros__parameters': values}
                        for section, values in overrides.items()}, f)
    vswt = os.path.join(os.path.dirname(sys.executable), 'vswt')
    user = case.controller_cmd or USER_CONTROLLERS.get(case.controller)
    who = ['--controller-cmd', user, '--controller-name', case.controller] if user else \
        ['--controller', case.controller]
    series_file = f'{case.out}.series.npz'     # the child's decoded bag: decoded once
    if os.path.exists(series_file):
        os.unlink(series_file)
    cmd = [vswt, 'run', *(['--composed'] if composed else []),
           *(['--engine', 'core', '--bag', bag] if engine == 'core' else []),
           '--scenario', scenario, *who,
           '--out', case.out, '--horizon', repr(horizon), '--no-progress', '--json',
           '--series', series_file]
    if wind_measurement is not None:
        cmd += ['--wind-measurement', wind_measurement]
    for path in list(files) + [params]:
        cmd += ['--params', path]
    proc = children.popen(cmd, death_signal=signal.SIGTERM,    # it closes its own bag
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          stdin=subprocess.DEVNULL)
    watch = None
    if engine != 'core':        # the child's clock, however its graph runs, keeps a
        # progress file: a child that stands still (frozen, deadlocked) is killed and failed
        from .progress import ProgressWatch, progress_limits, progress_path
        clock = overrides.get('clock', {})
        limits = progress_limits(clock.get('step_timeout', 20.0),
                                 clock.get('discovery_timeout', 60.0),
                                 _launcher_default('progress_margin') + CHILD_STOP_GRACE_S)
        progress = ProgressWatch(limits)
        progress.add('vswt run', proc.pid, progress_path(case.out, 'clock'))

        def watch():
            progress.poll()
            return progress.frozen('vswt run')
    stdout, stderr, frozen = children.communicate_until_stopped(proc, watch=watch)
    os.makedirs(case.out, exist_ok=True)
    with open(os.path.join(case.out, 'composed.log'), 'w', encoding='utf-8') as f:
        f.write(stderr)
    if frozen:
        from .progress import EXIT_FROZEN
        reason = f'{frozen}; killed'
        return RunResult(EXIT_FROZEN, {'status': f'FAILED ({reason})', 'stop_reason': reason,
                                       'exit_code': EXIT_FROZEN}, None)
    summary = summary_from_output(stdout)
    if not summary:
        last = (stderr.strip().splitlines() or [''])[-1]
        summary = {'status': f'vswt run exited {proc.returncode}: {last}'}
    series = None
    if os.path.exists(series_file):
        try:
            series = read_series(series_file)
        except (OSError, ValueError):     # decoded again from the bag
            pass
        os.unlink(series_file)
    return RunResult(proc.returncode, summary, series)


# ----------------------------------------------------------------------------- analysis


# ----------------------------------------------------------------------------- tables


# ----------------------------------------------------------------------------- plots


# ----------------------------------------------------------------------------- driver
def plan_cases(regions, uncertainties, variants, controllers, period, convergence,
               modes=None):
    """Every case to run, and the unavailable controllers with their reasons.

    ``modes``: the control-side winds (None: the scenario's); with several, every case is
    made once per wind, in the column ``controller/wind``.
    """
    from vswt_common.schemas_controllers import REQUIRED_OBSERVERS
    unavailable: dict[str, str] = {}
    cases = []
    winds = list(modes) if modes else [None]
    for region in regions:
        for ctrl in REGION_CONTROLLERS[region]:
            if controllers is not None and ctrl not in controllers:
                continue
            if ctrl not in unavailable:
                ok, why = controller_availability(ctrl)
                if not ok:
                    unavailable[ctrl] = why
            for wind in winds:
                column = f'{ctrl}/{wind}' if len(winds) > 1 else ctrl
                for unc in uncertainties:
                    for variant in ([REFERENCE_VARIANT] if ctrl in REFERENCE_CONTROLLERS
                                    else variants):
                        for half in ((False, True) if convergence else (False,)):
                            c = Case(region, unc, variant, ctrl,
                                     period / 2.0 if half else period, half=half,
                                     wind_measurement=wind, column=column)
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


#: Wall time a child run gets beyond its own launcher's limits before it is killed [s]: a
#: distributed child's launcher stops a frozen run itself, cleanly, within it.
CHILD_STOP_GRACE_S = 30.0


def _launcher_default(name: str):
    """Return the default of the launcher's parameter ``name`` (the ``vswt`` section)."""
    from vswt_common import schemas
    return next(p.default for p in schemas.LAUNCHER if p.name == name)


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


def write_outputs(out: str, report: dict, md: list, plots: list, wall: float,
                  todo: list) -> int:
    """Write ``compare.json`` (NaN as null) and ``compare.md`` (with the plot list) into ``out``.

    Returns the exit code: 1 if a run failed, else 0.
    """
    with open(os.path.join(out, 'compare.json'), 'w', encoding='utf-8') as f:
        json.dump(nan_to_none(report), f, indent=2)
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

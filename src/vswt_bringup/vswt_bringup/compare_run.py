"""Running one case of ``vswt compare`` (and of a campaign's worker): :func:`execute`.

A case runs through the node graph (in this process, or as a child ``vswt run``), or in
the core engine; its bag (or the engine's series) is decoded and its metrics computed
(:func:`vswt_analysis.table2.case_metrics`). A step or discovery timeout, or a frozen
process, is retried. The driver of ``vswt compare`` is :mod:`vswt_bringup.compare`.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from dataclasses import dataclass, field
from typing import Any

from vswt_analysis.cases import Case
from vswt_analysis.series import load_series, read_series
from vswt_analysis.table2 import case_metrics
from vswt_common.config import ConfigError
from vswt_common.exit_codes import RETRY_CODES, ExitCode

from . import children
from .progress import EXIT_FROZEN

#: Clock exit codes of a step timeout (4) and a discovery timeout (5), and a run whose
#: process froze (7, :data:`ExitCode.FROZEN`): retried.
RETRY_EXIT_CODES = RETRY_CODES
#: Exit codes of a run stopped by SIGINT, SIGTERM or SIGHUP (128 + signal number).
STOP_CODES = tuple(128 + int(s) for s in children.STOP_SIGNALS)
#: Wall time a child run gets beyond its own launcher's limits before it is killed [s]: a
#: distributed child's launcher stops a frozen run itself, cleanly, within it.
CHILD_STOP_GRACE_S = 30.0


def _launcher_default(name: str):
    """Return the default of the launcher's parameter ``name`` (the ``vswt`` section)."""
    from vswt_common import schemas
    return next(p.default for p in schemas.LAUNCHER if p.name == name)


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


@dataclass(frozen=True)
class RunCase:
    """What one run needs of its case: a Table 2 :class:`Case` or a campaign's case.

    ``out`` is the run directory; ``mean_speed`` and ``seed`` (a turbulent case) set the
    turbulence and the region; ``controller_cmd`` is a user's controller's command.
    """

    region: int
    uncertainty: bool
    controller: str
    period: float                               # control period [s]
    out: str
    files: tuple[str, ...] = ()
    mean_speed: float | None = None             # [m/s]
    seed: int | None = None
    controller_cmd: str | None = None
    wind_measurement: str | None = None

    @classmethod
    def of(cls, case: Case) -> RunCase:
        """Return the run of a Table 2 (or set) case."""
        return cls(case.region, case.uncertainty, case.controller, case.period, case.out,
                   tuple(case.files), case.mean_speed, case.seed, case.controller_cmd,
                   case.wind_measurement)


@dataclass(frozen=True)
class RunOutcome:
    """What came of one run: status, exit code, reason, the decoded series and metrics.

    ``attempts`` are the statuses of the timed-out attempts run again; ``metrics`` is
    empty (and ``series`` None) when the run left no readable bag.
    """

    status: str
    exit_code: int | None
    reason: str
    attempts: tuple[str, ...] = ()
    series: dict | None = None
    metrics: dict = field(default_factory=dict)
    wall_time_s: float = 0.0


def execute(case: Case, scenario: str, horizon: float, extra_files: list,
            turbine, transient: float, progress, step_timeout: float = 120.0,
            retries: int = 1, composed: bool = False,
            wind_measurement: str | None = None, child: bool = False,
            engine: str = 'graph', bag: str = 'always') -> Case:
    """Run ``case`` (:func:`run_one`), put the outcome into it and call ``progress(case)``."""
    o = run_one(RunCase.of(case), scenario, horizon, extra_files, turbine, transient,
                step_timeout, retries, composed, wind_measurement, child, engine, bag)
    case.status, case.exit_code, case.reason = o.status, o.exit_code, o.reason
    case.attempts.extend(o.attempts)
    case.series = o.series
    if o.metrics:
        case.metrics = o.metrics
    case.wall_time_s = o.wall_time_s
    progress(case)
    return case


def run_one(case: RunCase, scenario: str, horizon: float, extra_files: list,
            turbine, transient: float, step_timeout: float = 120.0,
            retries: int = 1, composed: bool = False,
            wind_measurement: str | None = None, child: bool = False,
            engine: str = 'graph', bag: str = 'always') -> RunOutcome:
    """Run one case through the graph, then decode its bag and compute its metrics.

    ``wind_measurement`` overrides the scenario's control-side wind (None: the scenario's,
    or the case's own). ``composed`` runs all nodes in one process, always a child
    ``vswt run --composed``; ``child`` runs a distributed graph as a child ``vswt run``
    too (a campaign's worker, whose thread cannot take signals). The controller is a
    user's command when the case has one (``case.controller_cmd``: a campaign's, or
    ``--controller-cmd``'s, given by :func:`vswt_bringup.compare.plan_cases`).
    ``engine='core'`` runs it in the core engine
    (:mod:`.engine`; the numbers come from its series, and it writes the graph's bag as
    ``bag`` says: ``always``, ``failed`` (a run that did not complete) or ``never``), in
    this process also for a campaign's worker: it has no ROS and no signal handler to
    need, it stops at the next 1000 steps when :func:`children.request_stop` is called
    (the campaign's stop file), and it saves the start of a process per case.
    """
    wind_measurement = wind_measurement or case.wind_measurement
    if case.controller_cmd:
        engine = 'graph'              # a user's node joins a graph; the engine has no ROS
    from .launch import RunOptions, run_scenario
    t0 = time.monotonic()
    overrides: dict[str, dict[str, Any]] = {
        '/**': {'uncertainty': case.uncertainty, 'control_period': case.period},
        'clock': {'step_timeout': step_timeout, 'discovery_timeout': max(60.0, step_timeout)}}
    if case.mean_speed is not None:
        overrides['/**']['region'] = case.region
        overrides['wind'] = {'turbulence.mean_speed': case.mean_speed,
                             'turbulence.seed': case.seed}
    result = None
    attempts: list[str] = []
    status, exit_code, reason = 'not run', None, ''
    try:
        for attempt in range(retries + 1):
            if (composed or child) and engine != 'core':
                result = run_child(case, scenario, horizon, overrides,
                                    list(case.files) + list(extra_files), wind_measurement,
                                    composed and engine == 'graph', engine, bag)
            else:
                user = case.controller_cmd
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
            attempts.append(result.summary.get('status', ''))
        if result is None:              # retries < 0: nothing was run
            raise ConfigError(f'retries {retries} is out of range; give 0 or more')
        exit_code = result.exit_code
        status = 'completed' if result.exit_code == 0 else (
            'stopped' if result.exit_code == ExitCode.FAULT else
            'interrupted' if result.exit_code in STOP_CODES else 'failed')
        if result.exit_code == EXIT_FROZEN:     # a process froze: its line, not a log's
            reason = result.summary.get('stop_reason', '')
        elif result.exit_code != 0:
            reason = _fault_reason(case.out) or result.summary.get('status', '')
    except ConfigError as exc:
        status, exit_code, reason = 'failed', 2, str(exc)
    except Exception as exc:   # one broken run must not lose the others
        status, exit_code, reason = 'failed', 1, f'{type(exc).__name__}: {exc}'
    bag_dir = os.path.join(case.out, 'bag')
    decoded = result.series if result is not None else None
    series, metrics = None, {}
    if os.path.isdir(bag_dir) or decoded is not None:   # every number from the bag (or the
        # core engine's series, the same values)
        try:
            series = decoded if decoded is not None else load_series(bag_dir)
            metrics = case_metrics(series, turbine, case.region, transient)
            simulated = metrics.get('horizon_s', 0.0)
            if status == 'completed' and simulated < horizon - 0.5 * case.period:
                status = 'failed'       # e.g. interrupted: the bag ends early
                reason = (f'the bag ends at {simulated:g} s of the {horizon:g} s '
                          f'horizon')
        except Exception as exc:  # an unreadable bag leaves the case without numbers
            reason = (reason + '; ' if reason else '') + f'bag not analysed: {exc}'
            series = None
    return RunOutcome(status, exit_code, reason, tuple(attempts), series, metrics,
                      time.monotonic() - t0)


def run_child(case: RunCase, scenario: str, horizon: float, overrides: dict, files: list,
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
    user = case.controller_cmd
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

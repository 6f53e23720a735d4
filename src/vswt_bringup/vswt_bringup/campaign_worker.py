"""Running one case of a campaign in a (Dask worker) process: :func:`run_case`.

A core-engine case runs in this process; a graph case as its own ``vswt run --composed``
child (:func:`vswt_bringup.compare_run.run_one`, the case runner of ``vswt compare``) in its
own ROS domain and directory ``cases/<dir>/run`` under the campaign directory. The
worker returns a :class:`~vswt_bringup.campaign_spec.CaseResult` with the summary, metrics
and channel statistics; the client (:mod:`vswt_bringup.campaign`) writes it.
"""

from __future__ import annotations

import json
import os
import shutil
import threading
import time

import yaml

from vswt_analysis.campaign_report import channel_stats
from vswt_common.config import find_config

from . import children
from .campaign_spec import CaseResult, CaseSpec

STOP_FILE = '.stop'
BAG_POLICIES = ('all', 'failed', 'none')


def _clear_run_dir(case_dir: str) -> None:
    """Move an earlier attempt's run out of the way, then delete it.

    A worker lost mid-case leaves a run directory; its ``vswt run`` child may still be
    closing its bag (it got SIGTERM from the kernel), so the directory is renamed first
    (atomic, the child's open files follow it) and removed after.
    """
    for name in sorted(os.listdir(case_dir)) if os.path.isdir(case_dir) else []:
        if name == 'run' or name.startswith('run.'):
            aside = os.path.join(case_dir, f'.old-{time.time_ns()}-{name}')
            os.rename(os.path.join(case_dir, name), aside)
            shutil.rmtree(aside, ignore_errors=True) if os.path.isdir(aside) else \
                os.unlink(aside)


def _watch_stop(stop_path: str, finished: threading.Event, poll_s: float) -> None:
    while not finished.wait(poll_s):
        if os.path.exists(stop_path):
            children.request_stop()
            return


def run_case(case: CaseSpec | dict, out: str, bags: str = 'all',
             stop_poll_s: float = 0.5) -> CaseResult:
    """Run one case in this (worker) process; return its result.

    ``case`` is a :class:`CaseSpec` (or its manifest entry). The run is
    :func:`vswt_bringup.compare_run.run_one`: a core-engine case in this process, a graph case
    in a child process, ``vswt run --composed`` (or ``vswt run`` with the case's
    ``composed`` false; parent-death signal, own ROS domain), each writing into
    ``<out>/<case dir>/run``. A graph case's bag is decoded here; the result holds the
    metrics of ``vswt compare`` (tracking, loads whole run and after the transient), the
    statistics of :data:`vswt_analysis.campaign_report.CHANNELS` after the transient and
    the 1-s means of hub wind and power of the set's power curve (``plot``).
    ``<out>/.stop`` appearing stops the run as Ctrl-C would (status ``interrupted``).
    ``bags``: ``none`` deletes every bag after its analysis, ``failed`` keeps only those
    of cases not completed.
    """
    from vswt_analysis.plots import plot_data
    from vswt_common.turbine import load_turbine_parameters

    from .compare_run import RunCase, run_one
    if isinstance(case, dict):
        case = CaseSpec.from_dict(case)
    t0 = time.monotonic()
    stop_path = os.path.join(out, STOP_FILE)
    host, pid = os.uname().nodename, os.getpid()
    try:                                  # a long-lived worker: an earlier stop is gone
        from distributed import get_worker
        get_worker().log_event('vswt-campaign', {'id': case.id, 'event': 'start'})
    except (ImportError, ValueError):
        pass
    if os.path.exists(stop_path):
        return CaseResult(case.id, case.dir, 'interrupted', 'campaign stopped before it ran',
                          host=host, pid=pid)
    children.reset()
    case_dir = os.path.join(out, case.dir)
    os.makedirs(case_dir, exist_ok=True)
    _clear_run_dir(case_dir)
    params = os.path.join(case_dir, 'campaign.params.yaml')
    sections = {sec: dict(values) for sec, values in case.overrides.items()}
    sections.setdefault('wind', {})['turbulence.turbulence_class'] = case.turbulence_class
    with open(params, 'w', encoding='utf-8') as f:
        yaml.safe_dump({sec: {'ros__parameters': values} for sec, values in sections.items()},
                       f, sort_keys=True)
    turbine = load_turbine_parameters(find_config('turbine.yaml'))
    run = RunCase(case.region, case.uncertainty, case.controller, case.control_period,
                  os.path.join(case_dir, 'run'), tuple(case.params_files), case.mean_speed,
                  case.seed, case.controller_cmd, case.wind_measurement)
    finished = threading.Event()
    watcher = threading.Thread(target=_watch_stop, args=(stop_path, finished, stop_poll_s),
                               daemon=True)
    watcher.start()
    try:
        o = run_one(run, case.scenario, case.horizon, [params], turbine, case.transient,
                    case.step_timeout, case.retries, composed=case.composed, child=True,
                    wind_measurement=case.wind_measurement, engine=case.engine,
                    bag={'all': 'always', 'failed': 'failed', 'none': 'never'}[bags])
    finally:
        finished.set()
        watcher.join()
    reason = o.reason
    channels = plot = None
    if o.series is not None:
        try:
            channels = channel_stats(o.series, turbine, case.transient)
        except Exception as exc:  # a bag without a channel leaves the case without them
            reason = (reason + '; ' if reason else '') + f'channels not computed: {exc}'
        points = plot_data(o)
        plot = None if points is None else {k: [float(x) for x in v]
                                            for k, v in points.items()}
    bag = os.path.join(run.out, 'bag')
    if os.path.isdir(bag) and (bags == 'none' or (bags == 'failed' and o.status == 'completed')):
        shutil.rmtree(bag, ignore_errors=True)
    summary = {}
    try:
        with open(os.path.join(run.out, 'summary.json'), encoding='utf-8') as f:
            summary = json.load(f)
    except (OSError, ValueError):
        pass
    return CaseResult(case.id, case.dir, o.status, reason, o.exit_code,
                      time.monotonic() - t0, host=host, pid=pid,
                      timed_out_attempts=o.attempts,
                      run_dir=os.path.join(case.dir, 'run'), summary=summary,
                      metrics=o.metrics, channels=channels, plot=plot)

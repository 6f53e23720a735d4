"""``vswt campaign``: controller x wind speed x seed sweeps on Dask, resumable, with AEP and DELs.

A campaign file (``config/campaigns/<name>.yaml``, keys in :data:`CAMPAIGN_KEYS`) names
the controllers (built-in names, or a user's ``{name: NAME, cmd: COMMAND}``), the mean
wind speeds, the turbulence seeds (``seeds_per_speed``, derived from the campaign ``seed``,
or a list ``seeds``), the control-side winds (``wind_measurements``), the turbulence
category, the wind turbine class of the AEP, the horizon and transient, and a base
scenario with parameter overrides: an IEC 61400-1 DLC 1.2-style sweep. A scenario set of
``vswt compare --set`` is a campaign file, run by the same engine
(:func:`execute_campaign`). This module is the client: scheduling, resume and Ctrl-C; the
file is :mod:`vswt_bringup.campaign_file`, its cases (:class:`CaseSpec`,
:class:`CaseResult`) :mod:`vswt_bringup.campaign_spec`, the run of one case
:mod:`vswt_bringup.campaign_worker`. Their names are importable from here too.

* Expansion (:func:`expand`) is deterministic: one case per (mean speed, seed index,
  controller, control-side wind), in that order, each with an id hashed from everything
  that decides its result. ``manifest.json`` lists every case.
* Engine: ``dask.distributed`` (:class:`EngineOptions`). ``--workers N`` starts a
  ``LocalCluster`` of N single-threaded worker processes (default: the number of cores,
  no dashboard);
  ``--scheduler ADDRESS`` uses an existing cluster. Each case runs in a worker as its own
  ``vswt run --composed`` child process (:func:`vswt_bringup.compare_run.run_one`, the case
  runner of ``vswt compare``), in its own ROS domain and its own directory
  ``cases/<dir>/run`` under ``--out`` (on a cluster: a shared file system); the worker
  returns the summary, metrics and channel statistics, and the client writes
  ``cases/<dir>/result.json`` atomically (a temporary file renamed last).
* A failed case is a row with its reason; a lost worker's case is run again elsewhere
  (the scheduler's ``allowed-failures``), task errors are retried ``--retries`` times.
  ``--resume`` runs only the cases without a result or whose result is ``failed``.
* A stop signal (Ctrl-C, SIGTERM, SIGHUP) starts no further case: the client writes
  ``<out>/.stop``, which every worker polls, the runs in flight stop cleanly within
  seconds, and no result file is written for them (``--resume`` runs them again).
* Results (:func:`vswt_analysis.campaign_report.write_report`, also ``vswt campaign
  --report DIR`` from the stored cases): ``results/cases.csv``, ``results/bins.csv``,
  ``results/controllers.csv``, ``summary.md``, ``campaign.json`` and plots under
  ``plots/``, with the statistics of :mod:`vswt_analysis.campaign_stats` (seeds combined
  per bin, Weibull AEP, 20-year DELs). The command line is
  :mod:`vswt_bringup.commands.campaign`.
"""


from __future__ import annotations

import math
import os
import sys
import threading
import time
from dataclasses import dataclass, replace

from vswt_analysis.campaign_report import case_label, write_json_atomic
from vswt_common.config import ConfigError

from . import children
from .campaign_file import (  # noqa: F401  (the names of the campaign module)
    CAMPAIGN_KEYS,
    CAMPAIGN_PARAMS,
    OPTIONAL_KEYS,
    REQUIRED_KEYS,
    SEED_KEYS,
    Campaign,
    available_campaigns,
    check_seeds,
    load_campaign,
    resolve_command,
    scenario_profile,
    scenario_wind_measurement,
    seed_list_problem,
    select,
    wind_measurement_arg,
    wind_measurement_list,
)
from .campaign_spec import (  # noqa: F401
    FINAL_STATUSES,
    PLANT_WIND_DEFAULT,
    CaseResult,
    CaseSpec,
    expand,
    turbulence_seed,
)
from .campaign_worker import BAG_POLICIES, STOP_FILE, run_case  # noqa: F401


@dataclass(frozen=True)
class EngineOptions:
    """How :func:`execute_campaign` runs the cases (built by the command modules).

    ``scheduler`` (an address) or ``workers`` (local worker processes); ``resume`` keeps
    the final results of the directory; ``bags`` is one of :data:`BAG_POLICIES`;
    ``retries`` is Dask's per task; ``command`` names the progress lines.
    """

    workers: int
    scheduler: str | None = None
    connect_timeout_s: float = 10.0
    resume: bool = False
    bags: str = 'all'
    retries: int = 1
    stop_grace_s: float = 60.0
    command: str = 'vswt campaign'


# ------------------------------------------------------------------------- the client
def _fmt_duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return '?'
    seconds = int(round(seconds))
    return f'{seconds // 60} min {seconds % 60:02d} s' if seconds >= 60 else f'{seconds} s'


class Progress:
    """Live counts on stderr: done, failed, running, left and an ETA (by throughput)."""

    def __init__(self, total: int, workers_hint: int, stream=None,
                 command: str = 'vswt campaign'):
        self.total, self.workers_hint, self.command = total, workers_hint, command
        self.done = self.failed = 0
        self.running: set = set()
        self.t0 = time.monotonic()
        self.stream = stream or sys.stderr
        self.lock = threading.Lock()

    def started(self, cid: str) -> None:
        """Count case ``cid`` as running (a worker's start event)."""
        with self.lock:
            self.running.add(cid)

    def dropped(self, cid: str) -> None:
        """Stop counting case ``cid`` as running (it ended without a result)."""
        with self.lock:
            self.running.discard(cid)

    def line(self) -> str:
        """Return the counts and the ETA as one line."""
        finished = self.done + self.failed
        left = self.total - finished
        elapsed = time.monotonic() - self.t0
        eta = elapsed / finished * left if finished else math.nan
        return (f'done {self.done}, failed {self.failed}, running {len(self.running)}, '
                f'left {left}, elapsed {_fmt_duration(elapsed)}, ETA {_fmt_duration(eta)}')

    def finished(self, case: CaseSpec, result: CaseResult) -> None:
        """Count a finished case and print its line."""
        with self.lock:
            self.running.discard(case.id)
            if result.status == 'completed':
                self.done += 1
            else:
                self.failed += 1
            why = f' ({result.reason})' if result.reason else ''
            n = self.done + self.failed
            print(f'{self.command}: [{n}/{self.total}] {case_label(case.to_dict())} '
                  f'{result.status} in {result.wall_time_s:.1f} s ({case.engine}){why} | '
                  f'{self.line()}',
                  file=self.stream, flush=True)

    def heartbeat(self) -> None:
        """Print the counts alone."""
        with self.lock:
            print(f'{self.command}: {self.line()}', file=self.stream, flush=True)


def connect(scheduler: str | None, workers: int, timeout_s: float):
    """``(client, cluster)``: a new LocalCluster of ``workers`` processes, or a connection.

    Raises
    ------
    ConfigError
        If the scheduler cannot be reached within ``timeout_s``.
    """
    import signal

    import dask
    from distributed import Client, LocalCluster
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=timeout_s, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ConfigError(f'cannot reach the Dask scheduler at {scheduler} within '
                              f'{timeout_s:g} s ({text[:160]}); start one (`dask scheduler`, '
                              f'docs/campaigns.md) or fix --scheduler') from None
        return client, None
    dask.config.set({'distributed.scheduler.worker-saturation': 1.0,
                     'distributed.worker.daemon': True,
                     'distributed.admin.system-monitor.gil.enabled': False})
    # Workers start with SIGINT ignored: Ctrl-C in a terminal reaches the whole process
    # group, and the campaign (not each worker) decides how its runs stop. The runs'
    # `vswt run` children handle SIGINT themselves all the same (children.install).
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=40)
    finally:
        signal.signal(signal.SIGINT, previous)
    return Client(cluster, set_as_default=False), cluster


def close(client, cluster) -> None:
    """Close the client, and the LocalCluster if this campaign started one."""
    try:
        client.close(timeout=30)
    except Exception:  # closing a connection to a cluster that went away
        pass
    if cluster is not None:
        try:
            cluster.close(timeout=30)
        except Exception:  # a worker that is already gone
            pass


def run_campaign(todo: list[CaseSpec], out: str, client, bags: str, retries: int,
                 progress: Progress, grace_s: float = 60.0,
                 heartbeat_s: float = 30.0, command: str = 'vswt campaign') -> dict:
    """Submit every case of ``todo`` and write each result as it arrives.

    Returns ``{case id: result}`` of the cases that finished (interrupted ones excluded).
    A stop signal writes ``<out>/.stop`` and waits up to ``grace_s`` for the runs in
    flight to stop cleanly.
    """
    from distributed import Future
    nonce = f'{os.getpid()}-{time.time_ns()}'
    by_key: dict[str, CaseSpec] = {}

    def on_event(event):
        msg = event[1] if isinstance(event, tuple) else event
        if isinstance(msg, dict) and msg.get('event') == 'start':
            progress.started(msg['id'])
    try:
        client.subscribe_topic('vswt-campaign', on_event)
    except Exception:  # an older scheduler: no running count, the rest works
        pass
    futures: list[Future] = []
    for case in todo:
        key = f'vswt-case-{case.id}-{nonce}'
        by_key[key] = case
        futures.append(client.submit(run_case, case, os.path.abspath(out), bags, key=key,
                                     pure=False, retries=retries))
    results: dict[str, CaseResult] = {}
    pending = set(futures)
    last_beat = time.monotonic()
    stop_deadline = None
    while pending:
        if children.stop_requested() and stop_deadline is None:
            with open(os.path.join(out, STOP_FILE), 'w', encoding='utf-8') as f:
                f.write(f'stopped by {children.signal_name(children.stop_signal() or 2)}\n')
            print(f'{command}: stopped by '
                  f'{children.signal_name(children.stop_signal() or 2)}: no further case '
                  f'starts; stopping the runs in flight (up to {grace_s:g} s)',
                  file=sys.stderr, flush=True)
            stop_deadline = time.monotonic() + grace_s
        if stop_deadline is not None and time.monotonic() > stop_deadline:
            break
        finished = [f for f in pending if f.done()]
        for fut in finished:
            pending.discard(fut)
            case = by_key[str(fut.key)]     # submitted with the case's key
            try:
                result = fut.result()
            except Exception as exc:  # the task raised or its workers kept dying
                result = CaseResult(case.id, case.dir, 'failed',
                                    f'{type(exc).__name__}: {str(exc)[:300]}')
            # after a stop, a case that did not finish on its own is not a result: the
            # stop reached its run (or its start), and --resume runs it again
            if result.status == 'interrupted' or (
                    children.stop_requested() and result.status not in FINAL_STATUSES):
                progress.dropped(case.id)
                continue
            write_json_atomic(os.path.join(out, case.dir, 'result.json'),
                              result.to_dict(case))
            results[case.id] = result
            progress.finished(case, result)
        if not finished:
            if time.monotonic() - last_beat > heartbeat_s:
                progress.heartbeat()
                last_beat = time.monotonic()
            children.wait_for_stop(0.2) if not children.stop_requested() else time.sleep(0.2)
        else:
            last_beat = time.monotonic()
    if pending:
        client.cancel(list(pending))
    return results


@dataclass
class Outcome:
    """What :func:`execute_campaign` did: the manifest, every result, and how it ended."""

    manifest: dict                # as written: the cases as their manifest entries
    cases: list                   # every CaseSpec (a resumed one where its result is)
    results: dict                 # case id -> CaseResult (stored before, and run now)
    todo: list                    # the cases run now
    ran: int                      # of them, how many finished with a result
    wall_s: float
    stopped: bool

    def result_dicts(self) -> dict:
        """``{case id: result}`` as stored (``result.json``), for the report."""
        return {cid: r.to_dict() for cid, r in self.results.items()}


def execute_campaign(name: str, cases: list[CaseSpec], out: str, options: EngineOptions,
                     manifest_extra: dict) -> Outcome:
    """Run ``cases`` on Dask into ``out``: the one engine of ``vswt campaign`` and ``--set``.

    ``options.resume`` keeps the stored results of ``out`` whose status is final (the other cases
    run); without it ``out`` must not exist or be empty. Nothing is created before the
    cluster is reached (an unreachable scheduler is a :class:`ConfigError`). Writes
    ``manifest.json`` (``manifest_extra`` plus the cases) and each case's
    ``result.json`` as it arrives; prints the progress (``options.command`` names the
    lines).

    Raises
    ------
    ConfigError
        ``--resume`` on a directory without a manifest, a non-empty ``out`` without it, or
        a scheduler that cannot be reached.
    """
    from vswt_analysis.campaign_report import load_stored, scan_results

    from .launch import make_output_dir
    o = options
    command = o.command
    results: dict[str, CaseResult] = {}
    if o.resume:
        if not os.path.isfile(os.path.join(out, 'manifest.json')):
            raise ConfigError(f'--resume: {out} holds no campaign (no manifest.json); run '
                              f'without --resume to start it')
        _, stored = load_stored(out)
        if any(c.id not in stored for c in cases):
            # also the results of an earlier, other selection (--seeds, --wind-measurement)
            stored = {**scan_results(out), **stored}
        found = []
        for c in cases:
            r = stored.get(c.id)
            if r is not None and r['status'] in FINAL_STATUSES:
                results[c.id] = CaseResult.from_dict(r)
                c = replace(c, dir=r.get('dir') or c.dir)    # where the manifest finds it
            found.append(c)
        cases = found
    elif os.path.exists(out) and (not os.path.isdir(out) or os.listdir(out)):
        raise ConfigError(f'output directory {out} exists and is not empty; choose another '
                          f'--out, remove it, or add --resume to complete it')
    todo = [c for c in cases if c.id not in results]
    client = cluster = None
    if todo:                               # before anything is created: bad address, exit 2
        client, cluster = connect(o.scheduler, o.workers, o.connect_timeout_s)
    t0 = time.monotonic()
    try:
        make_output_dir(out)
        if os.path.exists(os.path.join(out, STOP_FILE)):
            os.unlink(os.path.join(out, STOP_FILE))
        manifest = {**manifest_extra, 'cases': [c.to_dict() for c in cases]}
        write_json_atomic(os.path.join(out, 'manifest.json'), manifest)
        engine = ('nothing (no cluster started)' if not todo else
                  f'scheduler {o.scheduler}' if o.scheduler else
                  f'{o.workers} local worker process{"es" if o.workers > 1 else ""}')
        print(f'{command} {name}: {len(cases)} cases, {len(results)} already '
              f'done, {len(todo)} to run on {engine}; output {out}', flush=True)
        t0 = time.monotonic()
        if todo:
            progress = Progress(len(todo), o.workers, command=command)
            with children.supervising():
                results.update(run_campaign(todo, out, client, o.bags, o.retries, progress,
                                            grace_s=o.stop_grace_s, command=command))
    finally:
        if client is not None:
            close(client, cluster)
    wall = time.monotonic() - t0
    ran = sum(1 for c in todo if c.id in results)
    print(f'{command}: {ran} of {len(todo)} cases run in {wall:.1f} s', flush=True)
    stopped = children.stop_requested()
    if stopped:
        print(f'{command}: stopped by {children.signal_name(children.stop_signal() or 2)}; '
              f'{len(todo) - ran} case(s) not done (no result written; --resume runs them)',
              file=sys.stderr, flush=True)
    return Outcome(manifest, cases, results, todo, ran, wall, stopped)

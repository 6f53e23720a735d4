"""``vswt campaign``: controller x wind speed x seed sweeps on Dask, resumable, with AEP and DELs.

A campaign file (``config/campaigns/<name>.yaml``, keys in :data:`CAMPAIGN_KEYS`) names
the controllers, the mean wind speeds, the number of turbulence seeds per speed, the
turbulence category, the wind turbine class of the AEP, the horizon and transient, and a
base scenario with parameter overrides: an IEC 61400-1 DLC 1.2-style sweep.

* Expansion (:func:`expand`) is deterministic: one case per (mean speed, seed index,
  controller), in that order. The turbulence seed is derived from (campaign seed, mean
  speed, seed index), the same for every controller (paired comparison), and a case's id
  is a hash of everything that decides its result (controller, region, variant, speed,
  seed, horizon, period, transient, overrides, and the contents of the scenario and
  parameter files). ``manifest.json`` lists every case.
* Engine: ``dask.distributed``. ``--workers N`` starts a ``LocalCluster`` of N
  single-threaded worker processes (default: the number of cores, no dashboard);
  ``--scheduler ADDRESS`` uses an existing cluster. Each case runs in a worker as its own
  ``vswt run --composed`` child process (:func:`vswt_bringup.compare._execute`, the case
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
* Results (:func:`write_report`, also ``vswt campaign --report DIR`` from the stored
  cases): ``results/cases.csv``, ``results/bins.csv``, ``results/controllers.csv``,
  ``summary.md``, ``campaign.json`` and plots under ``plots/``, with the statistics of
  :mod:`vswt_bringup.campaign_stats` (seeds combined per bin, Weibull AEP, 20-year DELs).
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import shutil
import sys
import threading
import time
from dataclasses import dataclass, field

import yaml

from vswt_common.config import ConfigError, find_config

from . import campaign_stats as cs
from . import children

#: Keys of a campaign file: required ones first.
REQUIRED_KEYS = ('scenario', 'controllers', 'mean_speeds', 'seeds_per_speed', 'horizon')
OPTIONAL_KEYS = {
    'name': None, 'description': '', 'seed': 0, 'turbulence_class': 'B', 'wind_class': 'I',
    'transient': 10.0, 'variant': 'corrected', 'uncertainty': False, 'overrides': {},
    'control_period': None, 'cut_in': None, 'cut_out': None,
    'lifetime_years': cs.LIFETIME_YEARS, 'weibull_shape': 2.0,
    'step_timeout': 120.0, 'retries': 1,
}
CAMPAIGN_KEYS = REQUIRED_KEYS + tuple(OPTIONAL_KEYS)
#: Statuses of a case that are its final result (``--resume`` does not run it again):
#: ``completed``, and ``stopped`` (the plant stopped the run with a recorded fault, which a
#: rerun repeats step for step).
FINAL_STATUSES = ('completed', 'stopped')
STOP_FILE = '.stop'
BAG_POLICIES = ('all', 'failed', 'none')

#: Channels summarised per case after the transient: (name, unit).
CHANNELS = (('wind_speed', 'm/s'), ('rotor_speed', 'rad/s'), ('electrical_power', 'W'),
            ('pitch_deg', 'deg'), ('generator_torque', 'N m'),
            ('tower_base_moment', 'N m'), ('shaft_torque', 'N m'))


# ------------------------------------------------------------------------- campaign file
@dataclass
class Campaign:
    """A campaign file, checked; ``data`` holds every key with its default filled in."""

    path: str
    data: dict
    scenario: str                               # absolute path of the base scenario
    controllers: dict = field(default_factory=dict)   # region -> [names]

    @property
    def name(self) -> str:
        """The ``name`` key, else the file's base name."""
        return self.data['name'] or os.path.splitext(os.path.basename(self.path))[0]


def _fail(path: str, text: str) -> ConfigError:
    return ConfigError(f'{path}: {text}')


def load_campaign(path: str) -> Campaign:
    """Read and check a campaign file (a path, or a name in ``config/campaigns/``).

    Raises
    ------
    ConfigError
        One line naming the file, the problem and the fix: unknown or missing keys, an
        unknown controller, an empty speed list, a seed count below 1, ...
    """
    from vswt_common import schemas
    if not os.path.exists(path) and os.sep not in path and not path.endswith('.yaml'):
        try:
            path = find_config(os.path.join('campaigns', f'{path}.yaml'))
        except ConfigError:
            raise ConfigError(f'unknown campaign {path!r}: no such file and no '
                              f'config/campaigns/{path}.yaml') from None
    try:
        with open(path, encoding='utf-8') as f:
            data = yaml.safe_load(f)
    except OSError as exc:
        raise ConfigError(f'cannot read campaign file {path}: {exc.strerror or exc}') from None
    except yaml.YAMLError as exc:
        raise _fail(path, f'not valid YAML ({str(exc).splitlines()[0]}); fix the file') \
            from None
    if not isinstance(data, dict):
        raise _fail(path, f'expected a mapping with {", ".join(REQUIRED_KEYS)}')
    unknown = sorted(set(data) - set(CAMPAIGN_KEYS))
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if unknown or missing:
        raise _fail(path, '; '.join(
            ([f'unknown key(s) {", ".join(unknown)}'] if unknown else [])
            + ([f'missing key(s) {", ".join(missing)}'] if missing else []))
            + f' (a campaign has {", ".join(CAMPAIGN_KEYS)})')
    full = {**OPTIONAL_KEYS, **data}

    def number(key, positive=True, allow_none=False):
        v = full[key]
        if v is None and allow_none:
            return None
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                or (positive and not v > 0):
            raise _fail(path, f'{key} must be a number{" > 0" if positive else ""}, got {v!r}')
        return float(v)

    speeds = full['mean_speeds']
    if not isinstance(speeds, list) or not speeds:
        raise _fail(path, 'mean_speeds is empty: list at least one mean wind speed [m/s], '
                          'e.g. [8.0, 14.0]')
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0
               for v in speeds):
        raise _fail(path, f'mean_speeds must be numbers > 0 [m/s], got {speeds!r}')
    if sorted(set(float(v) for v in speeds)) != [float(v) for v in speeds]:
        raise _fail(path, f'mean_speeds must increase strictly, got {speeds!r}')
    n = full['seeds_per_speed']
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise _fail(path, f'seeds_per_speed must be an integer >= 1, got {n!r}')
    seed = full['seed']
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise _fail(path, f'seed must be an integer >= 0, got {seed!r}')
    for key in ('horizon', 'lifetime_years', 'weibull_shape', 'step_timeout'):
        full[key] = number(key)
    full['transient'] = number('transient', positive=False)
    if full['transient'] < 0 or full['transient'] >= full['horizon']:
        raise _fail(path, f'transient must be in [0, horizon = {full["horizon"]:g}) [s]')
    for key in ('control_period', 'cut_in', 'cut_out'):
        full[key] = number(key, allow_none=True)
    retries = full['retries']
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise _fail(path, f'retries must be an integer >= 0, got {retries!r}')
    if full['turbulence_class'] not in ('A', 'B', 'C'):
        raise _fail(path, f'turbulence_class must be A, B or C, got {full["turbulence_class"]!r}')
    if full['wind_class'] not in cs.CLASS_MEAN_SPEED_MPS:
        raise _fail(path, f'wind_class must be I, II or III (annual mean 10, 8.5, 7.5 m/s), '
                          f'got {full["wind_class"]!r}')
    if full['variant'] not in ('literal', 'corrected'):
        raise _fail(path, f'variant must be literal or corrected, got {full["variant"]!r}')
    if not isinstance(full['uncertainty'], bool):
        raise _fail(path, 'uncertainty must be true or false')
    if not isinstance(full['overrides'], dict) or not all(
            isinstance(v, dict) for v in full['overrides'].values()):
        raise _fail(path, 'overrides must map node sections to parameters, e.g. '
                          '{plant: {substeps: 4}}')
    try:
        cs.bin_edges([float(v) for v in speeds], full['cut_in'], full['cut_out'])
    except ValueError as exc:
        raise _fail(path, f'{exc}; fix cut_in / cut_out') from None

    ctrls = full['controllers']
    if isinstance(ctrls, list):
        by_region = {'region2': list(ctrls), 'region3': list(ctrls)}
    elif isinstance(ctrls, dict) and set(ctrls) <= {'region2', 'region3'} and ctrls:
        by_region = {r: list(ctrls.get(r) or []) for r in ('region2', 'region3')}
    else:
        raise _fail(path, 'controllers must be a list of controller names, or map region2 '
                          'and region3 to lists')
    names = [c for r in by_region.values() for c in r]
    if not names:
        raise _fail(path, 'controllers is empty: name at least one, e.g. [rosco]')
    bad = sorted({str(c) for c in names if c not in schemas.CONTROLLERS})
    if bad:
        raise _fail(path, f'unknown controller(s) {", ".join(bad)}; choose from '
                          f'{", ".join(schemas.CONTROLLERS)}')
    from .compare import controller_availability
    for c in dict.fromkeys(names):
        ok, why = controller_availability(c)
        if not ok:
            raise _fail(path, f'controller {c} cannot run here: {why}')
    try:
        scenario = find_config(full['scenario'])
    except ConfigError:
        raise _fail(path, f'scenario {full["scenario"]!r} not found (a path, or one under '
                          f'config/, e.g. scenarios/turbulent.yaml)') from None
    return Campaign(path=os.path.abspath(path), data=full, scenario=os.path.abspath(scenario),
                    controllers={2: by_region['region2'], 3: by_region['region3']})


def turbulence_seed(campaign_seed: int, mean_speed: float, index: int) -> int:
    """Seed of the turbulence of seed ``index`` at ``mean_speed``: a hash, 0 <= seed < 2^31.

    The same for every controller; different for every speed and index (practically: a
    collision within a campaign is refused by :func:`expand`).
    """
    text = f'vswt-campaign:{int(campaign_seed)}:{float(mean_speed)!r}:{int(index)}'
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:4], 'big') & 0x7FFFFFFF


def _file_digest(path: str) -> str:
    with open(path, 'rb') as f:
        return hashlib.sha256(f.read()).hexdigest()


def expand(campaign: Campaign, turbine) -> list[dict]:
    """Every case of the campaign, in a fixed order: speed, seed index, controller.

    Each case is a plain dict (what a worker gets): ``id``, ``dir`` (relative to
    ``--out``), controller, region, variant, mean speed, seed index and seed, and what
    the run needs (scenario, parameter files, overrides, horizon, period, ...).
    """
    from vswt_common.schemas_controllers import REQUIRED_OBSERVERS

    from .compare import REFERENCE_CONTROLLERS, REFERENCE_VARIANT, scenario_period, variant_files
    from .compare_set import region_of
    d = campaign.data
    period = d['control_period'] or scenario_period(campaign.scenario)
    scenario_digest = _file_digest(campaign.scenario)
    cases, seeds = [], {}
    for v in (float(x) for x in d['mean_speeds']):
        region = region_of(v, turbine)
        for index in range(d['seeds_per_speed']):
            seed = turbulence_seed(d['seed'], v, index)
            if seeds.setdefault((v, seed), index) != index:
                raise ConfigError(f'{campaign.path}: seeds {seeds[(v, seed)]} and {index} at '
                                  f'{v:g} m/s collide; choose another campaign seed')
            for ctrl in campaign.controllers[region]:
                variant = REFERENCE_VARIANT if ctrl in REFERENCE_CONTROLLERS else d['variant']
                nodes = [ctrl] + list(REQUIRED_OBSERVERS.get(ctrl, ()))
                files = variant_files(variant, nodes, region)
                identity = {
                    'controller': ctrl, 'region': region, 'variant': variant,
                    'uncertainty': d['uncertainty'], 'mean_speed': v, 'seed': seed,
                    'turbulence_class': d['turbulence_class'], 'horizon': d['horizon'],
                    'control_period': period, 'transient': d['transient'],
                    'overrides': d['overrides'], 'scenario': scenario_digest,
                    'params_files': [_file_digest(f) for f in files]}
                digest = hashlib.sha256(json.dumps(identity, sort_keys=True).encode())
                cid = digest.hexdigest()[:16]
                cases.append({
                    'id': cid, 'dir': f'cases/v{v:05.2f}_s{index}_{ctrl}_{cid[:8]}',
                    'controller': ctrl, 'region': region, 'variant': variant,
                    'uncertainty': d['uncertainty'], 'mean_speed': v, 'seed_index': index,
                    'seed': seed, 'turbulence_class': d['turbulence_class'],
                    'horizon': d['horizon'], 'control_period': period,
                    'transient': d['transient'], 'overrides': d['overrides'],
                    'scenario': campaign.scenario, 'params_files': files,
                    'step_timeout': d['step_timeout'], 'retries': d['retries']})
    return cases


def case_label(case: dict) -> str:
    """``'14 m/s seed 0 rosco'``: a case in progress lines and notes."""
    return f'{case["mean_speed"]:g} m/s seed {case["seed_index"]} {case["controller"]}'


# ------------------------------------------------------------------------- in the worker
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


def _channel_stats(series, turbine, after: float) -> dict:
    """Per-channel statistics (:func:`campaign_stats.channel_summary`) for t > ``after``."""
    import numpy as np

    from vswt_common import topics

    from .loads import shaft_torque, tower_base_moment
    s = series.get(topics.PLANT_STATE)
    if s is None or not len(s.time):
        return {name: cs.channel_summary([]) for name, _ in CHANNELS}
    keep = np.asarray(s.time) > after
    values = {name: np.asarray(s[name])[keep] for name in
              ('wind_speed', 'rotor_speed', 'electrical_power', 'pitch_deg',
               'generator_torque')}
    values['tower_base_moment'] = tower_base_moment(np.asarray(s['tower_displacement'])[keep],
                                                    turbine)
    values['shaft_torque'] = shaft_torque(np.asarray(s['shaft_twist'])[keep],
                                          np.asarray(s['rotor_speed'])[keep],
                                          np.asarray(s['generator_speed'])[keep], turbine)
    return {name: cs.channel_summary(values[name]) for name, _ in CHANNELS}


def _watch_stop(stop_path: str, finished: threading.Event, poll_s: float) -> None:
    while not finished.wait(poll_s):
        if os.path.exists(stop_path):
            children.request_stop()
            return


def run_case(case: dict, out: str, bags: str = 'all', stop_poll_s: float = 0.5) -> dict:
    """Run one case in this (worker) process; return its result (a JSON-able dict).

    The run is :func:`vswt_bringup.compare._execute` with ``composed=True``: a child
    ``vswt run --composed`` process (parent-death signal, own ROS domain) writing into
    ``<out>/<case dir>/run``. Its bag is decoded here; the result holds the metrics of
    ``vswt compare`` (tracking, loads whole run and after the transient) and
    :data:`CHANNELS` statistics after the transient. ``<out>/.stop`` appearing stops the
    run as Ctrl-C would (status ``interrupted``). ``bags``: ``none`` deletes every bag
    after its analysis, ``failed`` keeps only those of cases not completed.
    """
    from vswt_common.turbine import load_turbine_parameters

    from .compare import Case, _execute
    t0 = time.monotonic()
    stop_path = os.path.join(out, STOP_FILE)
    base = {'id': case['id'], 'dir': case['dir'], 'host': os.uname().nodename,
            'pid': os.getpid()}
    try:                                  # a long-lived worker: an earlier stop is gone
        from distributed import get_worker
        get_worker().log_event('vswt-campaign', {'id': case['id'], 'event': 'start'})
    except (ImportError, ValueError):
        pass
    if os.path.exists(stop_path):
        return {**base, 'status': 'interrupted', 'reason': 'campaign stopped before it ran',
                'exit_code': None, 'wall_time_s': 0.0}
    children.reset()
    case_dir = os.path.join(out, case['dir'])
    os.makedirs(case_dir, exist_ok=True)
    _clear_run_dir(case_dir)
    params = os.path.join(case_dir, 'campaign.params.yaml')
    sections = {sec: dict(values) for sec, values in case['overrides'].items()}
    sections.setdefault('wind', {})['turbulence.turbulence_class'] = case['turbulence_class']
    with open(params, 'w', encoding='utf-8') as f:
        yaml.safe_dump({sec: {'ros__parameters': values} for sec, values in sections.items()},
                       f, sort_keys=True)
    turbine = load_turbine_parameters(find_config('turbine.yaml'))
    c = Case(case['region'], case['uncertainty'], case['variant'], case['controller'],
             case['control_period'], files=list(case['params_files']),
             mean_speed=case['mean_speed'], seed=case['seed'])
    c.out = os.path.join(case_dir, 'run')
    finished = threading.Event()
    watcher = threading.Thread(target=_watch_stop, args=(stop_path, finished, stop_poll_s),
                               daemon=True)
    watcher.start()
    try:
        _execute(c, case['scenario'], case['horizon'], [params], turbine, case['transient'],
                 lambda _case: None, case['step_timeout'], case['retries'], composed=True)
    finally:
        finished.set()
        watcher.join()
    channels = None
    if c.series is not None:
        try:
            channels = _channel_stats(c.series, turbine, case['transient'])
        except Exception as exc:  # a bag without a channel leaves the case without them
            c.reason = (c.reason + '; ' if c.reason else '') + f'channels not computed: {exc}'
    c.series = None
    bag = os.path.join(c.out, 'bag')
    if os.path.isdir(bag) and (bags == 'none' or (bags == 'failed' and c.status == 'completed')):
        shutil.rmtree(bag, ignore_errors=True)
    summary = {}
    try:
        with open(os.path.join(c.out, 'summary.json'), encoding='utf-8') as f:
            summary = json.load(f)
    except (OSError, ValueError):
        pass
    return {**base, 'status': c.status, 'exit_code': c.exit_code, 'reason': c.reason,
            'timed_out_attempts': c.attempts, 'wall_time_s': time.monotonic() - t0,
            'run_dir': os.path.join(case['dir'], 'run'), 'summary': summary,
            'metrics': c.metrics, 'channels': channels}


# ------------------------------------------------------------------------- the client
def _nan_to_none(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _nan_to_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_nan_to_none(v) for v in value]
    return value


def write_json_atomic(path: str, data) -> None:
    """Write ``data`` as JSON to ``path`` through a temporary file renamed last."""
    tmp = f'{path}.tmp-{os.getpid()}-{threading.get_ident()}'
    with open(tmp, 'w', encoding='utf-8') as f:
        json.dump(_nan_to_none(data), f, indent=1, sort_keys=True)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def read_result(out: str, case: dict) -> dict | None:
    """Read the stored result of a case (None if there is none or it cannot be read)."""
    try:
        with open(os.path.join(out, case['dir'], 'result.json'), encoding='utf-8') as f:
            result = json.load(f)
    except (OSError, ValueError):
        return None
    return result if result.get('id') == case['id'] else None


def _fmt_duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return '?'
    seconds = int(round(seconds))
    return f'{seconds // 60} min {seconds % 60:02d} s' if seconds >= 60 else f'{seconds} s'


class Progress:
    """Live counts on stderr: done, failed, running, left and an ETA (by throughput)."""

    def __init__(self, total: int, workers_hint: int, stream=None):
        self.total, self.workers_hint = total, workers_hint
        self.done = self.failed = 0
        self.running: set = set()
        self.t0 = time.monotonic()
        self.stream = stream or sys.stderr
        self.lock = threading.Lock()

    def started(self, cid: str) -> None:
        """Count case ``cid`` as running (a worker's start event)."""
        with self.lock:
            self.running.add(cid)

    def line(self) -> str:
        """Return the counts and the ETA as one line."""
        finished = self.done + self.failed
        left = self.total - finished
        elapsed = time.monotonic() - self.t0
        eta = elapsed / finished * left if finished else math.nan
        return (f'done {self.done}, failed {self.failed}, running {len(self.running)}, '
                f'left {left}, elapsed {_fmt_duration(elapsed)}, ETA {_fmt_duration(eta)}')

    def finished(self, case: dict, result: dict) -> None:
        """Count a finished case and print its line."""
        with self.lock:
            self.running.discard(case['id'])
            if result['status'] == 'completed':
                self.done += 1
            else:
                self.failed += 1
            why = f' ({result["reason"]})' if result.get('reason') else ''
            n = self.done + self.failed
            print(f'vswt campaign: [{n}/{self.total}] {case_label(case)} {result["status"]}'
                  f' in {result.get("wall_time_s", 0.0):.1f} s{why} | {self.line()}',
                  file=self.stream, flush=True)

    def heartbeat(self) -> None:
        """Print the counts alone."""
        with self.lock:
            print(f'vswt campaign: {self.line()}', file=self.stream, flush=True)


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


def _close(client, cluster) -> None:
    try:
        client.close(timeout=30)
    except Exception:  # closing a connection to a cluster that went away
        pass
    if cluster is not None:
        try:
            cluster.close(timeout=30)
        except Exception:  # a worker that is already gone
            pass


def run_campaign(todo: list, out: str, client, bags: str, retries: int,
                 progress: Progress, grace_s: float = 60.0,
                 heartbeat_s: float = 30.0) -> dict:
    """Submit every case of ``todo`` and write each result as it arrives.

    Returns ``{case id: result}`` of the cases that finished (interrupted ones excluded).
    A stop signal writes ``<out>/.stop`` and waits up to ``grace_s`` for the runs in
    flight to stop cleanly.
    """
    from distributed import Future
    nonce = f'{os.getpid()}-{time.time_ns()}'
    by_key: dict[str, dict] = {}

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
        key = f'vswt-case-{case["id"]}-{nonce}'
        by_key[key] = case
        futures.append(client.submit(run_case, case, os.path.abspath(out), bags, key=key,
                                     pure=False, retries=retries))
    results: dict[str, dict] = {}
    pending = set(futures)
    last_beat = time.monotonic()
    stop_deadline = None
    while pending:
        if children.stop_requested() and stop_deadline is None:
            with open(os.path.join(out, STOP_FILE), 'w', encoding='utf-8') as f:
                f.write(f'stopped by {children.signal_name(children.stop_signal() or 2)}\n')
            print(f'vswt campaign: stopped by '
                  f'{children.signal_name(children.stop_signal() or 2)}: no further case '
                  f'starts; stopping the runs in flight (up to {grace_s:g} s)',
                  file=sys.stderr, flush=True)
            stop_deadline = time.monotonic() + grace_s
        if stop_deadline is not None and time.monotonic() > stop_deadline:
            break
        finished = [f for f in pending if f.done()]
        for fut in finished:
            pending.discard(fut)
            case = by_key[fut.key]
            try:
                result = fut.result()
            except Exception as exc:  # the task raised or its workers kept dying
                result = {'id': case['id'], 'dir': case['dir'], 'status': 'failed',
                          'exit_code': None, 'wall_time_s': 0.0,
                          'reason': f'{type(exc).__name__}: {str(exc)[:300]}'}
            # after a stop, a case that did not finish on its own is not a result: the
            # stop reached its run (or its start), and --resume runs it again
            if result['status'] == 'interrupted' or (
                    children.stop_requested() and result['status'] not in FINAL_STATUSES):
                progress.running.discard(case['id'])
                continue
            result['case'] = case
            write_json_atomic(os.path.join(out, case['dir'], 'result.json'), result)
            results[case['id']] = result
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


# ------------------------------------------------------------------------- the report
def _get(metrics: dict, key: str):
    value = metrics
    for part in key.split('.'):
        if not isinstance(value, dict):
            return None
        value = value.get(part)
    return value


def _num(value) -> float:
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) \
        else math.nan


def summarise(manifest: dict, results: dict) -> dict:
    """Compute the per-bin and per-controller figures from the stored results.

    The math is :mod:`campaign_stats` (ROS-free). Returns ``{'bins': [...],
    'controllers': [...], 'probabilities': {...}, ...}``: per
    (controller, speed) the combined channel statistics over the completed seeds and the
    DELs combined by damage; per controller the AEP over the bins it ran (the Weibull of
    the wind class, k = ``weibull_shape``) and the lifetime tower and shaft DELs.
    """
    d = manifest['campaign']
    speeds = [float(v) for v in d['mean_speeds']]
    edges = cs.bin_edges(speeds, d['cut_in'], d['cut_out'])
    v_ave = cs.CLASS_MEAN_SPEED_MPS[d['wind_class']]
    probs = cs.bin_probabilities(edges, v_ave, d['weibull_shape'])
    prob = dict(zip(speeds, probs.tolist()))
    cases = manifest['cases']
    ctrls = list(dict.fromkeys(c['controller'] for c in cases))
    bins = []
    for ctrl in ctrls:
        for v in speeds:
            group = [c for c in cases if c['controller'] == ctrl and c['mean_speed'] == v]
            if not group:
                continue
            res = [results.get(c['id']) for c in group]
            ok = [r for r in res if r and r['status'] == 'completed' and r.get('metrics')]
            row = {'controller': ctrl, 'mean_speed': v, 'region': group[0]['region'],
                   'probability': prob[v], 'runs': len(group), 'completed': len(ok),
                   'failed': sum(1 for r in res if r and r['status'] != 'completed'),
                   'missing': sum(1 for r in res if r is None)}
            for name, _ in CHANNELS:
                row[name] = cs.combine_channel_stats(
                    [r['channels'][name] for r in ok if r.get('channels')])
            for key, m_key, out_key in (
                    ('loads_after_transient.tower_base_del_Nm',
                     'loads_after_transient.tower_del_wohler_exponent', 'tower_del_Nm'),
                    ('loads_after_transient.shaft_del_Nm',
                     'loads_after_transient.shaft_del_wohler_exponent', 'shaft_del_Nm')):
                m = _num(_get(ok[0]['metrics'], m_key)) if ok else 4.0
                row[out_key] = cs.combine_dels([_num(_get(r['metrics'], key)) for r in ok],
                                               m)
                row[out_key.replace('_Nm', '_wohler_exponent')] = m
            row['rms_error_capped_reference_after_transient'] = (
                _mean([_num(r['metrics'].get('rms_error_capped_reference_after_transient'))
                       for r in ok]))
            bins.append(row)
    controllers = []
    for ctrl in ctrls:
        rows = [b for b in bins if b['controller'] == ctrl]
        p = [b['probability'] for b in rows]
        power = [b['electrical_power']['mean'] for b in rows]
        covered = [b['probability'] for b in rows if math.isfinite(b['electrical_power']['mean'])]
        entry = {'controller': ctrl, 'bins': len(rows),
                 'bins_with_data': len(covered), 'bins_in_campaign': len(speeds),
                 'coverage': float(sum(covered)),
                 'aep_MWh': cs.annual_energy_kwh(p, power) / 1000.0}
        for key in ('tower_del_Nm', 'shaft_del_Nm'):
            m = rows[0][key.replace('_Nm', '_wohler_exponent')] if rows else 4.0
            entry[f'lifetime_{key}'] = cs.lifetime_del(
                p, [b[key] for b in rows], m, lifetime_years=d['lifetime_years'])
        controllers.append(entry)
    return {'bins': bins, 'controllers': controllers,
            'probabilities': {f'{v:g}': pv for v, pv in prob.items()},
            'bin_edges_mps': edges.tolist(), 'class_mean_speed_mps': v_ave,
            'coverage': float(probs.sum())}


def _mean(values) -> float:
    vals = [v for v in values if math.isfinite(v)]
    return sum(vals) / len(vals) if vals else math.nan


CASE_COLUMNS = (
    ('rms_error_capped_reference_after_transient', 'rms_error_capped_after_transient_rad_s'),
    ('max_rotor_speed', 'max_rotor_speed_rad_s'),
    ('max_electrical_power', 'max_electrical_power_W'),
    ('loads_after_transient.tower_base_del_Nm', 'tower_del_after_transient_Nm'),
    ('loads_after_transient.shaft_del_Nm', 'shaft_del_after_transient_Nm'),
    ('loads_after_transient.pitch_travel_deg', 'pitch_travel_after_transient_deg'),
    ('loads_after_transient.mean_power_W', 'mean_power_after_transient_W'),
    ('loads_after_transient.energy_kWh', 'energy_after_transient_kWh'),
    ('loads.tower_base_del_Nm', 'tower_del_whole_run_Nm'),
    ('loads.shaft_del_Nm', 'shaft_del_whole_run_Nm'),
)


def _csv_value(v):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return ''
    return repr(v) if isinstance(v, float) else v


def _write_csv(path: str, head: list, rows: list) -> None:
    tmp = f'{path}.tmp'
    with open(tmp, 'w', encoding='utf-8', newline='') as f:
        w = csv.writer(f)
        w.writerow(head)
        for r in rows:
            w.writerow([_csv_value(v) for v in r])
    os.replace(tmp, path)


def _md_table(head, rows) -> str:
    out = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    out += ['| ' + ' | '.join(str(c) for c in r) + ' |' for r in rows]
    return '\n'.join(out)


def _f(v, digits=3, scale=1.0) -> str:
    return '-' if v is None or not math.isfinite(v) else f'{v * scale:.{digits}f}'


def write_report(out: str, manifest: dict, results: dict, plots: bool = True,
                 wall_time_s: float | None = None) -> dict:
    """Write the tables, ``summary.md``, ``campaign.json`` and the plots; return the summary."""
    os.makedirs(os.path.join(out, 'results'), exist_ok=True)
    summary = summarise(manifest, results)
    cases = manifest['cases']
    head = ['id', 'controller', 'mean_speed_mps', 'seed_index', 'seed', 'region', 'variant',
            'status', 'reason', 'wall_time_s'] + [h for _, h in CASE_COLUMNS] + \
        [f'{name}_{stat}' for name, _ in CHANNELS for stat in ('mean', 'std', 'min', 'max')]
    rows = []
    for c in cases:
        r = results.get(c['id']) or {}
        m = r.get('metrics') or {}
        ch = r.get('channels') or {}
        rows.append([c['id'], c['controller'], c['mean_speed'], c['seed_index'], c['seed'],
                     c['region'], c['variant'], r.get('status', 'not run'),
                     r.get('reason', ''), r.get('wall_time_s')]
                    + [_get(m, k) for k, _ in CASE_COLUMNS]
                    + [(ch.get(name) or {}).get(stat) for name, _ in CHANNELS
                       for stat in ('mean', 'std', 'min', 'max')])
    _write_csv(os.path.join(out, 'results', 'cases.csv'), head, rows)
    bhead = ['controller', 'mean_speed_mps', 'region', 'probability', 'runs', 'completed',
             'failed', 'missing', 'tower_del_Nm', 'shaft_del_Nm',
             'rms_error_capped_after_transient_rad_s'] + \
        [f'{name}_{stat}' for name, _ in CHANNELS for stat in ('mean', 'std', 'min', 'max')]
    _write_csv(os.path.join(out, 'results', 'bins.csv'), bhead, [
        [b['controller'], b['mean_speed'], b['region'], b['probability'], b['runs'],
         b['completed'], b['failed'], b['missing'], b['tower_del_Nm'], b['shaft_del_Nm'],
         b['rms_error_capped_reference_after_transient']]
        + [b[name][stat] for name, _ in CHANNELS for stat in ('mean', 'std', 'min', 'max')]
        for b in summary['bins']])
    chead = ['controller', 'bins_with_data', 'bins_in_campaign', 'coverage', 'aep_MWh',
             'lifetime_tower_del_Nm', 'lifetime_shaft_del_Nm']
    _write_csv(os.path.join(out, 'results', 'controllers.csv'), chead,
               [[e[k] for k in chead] for e in summary['controllers']])

    d = manifest['campaign']
    n_done = sum(1 for r in results.values() if r['status'] == 'completed')
    n_missing = sum(1 for c in cases if c['id'] not in results)
    md = [f'# vswt campaign {manifest["name"]}', '',
          f'{len(cases)} cases: {len(d["mean_speeds"])} mean speeds x {d["seeds_per_speed"]} '
          f'seeds x controllers, {d["horizon"]:g} s each (statistics after t > '
          f'{d["transient"]:g} s), IEC NTM category {d["turbulence_class"]}, wind class '
          f'{d["wind_class"]} (Weibull k = {d["weibull_shape"]:g}, annual mean '
          f'{summary["class_mean_speed_mps"]:g} m/s); {n_done} completed, '
          f'{len(results) - n_done} failed or stopped, {n_missing} not run.', '',
          '## Per controller: AEP and lifetime DELs', '',
          _md_table(['controller', 'bins', 'coverage', 'AEP MWh', 'lifetime tower DEL MN m',
                     'lifetime shaft DEL MN m'],
                    [[e['controller'].upper(), f'{e["bins_with_data"]}/{e["bins_in_campaign"]}',
                      _f(e['coverage'], 3), _f(e['aep_MWh'], 0),
                      _f(e['lifetime_tower_del_Nm'], 2, 1e-6),
                      _f(e['lifetime_shaft_del_Nm'], 3, 1e-6)]
                     for e in summary['controllers']]), '',
          f'- AEP = sum_b p_b P_b 8766 h over the bins the controller ran; p_b from the '
          f'Weibull CDF over the bin edges {", ".join(f"{e:g}" for e in summary["bin_edges_mps"])}'
          f' m/s (coverage: the share of the year they represent, '
          f'{summary["coverage"]:.3f} for all bins).',
          f'- Lifetime DEL: {d["lifetime_years"]:g} years of the same distribution, '
          f'referenced to 1e7 cycles, m = 4; bins without data count as no damage '
          f'(docs/campaigns.md).', '',
          '## Per controller and speed bin (seeds combined)', '',
          _md_table(['controller', 'V m/s', 'p', 'runs ok', 'omega_r mean/std/max rad/s',
                     'P_e mean/std/max MW', 'pitch mean/max deg', 'T_g mean kN m',
                     'M_tb mean/max MN m', 'T_s mean/max MN m', 'tower DEL MN m',
                     'shaft DEL MN m'],
                    [[b['controller'].upper(), f'{b["mean_speed"]:g}', _f(b['probability'], 3),
                      f'{b["completed"]}/{b["runs"]}',
                      '/'.join(_f(b['rotor_speed'][s], 3) for s in ('mean', 'std', 'max')),
                      '/'.join(_f(b['electrical_power'][s], 2, 1e-6)
                               for s in ('mean', 'std', 'max')),
                      '/'.join(_f(b['pitch_deg'][s], 1) for s in ('mean', 'max')),
                      _f(b['generator_torque']['mean'], 1, 1e-3),
                      '/'.join(_f(b['tower_base_moment'][s], 2, 1e-6) for s in ('mean', 'max')),
                      '/'.join(_f(b['shaft_torque'][s], 3, 1e-6) for s in ('mean', 'max')),
                      _f(b['tower_del_Nm'], 3, 1e-6), _f(b['shaft_del_Nm'], 3, 1e-6)]
                     for b in summary['bins']]), '',
          '- Channel statistics pool every completed seed of the bin; DELs are combined by '
          'damage, (mean DEL^m)^(1/m), m = 4, 1 Hz equivalent cycles.', '']
    failed = [(c, results[c['id']]) for c in cases
              if c['id'] in results and results[c['id']]['status'] != 'completed']
    if failed:
        md += ['## Cases not completed', ''] + [
            f'- {case_label(c)}: {r["status"]}: {r.get("reason", "")}' for c, r in failed] + ['']
    written = []
    if plots:
        written = make_plots(out, summary)
        md += ['## Plots', ''] + [f'- {os.path.relpath(p, out)}' for p in written] + ['']
    with open(os.path.join(out, 'summary.md'), 'w', encoding='utf-8') as f:
        f.write('\n'.join(md))
    report = {'name': manifest['name'], 'campaign': d, 'cases': len(cases),
              'completed': n_done, 'not_completed': len(results) - n_done,
              'not_run': n_missing, 'summary': summary, 'plots': written}
    if wall_time_s is not None:
        report['wall_time_s'] = wall_time_s
    write_json_atomic(os.path.join(out, 'campaign.json'), report)
    return summary


def make_plots(out: str, summary: dict) -> list[str]:
    """Power curve with spread, DEL per bin, AEP against the lifetime tower DEL."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np

    from .compare import _COLORS
    plot_dir = os.path.join(out, 'plots')
    os.makedirs(plot_dir, exist_ok=True)
    written = []
    ctrls = [e['controller'] for e in summary['controllers']]

    def save(fig, name):
        path = os.path.join(plot_dir, name)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

    fig, ax = plt.subplots(figsize=(8, 5))
    for i, ctrl in enumerate(ctrls):
        rows = [b for b in summary['bins'] if b['controller'] == ctrl and b['completed']]
        if not rows:
            continue
        x = np.array([b['wind_speed']['mean'] for b in rows]) + 0.08 * (i - len(ctrls) / 2)
        p = np.array([b['electrical_power']['mean'] for b in rows]) / 1e6
        sd = np.array([b['electrical_power']['std'] for b in rows]) / 1e6
        lo = np.array([b['electrical_power']['min'] for b in rows]) / 1e6
        hi = np.array([b['electrical_power']['max'] for b in rows]) / 1e6
        color = _COLORS.get(ctrl)
        ax.errorbar(x, p, yerr=sd, fmt='o-', color=color, capsize=4, label=ctrl.upper())
        ax.vlines(x, lo, hi, color=color, lw=0.8, alpha=0.5)
    ax.set(xlabel='mean hub wind after the transient [m/s]', ylabel='P_e [MW]',
           title='Power curve: mean ± std (bars), min-max (thin lines), seeds pooled')
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save(fig, 'power_curve.png')

    speeds = sorted({b['mean_speed'] for b in summary['bins']})
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    width = 0.8 / max(1, len(ctrls))
    for ax, key, title in ((axes[0], 'tower_del_Nm', 'tower-base fore-aft DEL'),
                           (axes[1], 'shaft_del_Nm', 'shaft torque DEL')):
        for i, ctrl in enumerate(ctrls):
            vals = []
            for v in speeds:
                match = [b for b in summary['bins']
                         if b['mean_speed'] == v and b['controller'] == ctrl]
                vals.append(match[0][key] / 1e6 if match else float('nan'))
            ax.bar(np.arange(len(speeds)) + (i - (len(ctrls) - 1) / 2) * width, vals,
                   width, color=_COLORS.get(ctrl), label=ctrl.upper())
        ax.set_xticks(np.arange(len(speeds)), [f'{v:g} m/s' for v in speeds])
        ax.set(ylabel='DEL [MN m] (m = 4, 1 Hz, seeds combined)', title=title)
        ax.grid(alpha=0.3, axis='y')
    axes[0].legend(fontsize=8)
    save(fig, 'del_per_bin.png')

    fig, ax = plt.subplots(figsize=(6.5, 5))
    for e in summary['controllers']:
        if math.isfinite(e['aep_MWh']) and math.isfinite(e['lifetime_tower_del_Nm']):
            ax.plot(e['lifetime_tower_del_Nm'] / 1e6, e['aep_MWh'], 'o', ms=8,
                    color=_COLORS.get(e['controller']))
            ax.annotate(f'{e["controller"].upper()} ({e["bins_with_data"]}/'
                        f'{e["bins_in_campaign"]} bins)',
                        (e['lifetime_tower_del_Nm'] / 1e6, e['aep_MWh']),
                        textcoords='offset points', xytext=(6, 4), fontsize=8)
    ax.set(xlabel='lifetime tower-base DEL [MN m] (20 years, 1e7 cycles)',
           ylabel='AEP [MWh]', title='Energy against tower fatigue, per controller')
    ax.grid(alpha=0.3)
    save(fig, 'aep_vs_tower_del.png')
    return written


def load_stored(out: str) -> tuple[dict, dict]:
    """``(manifest, {id: result})`` of a campaign directory.

    Raises
    ------
    ConfigError
        If ``out`` holds no campaign manifest.
    """
    path = os.path.join(out, 'manifest.json')
    try:
        with open(path, encoding='utf-8') as f:
            manifest = json.load(f)
    except (OSError, ValueError):
        raise ConfigError(f'{out} holds no campaign (no readable manifest.json); give the '
                          f'--out directory of a `vswt campaign` run') from None
    results = {}
    for case in manifest['cases']:
        r = read_result(out, case)
        if r is not None:
            results[case['id']] = r
    return manifest, results


# ------------------------------------------------------------------------- command line
def register(subparsers) -> None:
    """Add the ``campaign`` subcommand."""
    p = subparsers.add_parser(
        'campaign', help='controller x wind speed x seed sweep on Dask, resumable, with '
                         'AEP and lifetime DELs (docs/campaigns.md)',
        description='Run every case of a campaign file (config/campaigns/*.yaml) on a '
                    'local or remote Dask cluster, each as its own composed run, and '
                    'write per-case, per-bin and per-controller tables, a Markdown summary '
                    'and plots.')
    p.add_argument('file', nargs='?', default=None,
                   help='campaign file, or a name in config/campaigns (e.g. smoke)')
    p.add_argument('--out', default=None,
                   help='campaign directory (default: runs/campaign-<name>-<time>); on a '
                        'cluster a file system every worker shares')
    where = p.add_mutually_exclusive_group()
    where.add_argument('--workers', type=int, default=None,
                       help='local worker processes, one case each at a time (default: the '
                            'number of cores)')
    where.add_argument('--scheduler', default=None, metavar='ADDRESS',
                       help='an existing Dask scheduler, e.g. tcp://head:8786')
    p.add_argument('--connect-timeout', type=float, default=10.0,
                   help='seconds to reach --scheduler before giving up (default 10)')
    p.add_argument('--resume', action='store_true',
                   help='run only the cases of --out without a result or whose result '
                        'failed')
    p.add_argument('--bags', choices=BAG_POLICIES, default='all',
                   help='bags kept under --out: all (default), failed (only of cases not '
                        'completed), none')
    p.add_argument('--stop-grace', type=float, default=60.0,
                   help='seconds the runs in flight get to stop after Ctrl-C (default 60)')
    p.add_argument('--report', default=None, metavar='DIR',
                   help='recompute the tables, summary and plots of a campaign directory '
                        'from its stored cases (runs nothing)')
    p.add_argument('--no-plots', action='store_true', help='skip the PNG figures')
    p.set_defaults(func=_cmd_campaign)


def _check_args(args) -> None:
    if args.report is not None:
        if args.file or args.resume or args.scheduler or args.workers is not None:
            raise ConfigError('--report DIR recomputes a finished campaign: give it alone '
                              '(no FILE, --resume, --workers or --scheduler)')
        return
    if args.file is None:
        raise ConfigError('give a campaign FILE (e.g. config/campaigns/smoke.yaml) or '
                          '--report DIR')
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f'--workers {args.workers} must be >= 1')
    if not args.connect_timeout > 0:
        raise ConfigError(f'--connect-timeout {args.connect_timeout:g} must be > 0 [s]')
    if not args.stop_grace > 0:
        raise ConfigError(f'--stop-grace {args.stop_grace:g} must be > 0 [s]')
    if args.resume and args.out is None:
        raise ConfigError('--resume needs --out DIR, the campaign directory to complete')


def _cmd_campaign(args) -> int:
    from vswt_common.turbine import load_turbine_parameters

    from .launch import make_output_dir
    _check_args(args)
    if args.report is not None:
        manifest, results = load_stored(args.report)
        write_report(args.report, manifest, results, plots=not args.no_plots)
        print(f'vswt campaign: report of {args.report} rewritten from {len(results)} stored '
              f'case results ({os.path.join(args.report, "summary.md")})')
        return 0
    campaign = load_campaign(args.file)
    turbine = load_turbine_parameters(find_config('turbine.yaml'))
    cases = expand(campaign, turbine)
    out = args.out or os.path.join(
        'runs', f'campaign-{campaign.name}-{time.strftime("%Y%m%d-%H%M%S")}')
    results: dict[str, dict] = {}
    if args.resume:
        if not os.path.isfile(os.path.join(out, 'manifest.json')):
            raise ConfigError(f'--resume: {out} holds no campaign (no manifest.json); run '
                              f'without --resume to start it')
        _, stored = load_stored(out)
        results = {c['id']: stored[c['id']] for c in cases if c['id'] in stored
                   and stored[c['id']]['status'] in FINAL_STATUSES}
    elif os.path.exists(out) and (not os.path.isdir(out) or os.listdir(out)):
        raise ConfigError(f'output directory {out} exists and is not empty; choose another '
                          f'--out, remove it, or add --resume to complete it')
    todo = [c for c in cases if c['id'] not in results]
    workers = args.workers or os.cpu_count() or 1
    client = cluster = None
    if todo:                               # before anything is created: bad address, exit 2
        client, cluster = connect(args.scheduler, workers, args.connect_timeout)
    try:
        make_output_dir(out)
        if os.path.exists(os.path.join(out, STOP_FILE)):
            os.unlink(os.path.join(out, STOP_FILE))
        manifest = {'name': campaign.name, 'file': campaign.path, 'campaign': campaign.data,
                    'scenario': campaign.scenario, 'cases': cases}
        write_json_atomic(os.path.join(out, 'manifest.json'), manifest)
        engine = ('nothing (no cluster started)' if not todo else
                  f'scheduler {args.scheduler}' if args.scheduler else
                  f'{workers} local worker process{"es" if workers > 1 else ""}')
        print(f'vswt campaign {campaign.name}: {len(cases)} cases, {len(results)} already '
              f'done, {len(todo)} to run on {engine}; output {out}', flush=True)
        t0 = time.monotonic()
        if todo:
            progress = Progress(len(todo), workers)
            with children.supervising():
                results.update(run_campaign(todo, out, client, args.bags,
                                            campaign.data['retries'], progress,
                                            grace_s=args.stop_grace))
    finally:
        if client is not None:
            _close(client, cluster)
    wall = time.monotonic() - t0
    stopped = children.stop_requested()
    ran = sum(1 for c in todo if c['id'] in results)
    print(f'vswt campaign: {ran} of {len(todo)} cases run in {wall:.1f} s', flush=True)
    if stopped:
        left = len(todo) - ran
        print(f'vswt campaign: stopped by {children.signal_name(children.stop_signal() or 2)}; '
              f'{left} case(s) not done (no result written; --resume runs them)',
              file=sys.stderr, flush=True)
        return children.stop_exit_code()
    write_report(out, manifest, results, plots=not args.no_plots, wall_time_s=wall)
    print(f'wrote {os.path.join(out, "summary.md")}, {os.path.join(out, "results")}/*.csv',
          flush=True)
    return 1 if any(r['status'] != 'completed' for r in results.values()) else 0

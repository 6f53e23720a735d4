"""``vswt campaign``: controller x wind speed x seed sweeps on Dask, resumable, with AEP and DELs.

A campaign file (``config/campaigns/<name>.yaml``, keys in :data:`CAMPAIGN_KEYS`) names
the controllers (built-in names, or a user's ``{name: NAME, cmd: COMMAND}``), the mean
wind speeds, the turbulence seeds (``seeds_per_speed``, derived from the campaign ``seed``,
or a list ``seeds``), the control-side winds (``wind_measurements``), the turbulence
category, the wind turbine class of the AEP, the horizon and transient, and a base
scenario with parameter overrides: an IEC 61400-1 DLC 1.2-style sweep. A scenario set of
``vswt compare --set`` is a campaign file, run by the same engine
(:func:`execute_campaign`).

* Expansion (:func:`expand`) is deterministic: one case per (mean speed, seed index,
  controller, control-side wind), in that order. The turbulence seed is derived from
  (campaign seed, mean speed, seed index), or listed, the same for every controller and
  wind (paired comparison), and a case's id is a hash of everything that decides its
  result (controller and its command, wind measurement, region, variant, speed, seed,
  horizon, period, transient, overrides, and the contents of the scenario and parameter
  files). ``manifest.json`` lists every case.
* Engine: ``dask.distributed``. ``--workers N`` starts a ``LocalCluster`` of N
  single-threaded worker processes (default: the number of cores, no dashboard);
  ``--scheduler ADDRESS`` uses an existing cluster. Each case runs in a worker as its own
  ``vswt run --composed`` child process (:func:`vswt_bringup.compare.execute`, the case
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

from vswt_analysis import campaign_stats as cs
from vswt_analysis.campaign_report import case_label, channel_stats, write_json_atomic
from vswt_common import schemas
from vswt_common.config import ConfigError, Param, find_config, read_yaml

from . import children

#: Keys of a campaign file: required ones first. The turbulence seeds are either derived
#: (``seeds_per_speed`` and the campaign ``seed``) or listed (``seeds``): exactly one of
#: ``seeds_per_speed`` and ``seeds``.
REQUIRED_KEYS = ('scenario', 'controllers', 'mean_speeds', 'horizon')
SEED_KEYS = ('seeds_per_speed', 'seeds')
OPTIONAL_KEYS = {
    'seeds_per_speed': None, 'seeds': None,
    'name': None, 'description': '', 'seed': 0, 'turbulence_class': 'B', 'wind_class': 'I',
    'wind_classes': None,
    'transient': 10.0, 'variant': 'corrected', 'uncertainty': False, 'overrides': {},
    'control_period': None, 'cut_in': None, 'cut_out': None,
    'lifetime_years': cs.LIFETIME_YEARS, 'weibull_shape': 2.0,
    'step_timeout': 120.0, 'retries': 1, 'wind_measurements': None, 'engine': 'core',
}
CAMPAIGN_KEYS = REQUIRED_KEYS + tuple(OPTIONAL_KEYS)

#: The typed keys of a campaign file, checked by :meth:`vswt_common.config.Param.check`
#: like a parameter file's values (a key left out, or null, takes its default above);
#: ``controllers``, ``seeds``, ``wind_measurements`` and ``overrides`` are structured and
#: checked on their own.
CAMPAIGN_PARAMS = (
    Param('scenario', 'str', None, 'base scenario (a path, or one under config/)'),
    Param('horizon', 'float', None, 'simulated time of each case', 's', 0.0, None, True),
    Param('mean_speeds', 'float_list', None, 'bin centres, increasing', 'm/s', 0.0, None,
          True),
    Param('name', 'str', '', 'campaign name (default: the file name)'),
    Param('description', 'str', '', 'what the campaign is'),
    Param('seeds_per_speed', 'int', 1, 'turbulence seeds per speed', '', 1.0),
    Param('seed', 'int', 0, 'campaign seed of the derived turbulence seeds', '', 0.0),
    Param('turbulence_class', 'str', 'B', 'IEC NTM category', choices=('A', 'B', 'C')),
    Param('wind_class', 'str', 'I', 'IEC wind turbine class of the AEP',
          choices=tuple(cs.CLASS_MEAN_SPEED_MPS)),
    Param('wind_classes', 'str_list', [], 'wind classes of the lifetime tables',
          choices=tuple(cs.CLASS_MEAN_SPEED_MPS)),
    Param('transient', 'float', 10.0, 'time left out of every statistic', 's', 0.0),
    Param('variant', 'str', 'corrected', "parameter variant of the paper's laws",
          choices=('literal', 'corrected')),
    Param('uncertainty', 'bool', False, 'friction and d(t) in the plant'),
    Param('control_period', 'float', 0.01, 'control period', 's', 0.0, 1.0, True),
    Param('cut_in', 'float', 3.0, 'lower outer bin edge', 'm/s', 0.0),
    Param('cut_out', 'float', 25.0, 'upper outer bin edge', 'm/s', 0.0, None, True),
    Param('lifetime_years', 'float', cs.LIFETIME_YEARS, 'design life of the lifetime DELs',
          'years', 0.0, None, True),
    Param('weibull_shape', 'float', 2.0, 'k of the Weibull distribution', '', 0.0, None, True),
    Param('step_timeout', 'float', 120.0, "a run's step timeout", 's', 0.0, None, True),
    Param('retries', 'int', 1, 'reruns after a step or discovery timeout', '', 0.0),
    Param('engine', 'str', 'core', "where the built-in laws' cases run",
          choices=('graph', 'core')),
)
#: Statuses of a case that are its final result (``--resume`` does not run it again):
#: ``completed``, and ``stopped`` (the plant stopped the run with a recorded fault, which a
#: rerun repeats step for step).
FINAL_STATUSES = ('completed', 'stopped')
STOP_FILE = '.stop'
#: The wind the plant feels when a campaign's files do not say (``wind.plant_wind``), part of
#: every case's id.
PLANT_WIND_DEFAULT = next(p.default for p in schemas.WIND if p.name == 'plant_wind')
BAG_POLICIES = ('all', 'failed', 'none')
#: Most cases a campaign may expand to (DLC 1.1 has 990).
MAX_CASES = 20_000



# ------------------------------------------------------------------------- campaign file
@dataclass
class Campaign:
    """A campaign file, checked; ``data`` holds every key with its default filled in."""

    path: str
    data: dict
    scenario: str                               # absolute path of the base scenario
    controllers: dict = field(default_factory=dict)   # region -> [names]
    commands: dict = field(default_factory=dict)      # a user's controller: name -> command

    @property
    def name(self) -> str:
        """The ``name`` key, else the file's base name."""
        return self.data['name'] or os.path.splitext(os.path.basename(self.path))[0]


def _fail(path: str, text: str) -> ConfigError:
    return ConfigError(f'{path}: {text}')


def available_campaigns() -> list[str]:
    """Return the names of the campaign files in config/campaigns (empty if none)."""
    try:
        folder = os.path.dirname(find_config(os.path.join('campaigns', 'smoke.yaml')))
    except ConfigError:
        return []
    return sorted(f[:-5] for f in os.listdir(folder) if f.endswith('.yaml'))


def load_campaign(path: str, what: str = 'campaign') -> Campaign:
    """Read and check a campaign file (a path, or a name in ``config/campaigns/``).

    ``what`` names the file in the error of an unknown name (``vswt compare --set``: a
    scenario set, which is a campaign file).

    Raises
    ------
    ConfigError
        One line naming the file, the problem and the fix: unknown or missing keys, an
        unknown controller, an empty speed list, a seed count below 1, ...
    """
    path = os.fspath(path)
    if not os.path.exists(path) and os.sep not in path and not path.endswith('.yaml'):
        try:
            path = find_config(os.path.join('campaigns', f'{path}.yaml'))
        except ConfigError:
            raise ConfigError(f'unknown {what} {path!r}: no such file and no '
                              f'config/campaigns/{path}.yaml; choose one of: '
                              f'{", ".join(available_campaigns()) or "(none)"}') from None
    data = read_yaml(path, 'campaign file')   # one line: unreadable, not UTF-8, not YAML
    if not isinstance(data, dict):
        raise _fail(path, f'expected a mapping with {", ".join(REQUIRED_KEYS)}')
    unknown = sorted(map(str, set(data) - set(CAMPAIGN_KEYS)))
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if unknown or missing:
        raise _fail(path, '; '.join(
            ([f'unknown key(s) {", ".join(unknown)}'] if unknown else [])
            + ([f'missing key(s) {", ".join(missing)}'] if missing else []))
            + f' (a campaign has {", ".join(CAMPAIGN_KEYS)})')
    full = {**OPTIONAL_KEYS, **data}
    # the values of a campaign file are checked as a parameter file's (config.Param): one
    # validation style, one error form ("FILE: key = value is invalid: must be ...")
    for param in CAMPAIGN_PARAMS:
        if full.get(param.name) is not None:
            full[param.name] = param.check(full[param.name], path)
    speeds = full['mean_speeds']
    if not speeds:
        raise _fail(path, 'mean_speeds is empty: list at least one mean wind speed [m/s], '
                          'e.g. [8.0, 14.0]')
    if sorted(set(speeds)) != speeds:
        raise _fail(path, f'mean_speeds must increase strictly, got {speeds!r}')
    if (full['seeds_per_speed'] is None) == (full['seeds'] is None):
        raise _fail(path, ('give either seeds_per_speed (seeds derived from the campaign '
                           'seed) or seeds (a list), not both' if full['seeds'] is not None
                           else 'missing seeds_per_speed or seeds: give a seed count per '
                                'speed (seeds_per_speed: 3) or the seeds (seeds: [1, 2, 3])'))
    if full['seeds'] is not None:
        listed = full['seeds']
        problem = seed_list_problem(listed)
        if problem:
            raise _fail(path, f'{problem}, got {listed!r}')
        if 'seed' in data:
            raise _fail(path, 'seed (the campaign seed) derives the seeds of seeds_per_speed; '
                              'with a list of seeds drop it')
    try:
        full['wind_measurements'] = wind_measurement_list(full['wind_measurements'])
    except ConfigError as exc:
        raise _fail(path, f'wind_measurements: {exc}') from None
    if full['transient'] >= full['horizon']:
        raise _fail(path, f'transient = {full["transient"]:g} is invalid: must be in '
                          f'[0, horizon = {full["horizon"]:g}) [s]')
    classes = full['wind_classes']
    if classes is None:
        full['wind_classes'] = [full['wind_class']]
    elif not classes or len(set(classes)) != len(classes):
        raise _fail(path, f'wind_classes = {classes!r} is invalid: must be a list of distinct '
                          f'wind classes I, II, III (e.g. [I, II, III])')
    elif 'wind_class' in data and data['wind_class'] != classes[0]:
        raise _fail(path, f'wind_class {data["wind_class"]!r} is not the first of '
                          f'wind_classes {classes!r}: give one of the two')
    else:
        full['wind_class'] = classes[0]
    if not isinstance(full['overrides'], dict) or not all(
            isinstance(v, dict) for v in full['overrides'].values()):
        raise _fail(path, 'overrides must map node sections to parameters, e.g. '
                          '{plant: {substeps: 4}}')
    try:
        cs.bin_edges([float(v) for v in speeds], full['cut_in'], full['cut_out'])
    except ValueError as exc:
        raise _fail(path, f'{exc}; fix cut_in / cut_out') from None

    by_region, commands = _controllers(path, full['controllers'])
    try:
        scenario = find_config(full['scenario'])
    except ConfigError:
        raise _fail(path, f'scenario {full["scenario"]!r} not found (a path, or one under '
                          f'config/, e.g. scenarios/turbulent.yaml)') from None
    profile = scenario_profile(scenario)
    if profile != 'turbulence':
        raise _fail(path, f'scenario {full["scenario"]!r} has wind profile {profile!r}: a '
                          f'campaign sets the mean speed and seed of IEC turbulence, so its '
                          f'base scenario needs profile: turbulence (e.g. '
                          f'scenarios/turbulent.yaml)')
    return Campaign(path=os.path.abspath(path), data=full, scenario=os.path.abspath(scenario),
                    controllers={2: by_region['region2'], 3: by_region['region3']},
                    commands=commands)


def wind_measurement_list(values) -> list[str] | None:
    """``values`` (a list, or None: the scenario's) as control-side wind names, checked.

    YAML reads an unquoted ``true`` as a boolean: it is the mode ``true``.

    Raises
    ------
    ConfigError
        For an empty list or an unknown name (the message names the choices).
    """
    from vswt_common.schemas import WIND_MEASUREMENTS
    if values is None:
        return None
    if not isinstance(values, list) or not values:
        raise ConfigError(f'give a non-empty list of {", ".join(WIND_MEASUREMENTS)}, '
                          f'got {values!r}')
    names = ['true' if v is True else str(v) for v in values]
    bad = [n for n in names if n not in WIND_MEASUREMENTS]
    if bad:
        raise ConfigError(f'unknown {", ".join(bad)}; choose from {", ".join(WIND_MEASUREMENTS)}')
    return list(dict.fromkeys(names))


def resolve_command(name: str, cmd, where: str) -> str:
    """Check a user controller's command line; make its relative file paths absolute.

    Each word of ``cmd`` that names an existing file relative to the current directory
    (where ``vswt`` runs: the repository root) becomes an absolute path, so that a
    worker started elsewhere finds it. The program (first word) must be on PATH or a file.

    Raises
    ------
    ConfigError
        One line: an empty or unparsable command, or a program that is not found.
    """
    import shlex
    if not isinstance(cmd, str) or not cmd.strip():
        raise ConfigError(f'{where}: controller {name}: cmd is missing or empty; give the '
                          f'command that starts your node, e.g. {{name: {name}, cmd: '
                          f'"python3 examples/swtc_controller.py"}}')
    try:
        words = shlex.split(cmd)
    except ValueError as exc:
        raise ConfigError(f'{where}: controller {name}: cmd {cmd!r}: {exc}; quote it like '
                          f'a shell command') from None
    words = [os.path.abspath(w) if not os.path.isabs(w) and not w.startswith('-')
             and os.path.isfile(w) else w for w in words]
    if shutil.which(words[0]) is None and not os.path.isfile(words[0]):
        raise ConfigError(f'{where}: controller {name}: program {words[0]!r} of cmd {cmd!r} '
                          f'is not found (not on PATH, no such file); fix the command')
    return shlex.join(words)


def _controllers(path: str, ctrls) -> tuple[dict, dict]:
    """``({region2: [names], region3: [names]}, {name: command})`` of ``controllers``."""
    from vswt_common import schemas
    if isinstance(ctrls, list):
        by_region = {'region2': list(ctrls), 'region3': list(ctrls)}
    elif isinstance(ctrls, dict) and set(ctrls) <= {'region2', 'region3'} and ctrls and all(
            isinstance(v, list) or v is None for v in ctrls.values()):
        by_region = {r: list(ctrls.get(r) or []) for r in ('region2', 'region3')}
    else:
        raise _fail(path, 'controllers must be a list of controller names, or map region2 '
                          'and region3 to lists')
    commands: dict[str, str] = {}
    for region, entries in by_region.items():
        names = []
        for entry in entries:
            if isinstance(entry, dict):
                name = entry.get('name')
                extra = sorted(set(entry) - {'name', 'cmd'})
                if not isinstance(name, str) or not name.isidentifier() or extra:
                    raise _fail(path, f'controllers.{region}: {entry!r}: a user controller '
                                      f'is {{name: NAME, cmd: "COMMAND"}} (NAME a plain word)')
                if name in schemas.CONTROLLERS or name == schemas.EXTERNAL:
                    raise _fail(path, f'controllers.{region}: {name} is a built-in name; '
                                      f'give your controller another name')
                cmd = resolve_command(name, entry.get('cmd'), path)
                if commands.setdefault(name, cmd) != cmd:
                    raise _fail(path, f'controller {name} is given two commands; give one')
                entry = name
            elif not isinstance(entry, str):
                raise _fail(path, f'controllers.{region}: {entry!r} is not a controller name')
            names.append(entry)
        by_region[region] = names
    names = [c for r in by_region.values() for c in r]
    if not names:
        raise _fail(path, 'controllers is empty: name at least one, e.g. [rosco]')
    if schemas.EXTERNAL in names:
        raise _fail(path, 'controller external waits for a node started by hand, which a '
                          'campaign cannot do; name its command: {name: mine, cmd: "..."}')
    bad = sorted({str(c) for c in names if c not in schemas.CONTROLLERS and c not in commands})
    if bad:
        raise _fail(path, f'unknown controller(s) {", ".join(bad)}; choose from '
                          f'{", ".join(schemas.CONTROLLERS)}, or give your own as '
                          f'{{name: NAME, cmd: "COMMAND"}}')
    from .compare import controller_availability
    for c in dict.fromkeys(names):
        if c in commands:
            continue
        ok, why = controller_availability(c)
        if not ok:
            raise _fail(path, f'controller {c} cannot run here: {why}')
    return by_region, commands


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


def expand(campaign: Campaign, turbine, extra_files=(), composed: bool = True,
           engine: str | None = None) -> list[dict]:
    """Every case of the campaign, in a fixed order: speed, seed index, controller, wind.

    Each case is a plain dict (what a worker gets): ``id``, ``dir`` (relative to
    ``--out``), controller (and the command of a user's one), control-side wind
    measurement, its ``label`` (``controller``, or ``controller/wind measurement`` when
    the campaign has several), region, variant, mean speed, seed index and seed, and what
    the run needs (scenario, parameter files, overrides, horizon, period, ...).
    ``extra_files`` are parameter files after the variant files (part of the id);
    ``composed=False`` runs each case through the distributed graph (the same bags).
    ``engine`` (default: the file's ``engine``, ``core`` unless it says ``graph``) runs the
    built-in laws' cases in the core engine; a user's command always runs on the graph.
    The engine is not part of a case's id: both give the same numbers, bit for bit.
    """
    from vswt_analysis.scenario_set import region_of
    from vswt_analysis.table2 import REFERENCE_CONTROLLERS, REFERENCE_VARIANT
    from vswt_common.schemas_controllers import REQUIRED_OBSERVERS

    from .compare import scenario_period, variant_files
    d = campaign.data
    period = d['control_period'] or scenario_period(campaign.scenario)
    modes = d['wind_measurements'] or [scenario_wind_measurement(campaign.scenario)]
    count = len(d['seeds']) if d['seeds'] is not None else d['seeds_per_speed']
    most = len(d['mean_speeds']) * count * len(modes) * \
        max(map(len, campaign.controllers.values()))
    if most > MAX_CASES:
        raise ConfigError(f'{campaign.path}: up to {most} cases (speeds x seeds x controllers x '
                          f'control-side winds), more than {MAX_CASES}; split the campaign')
    scenario_digest = _file_digest(campaign.scenario)
    engine = engine or d['engine']
    cases = []
    files_of: dict = {}                      # (variant, nodes, region) -> parameter files
    for v in [float(x) for x in d['mean_speeds']]:
        region = region_of(v, turbine)
        seeds: dict = {}
        count = len(d['seeds']) if d['seeds'] is not None else d['seeds_per_speed']
        for index in range(count):
            seed = d['seeds'][index] if d['seeds'] is not None else \
                turbulence_seed(d['seed'], v, index)
            if seeds.setdefault((v, seed), index) != index:
                raise ConfigError(f'{campaign.path}: seeds {seeds[(v, seed)]} and {index} at '
                                  f'{v:g} m/s collide; choose another campaign seed')
            for ctrl in campaign.controllers[region]:
                cmd = campaign.commands.get(ctrl)
                variant = REFERENCE_VARIANT if ctrl in REFERENCE_CONTROLLERS else d['variant']
                nodes = [] if cmd else [ctrl] + list(REQUIRED_OBSERVERS.get(ctrl, ()))
                key = (variant, tuple(nodes), region)
                if key not in files_of:      # a full-range law's file is written each call
                    files_of[key] = variant_files(variant, nodes, region)
                files = files_of[key] + list(extra_files)
                for mode in modes:
                    identity = {
                        'controller': ctrl, 'region': region, 'variant': variant,
                        'uncertainty': d['uncertainty'], 'mean_speed': v, 'seed': seed,
                        'turbulence_class': d['turbulence_class'], 'horizon': d['horizon'],
                        'control_period': period, 'transient': d['transient'],
                        'overrides': d['overrides'], 'scenario': scenario_digest,
                        'params_files': [_file_digest(f) for f in files],
                        'wind_measurement': mode, 'controller_cmd': cmd,
                        # the plant's wind when the files do not say (results stored
                        # under the hub point's default are not resumed as the new ones)
                        'plant_wind_default': PLANT_WIND_DEFAULT}
                    digest = hashlib.sha256(json.dumps(identity, sort_keys=True).encode())
                    cid = digest.hexdigest()[:16]
                    cases.append({
                        'id': cid,
                        'dir': f'cases/v{v:05.2f}_s{seed}_{ctrl}_{mode}_{cid[:8]}',
                        'controller': ctrl, 'controller_cmd': cmd, 'wind_measurement': mode,
                        'label': ctrl if len(modes) == 1 else f'{ctrl}/{mode}',
                        'region': region, 'variant': variant,
                        'uncertainty': d['uncertainty'], 'mean_speed': v, 'seed_index': index,
                        'seed': seed, 'turbulence_class': d['turbulence_class'],
                        'horizon': d['horizon'], 'control_period': period,
                        'transient': d['transient'], 'overrides': d['overrides'],
                        'scenario': campaign.scenario, 'params_files': files,
                        'step_timeout': d['step_timeout'], 'retries': d['retries'],
                        'composed': composed, 'engine': 'graph' if cmd else engine})
    return cases


def seed_list_problem(seeds) -> str | None:
    """Return what is wrong with a list of turbulence seeds, or None if nothing is.

    The one rule of a campaign file's ``seeds:`` and of ``--seeds``: a non-empty list of
    distinct integers >= 0.
    """
    if not isinstance(seeds, (list, tuple)) or not seeds or not all(
            isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in seeds):
        return 'seeds must be a non-empty list of integers >= 0'
    if len(set(seeds)) != len(seeds):
        return 'seeds must differ from each other'
    return None


def scenario_profile(scenario: str) -> str:
    """Return the wind profile of a scenario (its ``wind`` section, else the default)."""
    from vswt_common import schemas
    from vswt_common.config import load_params_file
    params = load_params_file(scenario)
    for section in ('wind', '/wind', '/**'):
        value = params.sections.get(section, {}).get('profile')
        if value is not None:
            return str(value)
    return str(next(p.default for p in schemas.schema_for('wind') if p.name == 'profile'))


def scenario_wind_measurement(scenario: str) -> str:
    """Return the scenario's control-side wind (its ``vswt`` section, else the default)."""
    from vswt_common import schemas
    from vswt_common.config import load_params_file
    params = load_params_file(scenario)
    for section in ('vswt', '/vswt'):
        value = params.sections.get(section, {}).get('wind_measurement')
        if value is not None:
            return 'true' if value is True else str(value)
    return next(p.default for p in schemas.LAUNCHER if p.name == 'wind_measurement')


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


def _watch_stop(stop_path: str, finished: threading.Event, poll_s: float) -> None:
    while not finished.wait(poll_s):
        if os.path.exists(stop_path):
            children.request_stop()
            return


def run_case(case: dict, out: str, bags: str = 'all', stop_poll_s: float = 0.5) -> dict:
    """Run one case in this (worker) process; return its result (a JSON-able dict).

    The run is :func:`vswt_bringup.compare.execute`: a core-engine case in this process,
    a graph case in a child process, ``vswt run --composed`` (or ``vswt run`` with the
    case's ``composed`` false; parent-death signal, own ROS domain), each writing into
    ``<out>/<case dir>/run``. A graph case's bag is decoded here; the result holds the
    metrics of ``vswt compare`` (tracking, loads whole run
    and after the transient), the statistics of
    :data:`vswt_analysis.campaign_report.CHANNELS` after the transient and the 1-s means
    of hub wind and power of the set's power curve (``plot``).
    ``<out>/.stop`` appearing stops the run as Ctrl-C would (status ``interrupted``).
    ``bags``: ``none`` deletes every bag after its analysis, ``failed`` keeps only those
    of cases not completed.
    """
    from vswt_analysis.cases import Case
    from vswt_analysis.plots import plot_data
    from vswt_common.turbine import load_turbine_parameters

    from .compare import execute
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
             mean_speed=case['mean_speed'], seed=case['seed'],
             controller_cmd=case.get('controller_cmd'),
             wind_measurement=case.get('wind_measurement'))
    c.out = os.path.join(case_dir, 'run')
    finished = threading.Event()
    watcher = threading.Thread(target=_watch_stop, args=(stop_path, finished, stop_poll_s),
                               daemon=True)
    watcher.start()
    try:
        execute(c, case['scenario'], case['horizon'], [params], turbine, case['transient'],
                lambda _case: None, case['step_timeout'], case['retries'],
                composed=case.get('composed', True), child=True,
                wind_measurement=case.get('wind_measurement'),
                engine=case.get('engine', 'graph'),
                bag={'all': 'always', 'failed': 'failed', 'none': 'never'}[bags])
    finally:
        finished.set()
        watcher.join()
    channels = plot = None
    if c.series is not None:
        try:
            channels = channel_stats(c.series, turbine, case['transient'])
        except Exception as exc:  # a bag without a channel leaves the case without them
            c.reason = (c.reason + '; ' if c.reason else '') + f'channels not computed: {exc}'
        points = plot_data(c)
        plot = None if points is None else {k: [float(x) for x in v]
                                            for k, v in points.items()}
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
            'metrics': c.metrics, 'channels': channels, 'plot': plot}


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
            engine = case.get('engine', 'graph')
            print(f'{self.command}: [{n}/{self.total}] {case_label(case)} {result["status"]}'
                  f' in {result.get("wall_time_s", 0.0):.1f} s ({engine}){why} | {self.line()}',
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


def run_campaign(todo: list, out: str, client, bags: str, retries: int,
                 progress: Progress, grace_s: float = 60.0,
                 heartbeat_s: float = 30.0, command: str = 'vswt campaign') -> dict:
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
                progress.dropped(case['id'])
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


@dataclass
class Outcome:
    """What :func:`execute_campaign` did: the manifest, every result, and how it ended."""

    manifest: dict
    results: dict                 # case id -> result (stored before, and run now)
    todo: list                    # the cases run now
    ran: int                      # of them, how many finished with a result
    wall_s: float
    stopped: bool


def execute_campaign(name: str, cases: list, out: str, *, scheduler: str | None,
                     workers: int, connect_timeout_s: float, resume: bool, bags: str,
                     retries: int, stop_grace_s: float, manifest_extra: dict,
                     command: str = 'vswt campaign') -> Outcome:
    """Run ``cases`` on Dask into ``out``: the one engine of ``vswt campaign`` and ``--set``.

    ``resume`` keeps the stored results of ``out`` whose status is final (the other cases
    run); without it ``out`` must not exist or be empty. Nothing is created before the
    cluster is reached (an unreachable scheduler is a :class:`ConfigError`). Writes
    ``manifest.json`` (``manifest_extra`` plus the cases) and each case's
    ``result.json`` as it arrives; prints the progress (``command`` names the lines).

    Raises
    ------
    ConfigError
        ``--resume`` on a directory without a manifest, a non-empty ``out`` without it, or
        a scheduler that cannot be reached.
    """
    from vswt_analysis.campaign_report import load_stored, scan_results

    from .launch import make_output_dir
    results: dict[str, dict] = {}
    if resume:
        if not os.path.isfile(os.path.join(out, 'manifest.json')):
            raise ConfigError(f'--resume: {out} holds no campaign (no manifest.json); run '
                              f'without --resume to start it')
        _, stored = load_stored(out)
        if any(c['id'] not in stored for c in cases):
            # also the results of an earlier, other selection (--seeds, --wind-measurement)
            stored = {**scan_results(out), **stored}
        for c in cases:
            r = stored.get(c['id'])
            if r is not None and r['status'] in FINAL_STATUSES:
                results[c['id']] = r
                c['dir'] = r.get('dir') or c['dir']     # where the manifest finds it
    elif os.path.exists(out) and (not os.path.isdir(out) or os.listdir(out)):
        raise ConfigError(f'output directory {out} exists and is not empty; choose another '
                          f'--out, remove it, or add --resume to complete it')
    todo = [c for c in cases if c['id'] not in results]
    client = cluster = None
    if todo:                               # before anything is created: bad address, exit 2
        client, cluster = connect(scheduler, workers, connect_timeout_s)
    t0 = time.monotonic()
    try:
        make_output_dir(out)
        if os.path.exists(os.path.join(out, STOP_FILE)):
            os.unlink(os.path.join(out, STOP_FILE))
        manifest = {**manifest_extra, 'cases': cases}
        write_json_atomic(os.path.join(out, 'manifest.json'), manifest)
        engine = ('nothing (no cluster started)' if not todo else
                  f'scheduler {scheduler}' if scheduler else
                  f'{workers} local worker process{"es" if workers > 1 else ""}')
        print(f'{command} {name}: {len(cases)} cases, {len(results)} already '
              f'done, {len(todo)} to run on {engine}; output {out}', flush=True)
        t0 = time.monotonic()
        if todo:
            progress = Progress(len(todo), workers, command=command)
            with children.supervising():
                results.update(run_campaign(todo, out, client, bags, retries, progress,
                                            grace_s=stop_grace_s, command=command))
    finally:
        if client is not None:
            close(client, cluster)
    wall = time.monotonic() - t0
    ran = sum(1 for c in todo if c['id'] in results)
    print(f'{command}: {ran} of {len(todo)} cases run in {wall:.1f} s', flush=True)
    stopped = children.stop_requested()
    if stopped:
        print(f'{command}: stopped by {children.signal_name(children.stop_signal() or 2)}; '
              f'{len(todo) - ran} case(s) not done (no result written; --resume runs them)',
              file=sys.stderr, flush=True)
    return Outcome(manifest, results, todo, ran, wall, stopped)

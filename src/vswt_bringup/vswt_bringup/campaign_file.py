"""A campaign file (``config/campaigns/<name>.yaml``): read, checked, and selected from.

The keys are :data:`CAMPAIGN_KEYS`; the typed ones are checked as a parameter file's values
(:data:`CAMPAIGN_PARAMS`, :class:`vswt_common.config.Param`), the structured ones
(``controllers``, ``seeds``, ``wind_measurements``, ``overrides``) on their own. Every
problem is one line naming the file, the problem and the fix (:class:`ConfigError`).
:func:`select` puts ``--seeds`` and ``--wind-measurement`` (:func:`wind_measurement_arg`,
:func:`check_seeds`) in place of the file's. The cases of a campaign are
:mod:`vswt_bringup.campaign_spec`.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass, field
from typing import Any

from vswt_analysis import campaign_stats as cs
from vswt_common.config import ConfigError, Param, find_config, key_text, read_mapping

from .campaign_select import (  # noqa: F401  (the selection, importable from here too)
    check_seeds,
    seed_list_problem,
    select,
    wind_measurement_arg,
    wind_measurement_list,
)
from .campaign_user import USER_ENTRY_KEYS, check_variant, user_options

#: Keys of a campaign file: required ones first. The turbulence seeds are either derived
#: (``seeds_per_speed`` and the campaign ``seed``) or listed (``seeds``): exactly one of
#: ``seeds_per_speed`` and ``seeds``.
REQUIRED_KEYS = ('scenario', 'controllers', 'mean_speeds', 'horizon')
SEED_KEYS = ('seeds_per_speed', 'seeds')
OPTIONAL_KEYS: dict[str, Any] = {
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
BAG_POLICIES = ('all', 'failed', 'none')


@dataclass
class Campaign:
    """A campaign file, checked; ``data`` holds every key with its default filled in."""

    path: str
    data: dict
    scenario: str                               # absolute path of the base scenario
    controllers: dict = field(default_factory=dict)   # region -> [names]
    commands: dict = field(default_factory=dict)      # a user's controller: name -> command
    #: a user's controller: name -> its entry's node, observers and variant files
    user_options: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        """The ``name`` key, else the file's base name."""
        return self.data['name'] or os.path.splitext(os.path.basename(self.path))[0]


#: What a required key gives, for the error of one left out or null.
_REQUIRED_TEXT = {
    'scenario': 'scenario, the base scenario (a path, or one under config/, e.g. '
                'scenarios/turbulent.yaml)',
    'controllers': 'controllers, a list of controller names (e.g. [rosco, qft])',
    'mean_speeds': 'mean_speeds, the bin centres [m/s] (e.g. [8.0, 14.0])',
    'horizon': 'horizon, the simulated time of each case [s] (e.g. 600.0)',
}


def _fail(path: str, text: str) -> ConfigError:
    return ConfigError(f'{path}: {text}')


def _overrides_problem(value: Any, where: str) -> str | None:
    """Return what is wrong in ``overrides`` (or a mapping or value in it), or None.

    Node sections and parameter names are strings (nested mappings are dotted names, as
    in a parameter file); values are what a parameter file holds: numbers, booleans,
    strings and lists of them.
    """
    if isinstance(value, dict):
        for key, item in value.items():
            if not isinstance(key, str):
                return (f'{where}: the name {key!r} is not a string; name a node section or '
                        f'a parameter (quote it)')
            problem = _overrides_problem(item, f'{where}.{key}')
            if problem:
                return problem
        return None
    if isinstance(value, list):
        for item in value:
            if isinstance(item, (dict, list)):
                return (f'{where} = {value!r} is invalid: a parameter\'s list holds numbers, '
                        f'booleans or strings')
            problem = _overrides_problem(item, where)
            if problem:
                return problem
        return None
    if value is None or isinstance(value, (bool, int, float, str)):
        return None
    return (f'{where} = {value!r} is invalid: give a number, boolean, string or list '
            f'(a {type(value).__name__} is no parameter value)')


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
    data = read_mapping(path, 'campaign file', REQUIRED_KEYS, CAMPAIGN_KEYS, 'a campaign')
    # a key given as null is a key left out: an optional one takes its default, a required
    # one is missing
    data = {k: v for k, v in data.items() if v is not None}
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if missing:
        raise _fail(path, f'{", ".join(missing)} {"is" if len(missing) == 1 else "are"} '
                          f'null; give {"; ".join(_REQUIRED_TEXT[k] for k in missing)}')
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
    problem = _overrides_problem(full['overrides'], 'overrides')
    if problem:
        raise _fail(path, problem)
    try:
        cs.bin_edges([float(v) for v in speeds], full['cut_in'], full['cut_out'])
    except ValueError as exc:
        raise _fail(path, f'{exc}; fix cut_in / cut_out') from None

    by_region, commands, user = _controllers(path, full['controllers'])
    check_variant(path, user, full['variant'])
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
                    commands=commands, user_options=user)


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


def _controllers(path: str, ctrls) -> tuple[dict, dict, dict]:
    """``({region2: [names], ...}, {name: command}, {name: options})`` of ``controllers``."""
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
    options: dict[str, dict] = {}
    for region, entries in by_region.items():
        names = []
        for entry in entries:
            if isinstance(entry, dict):
                name = entry.get('name')
                extra = sorted(map(str, set(entry) - set(USER_ENTRY_KEYS)))
                if not isinstance(name, str) or not name.isidentifier() or extra:
                    raise _fail(path, f'controllers.{region}: {entry!r}: a user controller '
                                      f'is {{name: NAME, cmd: "COMMAND"}} (NAME a plain word; '
                                      f'optional: node, observers, variants)')
                if name in schemas.CONTROLLERS or name == schemas.EXTERNAL:
                    raise _fail(path, f'controllers.{region}: {name} is a built-in name; '
                                      f'give your controller another name')
                cmd = resolve_command(name, entry.get('cmd'), path)
                if commands.setdefault(name, cmd) != cmd:
                    raise _fail(path, f'controller {name} is given two commands; give one')
                opts = user_options(path, name, entry)
                if options.setdefault(name, opts) != opts:
                    raise _fail(path, f'controller {name} is given twice, differently; give '
                                      f'one entry')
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
    bad = sorted({key_text(c) for c in names
                  if c not in schemas.CONTROLLERS and c not in commands})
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
    return by_region, commands, options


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

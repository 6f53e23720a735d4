"""A ``vswt tune`` file: the law, its free parameters, the training cases and the goals.

A tuning file (``config/tuning/<name>.yaml``, keys in :data:`TUNING_KEYS`, docs/tuning.md)
names a built-in controller (or a user's, ``{name, cmd, node}``: its gains are ROS
parameters of its node; it runs on the graph), which of its parameters are free and
over which ranges (from their ``param()`` declarations unless the file narrows them; a
user's node: the file's), the training cases (a
reduced campaign file: mean speeds, seeds, horizon, transient, control-side wind), the
objectives (:data:`OBJECTIVES`), the constraints (:data:`CONSTRAINTS`), the sampler and
its seed. :func:`load_tuning` checks all of it; each problem is one line.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any, TypeGuard

import yaml

from vswt_common.config import ConfigError, find_config, key_text, read_mapping

#: Keys of a tuning file (required first).
REQUIRED_KEYS = ('controller', 'parameters', 'cases', 'objectives')
OPTIONAL_KEYS: dict[str, Any] = {
    'name': None, 'description': '', 'region': 2, 'variant': 'corrected', 'constraints': {},
    'sampler': None, 'seed': 0, 'trials': 50}
TUNING_KEYS = REQUIRED_KEYS + tuple(OPTIONAL_KEYS)

#: Keys of ``cases`` (a reduced campaign file's; docs/campaigns.md).
CASE_KEYS = ('scenario', 'mean_speeds', 'seeds', 'horizon', 'transient', 'turbulence_class',
             'wind_class', 'wind_measurements', 'weibull_shape', 'lifetime_years',
             'uncertainty', 'control_period', 'step_timeout', 'retries', 'cut_in', 'cut_out')

#: Objectives: name -> (what it is, unit). Each is computed from the trial's campaign.
OBJECTIVES = {
    'tracking_rms': ('RMS of omega_r - min(lambda_opt v / R, omega_rated) after the '
                     'transient, mean over the bins weighted by their probability', 'rad/s'),
    'aep': ('annual energy production over the bins of the wind class', 'MWh'),
    'lifetime_tower_del': ('lifetime tower-base fore-aft DEL (m = 4, 1e7 cycles)', 'N m'),
    'lifetime_shaft_del': ('lifetime low-speed shaft torque DEL (m = 4, 1e7 cycles)', 'N m'),
    'pitch_travel': ('mean pitch travel per case after the transient', 'deg'),
}

#: Constraints: name -> (what it is, unit); each is feasible when its value <= its limit.
CONSTRAINTS = {
    'max_rotor_speed_ratio': ('largest omega_r of any case over the rated rotor speed', '-'),
    'time_above_rated_power_s': ('largest time of any case with P_e > 1.1 P_nom after the '
                                 'transient', 's'),
}

#: The samplers: ``tpe`` (one or several objectives), ``nsga2`` (several), ``random``.
SAMPLERS = ('tpe', 'nsga2', 'random')

#: The paper's laws that are one region's law (the region set by the file's ``region``).
SINGLE_REGION_LAWS = ('swtc', 'pi', 'qft', 'smc', 'qsmc')

#: The keys of a user's controller in a tuning file: a campaign's user entry
#: (docs/campaigns.md) whose ``node`` is required (the section its gains are written to).
USER_KEYS = ('name', 'cmd', 'node', 'observers')

#: ROSCO's tuning inputs a ROSCO study may free (config/rosco/tuning.yaml's
#: ``controller_params``): the pitch and torque loops' natural frequency and damping.
ROSCO_KNOBS = ('omega_pc', 'zeta_pc', 'omega_vs', 'zeta_vs')


@dataclass(frozen=True)
class FreeParameter:
    """One free parameter: its ROS name and search range (log scale where asked)."""

    name: str
    low: float
    high: float
    log: bool = False
    integer: bool = False


@dataclass(frozen=True)
class TuningSpec:
    """A validated tuning file."""

    path: str
    name: str
    description: str
    controller: str
    region: int
    variant: str
    free: tuple[FreeParameter, ...]
    cases: dict
    objectives: tuple[tuple[str, str], ...]          # (name, 'minimize' | 'maximize')
    constraints: dict = field(default_factory=dict)  # name -> limit
    sampler: str = 'tpe'
    seed: int = 0
    trials: int = 50
    #: A user's controller: its campaign entry ``{name, cmd, node, observers}``; None for
    #: a built-in law or ROSCO.
    user: dict | None = None

    @property
    def section(self) -> str:
        """Return the node section the trial's values are written to."""
        return self.user['node'] if self.user else self.controller


def _fail(path: str, text: str) -> ConfigError:
    return ConfigError(f'{path}: {text}')


def number_ok(value: object) -> TypeGuard[float]:
    """Return True for a finite int or float (not a bool)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and \
        math.isfinite(value)


def load_tuning(path: str) -> TuningSpec:
    """Read and check a tuning file (a path, or a name in ``config/tuning``).

    Raises
    ------
    ConfigError
        One line naming the file, the key and the fix.
    """
    if not os.path.isfile(path):
        try:
            path = find_config(os.path.join('tuning', f'{path}.yaml'))
        except ConfigError:
            raise ConfigError(f'tuning file {path!r} not found: give a path or a name in '
                              f'config/tuning (e.g. qsmc)') from None
    data = read_mapping(path, 'tuning file', REQUIRED_KEYS, TUNING_KEYS, 'a tuning file')
    d = {**OPTIONAL_KEYS, **data}
    from vswt_common import schemas
    ctrl = d['controller']
    user = None
    if isinstance(ctrl, dict):
        user = _user_controller(path, ctrl)
        ctrl = user['name']
    elif ctrl not in schemas.CONTROLLERS or ctrl in ('openloop', schemas.EXTERNAL):
        raise _fail(path, f'controller {ctrl!r}: tune one of '
                          f'{", ".join(c for c in schemas.CONTROLLERS if c != "openloop")}, '
                          f'or your own as {{name: NAME, cmd: "COMMAND", node: NODE}}')
    if d['region'] not in (2, 3):
        raise _fail(path, f'region must be 2 or 3, got {d["region"]!r}')
    if d['variant'] not in ('literal', 'corrected'):
        raise _fail(path, f'variant must be literal or corrected, got {d["variant"]!r}')
    free = _free_parameters(path, None if user else ctrl, d['parameters'])
    objectives = _objectives(path, d['objectives'])
    constraints = d['constraints'] or {}
    if not isinstance(constraints, dict) or any(
            k not in CONSTRAINTS or not number_ok(v) for k, v in constraints.items()):
        raise _fail(path, f'constraints must map {", ".join(CONSTRAINTS)} to numbers (the '
                          f'largest value allowed), got {constraints!r}')
    sampler = d['sampler'] or ('tpe' if len(objectives) == 1 else 'nsga2')
    if sampler not in SAMPLERS:
        raise _fail(path, f'sampler must be one of {", ".join(SAMPLERS)}, got {sampler!r}')
    seed, trials = d['seed'], d['trials']
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise _fail(path, f'seed must be an integer >= 0, got {seed!r}')
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise _fail(path, f'trials must be an integer >= 1, got {trials!r}')
    cases = d['cases']
    if not isinstance(cases, dict) or 'seeds' not in cases or 'mean_speeds' not in cases:
        raise _fail(path, 'cases must be a mapping with at least mean_speeds and seeds '
                          '(and horizon, transient, scenario: a campaign file\'s keys)')
    bad = sorted(map(key_text, set(cases) - set(CASE_KEYS)))
    if bad:
        raise _fail(path, f'cases: unknown key(s) {", ".join(bad)} (cases may have '
                          f'{", ".join(CASE_KEYS)})')
    for key, example in (('mean_speeds', '[6.0, 8.0, 10.0]'), ('seeds', '[101, 102]')):
        if not isinstance(cases[key], list):
            raise _fail(path, f'cases.{key} = {cases[key]!r} is invalid: must be a list '
                              f'(e.g. {key}: {example})')
    name = d['name'] or os.path.splitext(os.path.basename(path))[0]
    spec = TuningSpec(os.path.abspath(path), str(name), str(d['description']), ctrl,
                      int(d['region']), d['variant'], free, dict(cases), objectives,
                      dict(constraints), sampler, seed, trials, user)
    load_trial_campaign(spec)
    return spec


def _user_controller(path: str, entry: dict) -> dict:
    """Check a user's controller entry ``{name, cmd, node[, observers]}``; return it."""
    from vswt_common import schemas
    bad = sorted(map(str, set(entry) - set(USER_KEYS)))
    name, node = entry.get('name'), entry.get('node')
    if bad or not (isinstance(name, str) and name.isidentifier()) or not (
            isinstance(node, str) and node.isidentifier()) or not entry.get('cmd'):
        raise _fail(path, f'controller {entry!r}: your own controller is {{name: NAME, cmd: '
                          f'"COMMAND", node: NODE}} (NODE: its node\'s name, whose parameters '
                          f'are tuned; optional: observers)')
    if name in schemas.CONTROLLERS or name == schemas.EXTERNAL:
        raise _fail(path, f'controller name {name} is a built-in name; give yours another')
    out = {'name': name, 'cmd': str(entry['cmd']), 'node': node}
    if entry.get('observers'):
        out['observers'] = entry['observers']
    return out


def _free_parameters(path: str, controller: str | None, given) -> tuple[FreeParameter, ...]:
    """Return the free parameters, ranges from ``param()`` unless the file narrows them.

    ``controller`` None: a user's node, whose declarations are not known before it runs:
    every range is the file's (a name the node does not declare fails its cases).
    """
    from vswt_common import schemas
    if not isinstance(given, dict) or not given:
        raise _fail(path, 'parameters must map the free parameters to their ranges, e.g. '
                          '{switching_gain: {low: 5, high: 50, log: true}}')
    declared = {} if controller in ('rosco', None) else {p.name: p for p in
                                                         schemas.schema_for(controller)}
    out = []
    for name, rng in given.items():
        label = key_text(name)        # the name as the messages print it (one line)
        rng = rng or {}
        if not isinstance(rng, dict) or set(rng) - {'low', 'high', 'log'}:
            raise _fail(path, f'parameters.{label}: give {{low: L, high: H, log: true|false}}')
        if controller == 'rosco':
            if name not in ROSCO_KNOBS:
                raise _fail(path, f'parameters.{label}: ROSCO is tuned through its loops: '
                                  f'{", ".join(ROSCO_KNOBS)}')
            low, high, integer = rng.get('low'), rng.get('high'), False
        elif controller is None:
            if not (isinstance(name, str) and all(w.isidentifier() for w in name.split('.'))):
                raise _fail(path, f'parameters.{label}: not a ROS parameter name')
            low, high, integer = rng.get('low'), rng.get('high'), False
        else:
            p = declared.get(name)
            if p is None or p.kind not in ('float', 'int'):
                numeric = sorted(n for n, q in declared.items() if q.kind in ('float', 'int'))
                raise _fail(path, f'parameters.{label}: not a numeric parameter of '
                                  f'{controller} (it has {", ".join(numeric)})')
            integer = p.kind == 'int'
            low = rng.get('low', p.minimum)
            high = rng.get('high', p.maximum)
            if p.minimum is not None and number_ok(low) and (
                    low < p.minimum or (p.exclusive_minimum and low <= p.minimum)):
                raise _fail(path, f'parameters.{label}: low {low} is outside its range '
                                  f'(> {p.minimum:g}' if p.exclusive_minimum else
                                  f'parameters.{label}: low {low} is below its minimum '
                                  f'{p.minimum:g}')
            if p.maximum is not None and number_ok(high) and high > p.maximum:
                raise _fail(path, f'parameters.{label}: high {high} is above its maximum '
                                  f'{p.maximum:g}')
        if not (number_ok(low) and number_ok(high)) or not low < high:
            raise _fail(path, f'parameters.{label}: needs a finite range low < high (its '
                              f'declaration gives none); add low: and high:')
        log = bool(rng.get('log', False))
        if log and low <= 0:
            raise _fail(path, f'parameters.{label}: a log range needs low > 0, got {low}')
        out.append(FreeParameter(str(name), float(low), float(high), log, integer))
    return tuple(out)


def _objectives(path: str, given) -> tuple[tuple[str, str], ...]:
    if isinstance(given, dict):
        given = [{k: v} for k, v in given.items()]
    if not isinstance(given, list) or not given:
        raise _fail(path, 'objectives must be a list like [{tracking_rms: minimize}, '
                          '{aep: maximize}]')
    out = []
    for item in given:
        if not isinstance(item, dict) or len(item) != 1:
            raise _fail(path, f'objectives: {item!r}: give one {{name: minimize|maximize}}')
        (name, direction), = item.items()
        if name not in OBJECTIVES or direction not in ('minimize', 'maximize'):
            raise _fail(path, f'objectives: {item!r}: name one of {", ".join(OBJECTIVES)}, '
                              f'direction minimize or maximize')
        out.append((name, direction))
    if len({n for n, _ in out}) != len(out):
        raise _fail(path, 'objectives: an objective is named twice')
    return tuple(out)


def trial_campaign_data(spec: TuningSpec) -> dict:
    """Return the campaign of every trial: the training cases, one controller, core engine."""
    c = spec.cases
    data = {'name': f'tune-{spec.name}',
            'scenario': c.get('scenario', 'scenarios/turbulent.yaml'),
            'controllers': [dict(spec.user) if spec.user else spec.controller],
            'mean_speeds': list(c['mean_speeds']),
            'seeds': list(c['seeds']), 'horizon': c.get('horizon', 600.0),
            'variant': spec.variant, 'engine': 'core'}
    for key in CASE_KEYS:
        if key in c and key not in data:
            data[key] = c[key]
    data.setdefault('transient', 10.0)
    return data


def load_trial_campaign(spec: TuningSpec, directory: str | None = None):
    """Write the trials' campaign file into ``directory`` and load it (its checks apply).

    ``directory`` None checks the file only: it is written to a temporary directory (never
    beside the tuning file, which may be an installed, read-only one).
    """
    import tempfile

    from .campaign import load_campaign
    with tempfile.TemporaryDirectory(prefix='vswt-tune-') as tmp:
        where = tmp if directory is None else directory
        os.makedirs(where, exist_ok=True)
        path = os.path.join(where, 'campaign.yaml')
        with open(path, 'w', encoding='utf-8') as f:
            yaml.safe_dump(trial_campaign_data(spec), f, sort_keys=False)
        try:
            campaign = load_campaign(path, what='tuning cases')
        except ConfigError as exc:
            raise ConfigError(f'{spec.path}: cases: {str(exc).split(": ", 1)[-1]}') from None
    if spec.controller in SINGLE_REGION_LAWS:
        from vswt_analysis.scenario_set import region_of
        from vswt_common.turbine import load_turbine_parameters
        turbine = load_turbine_parameters(find_config('turbine.yaml'))
        regions = {region_of(float(v), turbine) for v in campaign.data['mean_speeds']}
        if regions != {spec.region}:
            raise ConfigError(
                f'{spec.path}: {spec.controller} is tuned as its Region {spec.region} law '
                f'(region: {spec.region}), but cases.mean_speeds '
                f'{campaign.data["mean_speeds"]} fall in Region(s) '
                f'{", ".join(map(str, sorted(regions)))}; give speeds of that region '
                f'(rated wind: {turbine_rated_wind(turbine):.2f} m/s)')
    return campaign


def turbine_rated_wind(turbine) -> float:
    """Return the wind speed that divides Region II from Region III (campaign's rule)."""
    from vswt_plant.model import holdable_wind_range
    return float(holdable_wind_range(turbine)[0])



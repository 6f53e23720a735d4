"""A campaign's cases: what to run (:class:`CaseSpec`) and what came of it (:class:`CaseResult`).

* :func:`expand` is deterministic: one case per (mean speed, seed index, controller,
  control-side wind), in that order. The turbulence seed is derived from (campaign seed,
  mean speed, seed index), or listed, the same for every controller and wind (paired
  comparison), and a case's id is a hash of everything that decides its result (controller
  and its command, wind measurement, region, variant, speed, seed, horizon, period,
  transient, overrides, and the contents of the scenario and parameter files).
* A :class:`CaseSpec` is one entry of ``manifest.json`` (:meth:`CaseSpec.to_dict`,
  :meth:`CaseSpec.from_dict`); a :class:`CaseResult` is a case's ``result.json``
  (:meth:`CaseResult.to_dict` with the case beside it, :meth:`CaseResult.from_dict`). Both
  keep the keys these files have always had, so an earlier campaign directory resumes.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field, fields

from vswt_common import schemas
from vswt_common.config import ConfigError

from .campaign_file import Campaign, scenario_wind_measurement
from .campaign_user import user_overrides

#: Most cases a campaign may expand to (DLC 1.1 has 990).
MAX_CASES = 20_000

#: Statuses of a case that are its final result (``--resume`` does not run it again):
#: ``completed``, and ``stopped`` (the plant stopped the run with a recorded fault, which a
#: rerun repeats step for step).
FINAL_STATUSES = ('completed', 'stopped')
#: The wind the plant feels when a campaign's files do not say (``wind.plant_wind``), part of
#: every case's id.
PLANT_WIND_DEFAULT = next(p.default for p in schemas.WIND if p.name == 'plant_wind')


@dataclass(frozen=True)
class CaseSpec:
    """One case of a campaign: everything a worker needs to run it, nothing it produces.

    ``dir`` is relative to the campaign directory; ``label`` is ``controller``, or
    ``controller/wind measurement`` when the campaign has several control-side winds.
    ``composed`` false runs a graph case through the distributed graph (the same bags);
    ``engine`` is where it runs (``core`` or ``graph``; a user's command: always ``graph``).
    """

    id: str
    dir: str
    controller: str
    controller_cmd: str | None
    wind_measurement: str
    label: str
    region: int
    variant: str
    uncertainty: bool
    mean_speed: float
    seed_index: int
    seed: int
    turbulence_class: str
    horizon: float                          # [s]
    control_period: float                   # [s]
    transient: float                        # [s]
    overrides: dict
    scenario: str                           # absolute path
    params_files: tuple[str, ...]
    step_timeout: float                     # [s]
    retries: int
    composed: bool = True
    engine: str = 'graph'

    def to_dict(self) -> dict:
        """Return the case as its ``manifest.json`` entry (JSON types only)."""
        d = asdict(self)
        d['params_files'] = list(self.params_files)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> CaseSpec:
        """Read a manifest entry; keys an older manifest lacks take their defaults."""
        names = {f.name for f in fields(cls)}
        values = {k: v for k, v in d.items() if k in names}
        values.setdefault('controller_cmd', None)
        values.setdefault('wind_measurement', None)
        values.setdefault('label', d.get('controller'))
        values['params_files'] = tuple(values.get('params_files') or ())
        return cls(**values)


@dataclass(frozen=True)
class CaseResult:
    """What came of one case: its status and reason, the times and the numbers of its run.

    ``run_dir`` (relative to the campaign directory) is None for a case that never ran (the
    campaign stopped first, or its task failed); such a result has no summary or numbers.
    """

    id: str
    dir: str
    status: str
    reason: str = ''
    exit_code: int | None = None
    wall_time_s: float = 0.0
    host: str | None = None
    pid: int | None = None
    timed_out_attempts: tuple = ()
    run_dir: str | None = None
    summary: dict = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)
    channels: dict | None = None
    plot: dict | None = None

    def to_dict(self, case: CaseSpec | None = None) -> dict:
        """Return the result as its ``result.json`` (with ``case``'s entry when given)."""
        d: dict = {'id': self.id, 'dir': self.dir}
        if self.host is not None:
            d.update(host=self.host, pid=self.pid)
        d.update(status=self.status, exit_code=self.exit_code, reason=self.reason)
        if self.run_dir is not None:
            d.update(timed_out_attempts=list(self.timed_out_attempts),
                     wall_time_s=self.wall_time_s, run_dir=self.run_dir,
                     summary=self.summary, metrics=self.metrics, channels=self.channels,
                     plot=self.plot)
        else:
            d['wall_time_s'] = self.wall_time_s
        if case is not None:
            d['case'] = case.to_dict()
        return d

    @classmethod
    def from_dict(cls, d: dict) -> CaseResult:
        """Read a stored ``result.json`` (its ``case`` entry is the manifest's, left out)."""
        names = {f.name for f in fields(cls)}
        values = {k: v for k, v in d.items() if k in names}
        values['timed_out_attempts'] = tuple(values.get('timed_out_attempts') or ())
        for key, empty in (('reason', ''), ('summary', {}), ('metrics', {}),
                           ('wall_time_s', 0.0)):
            values[key] = values.get(key) or empty
        return cls(**values)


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
           engine: str | None = None) -> list[CaseSpec]:
    """Every case of the campaign, in a fixed order: speed, seed index, controller, wind.

    Each case is a :class:`CaseSpec` (what a worker gets): ``id``, ``dir`` (relative to
    ``--out``), controller (and the command of a user's one), control-side wind
    measurement, its ``label``, region, variant, mean speed, seed index and seed, and what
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
                # a user's controller: the observers and variant files its entry asks for
                user = campaign.user_options.get(ctrl, {}) if cmd else {}
                nodes = list(user.get('observers', ())) if cmd else \
                    [ctrl] + list(REQUIRED_OBSERVERS.get(ctrl, ()))
                key = (variant, tuple(nodes), region)
                if key not in files_of:      # a full-range law's file is written each call
                    files_of[key] = variant_files(variant, nodes, region)
                files = files_of[key] + list(user.get('variants', {}).get(variant, ())) + \
                    list(extra_files)
                overrides = user_overrides(d['overrides'], user)
                for mode in modes:
                    identity = {
                        'controller': ctrl, 'region': region, 'variant': variant,
                        'uncertainty': d['uncertainty'], 'mean_speed': v, 'seed': seed,
                        'turbulence_class': d['turbulence_class'], 'horizon': d['horizon'],
                        'control_period': period, 'transient': d['transient'],
                        'overrides': overrides, 'scenario': scenario_digest,
                        'params_files': [_file_digest(f) for f in files],
                        'wind_measurement': mode, 'controller_cmd': cmd,
                        # the plant's wind when the files do not say (results stored
                        # under the hub point's default are not resumed as the new ones)
                        'plant_wind_default': PLANT_WIND_DEFAULT}
                    digest = hashlib.sha256(json.dumps(identity, sort_keys=True).encode())
                    cid = digest.hexdigest()[:16]
                    cases.append(CaseSpec(
                        id=cid, dir=f'cases/v{v:05.2f}_s{seed}_{ctrl}_{mode}_{cid[:8]}',
                        controller=ctrl, controller_cmd=cmd, wind_measurement=mode,
                        label=ctrl if len(modes) == 1 else f'{ctrl}/{mode}',
                        region=region, variant=variant,
                        uncertainty=d['uncertainty'], mean_speed=v, seed_index=index,
                        seed=seed, turbulence_class=d['turbulence_class'],
                        horizon=d['horizon'], control_period=period,
                        transient=d['transient'], overrides=overrides,
                        scenario=campaign.scenario, params_files=tuple(files),
                        step_timeout=d['step_timeout'], retries=d['retries'],
                        composed=composed, engine='graph' if cmd else engine))
    return cases


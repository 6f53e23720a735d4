"""``vswt tune``: a law's gains tuned under turbulence by Optuna, each trial a campaign.

A tuning file (``config/tuning/<name>.yaml``, keys in :data:`TUNING_KEYS`) names a built-in
controller, which of its parameters are free and over which ranges, the training cases (a
reduced campaign: mean speeds, seeds, horizon, transient, control-side wind), the
objectives, the constraints and the sampler. Each trial:

1. asks the study (Optuna, its storage a journal file ``<out>/study.log``) for values;
2. writes them into a parameter file of the law's node (``<out>/trials/<n>/params.yaml``;
   for ROSCO: the loops' natural frequencies and damping through ROSCO's own tuning,
   :func:`vswt_controller.rosco_tune.tune_vswt`, into a DISCON.IN of the trial);
3. runs the training cases as a campaign (:func:`vswt_bringup.campaign.run_campaign`) on
   the Dask cluster, on the core engine: the same numbers as the graph, bit for bit;
4. computes the objectives and constraints from the campaign's tables
   (:func:`vswt_analysis.campaign_report.summarise`) and tells the study.

A case that fails or faults makes its trial infeasible (its reason in the trials table);
the study goes on. The sampler is re-created for every trial with a seed derived from the
file's ``seed`` and the trial's number, so a study is the same trial for trial whether it
ran in one go or was stopped and ``--resume``-d, and wherever its cases ran.
"""

from __future__ import annotations

import copy
import json
import math
import os
import shutil
import time

import yaml

from vswt_analysis.campaign_report import finite_mean, metric_value
from vswt_common.config import ConfigError, find_config

from . import children
from .tune_spec import TuningSpec, load_trial_campaign


# ------------------------------------------------------------------------ a trial
def trial_values(spec: TuningSpec, trial) -> dict:
    """Ask the trial for every free parameter's value."""
    out = {}
    for p in spec.free:
        if p.integer:
            out[p.name] = trial.suggest_int(p.name, int(math.ceil(p.low)), int(p.high),
                                            log=p.log)
        else:
            out[p.name] = trial.suggest_float(p.name, p.low, p.high, log=p.log)
    return out


def write_trial_params(spec: TuningSpec, values: dict, directory: str, turbine) -> str:
    """Write the parameter file that gives the law ``values``; return its path.

    For ROSCO the values are ROSCO's tuning inputs: its own tuning writes a DISCON.IN into
    ``directory`` and the file points the ``rosco`` node at it. For a user's controller
    the section is its node's (``node:``), which the graph passes to it.
    """
    os.makedirs(directory, exist_ok=True)
    if spec.controller == 'rosco':
        from vswt_controller.rosco_tune import tune_vswt
        with open(find_config('rosco/tuning.yaml'), encoding='utf-8') as f:
            tuning = yaml.safe_load(f)
        tuning = copy.deepcopy(tuning)
        tuning.setdefault('controller_params', {}).update(
            {k: float(v) for k, v in values.items()})
        discon = tune_vswt(turbine, tuning, directory)
        section = {'discon_file': os.path.abspath(discon)}
    else:
        section = dict(values)
    path = os.path.join(directory, 'params.yaml')
    with open(path, 'w', encoding='utf-8') as f:
        yaml.safe_dump({spec.section: {'ros__parameters': section}}, f, sort_keys=True)
    return path


def evaluate(spec: TuningSpec, manifest: dict, results: dict, turbine) -> dict:
    """Objectives, constraints, feasibility and reason of one trial's campaign results."""
    from vswt_analysis.campaign_report import summarise
    cases = manifest['cases']
    bad = [(c, results.get(c['id'])) for c in cases
           if (results.get(c['id']) or {}).get('status') != 'completed']
    reasons = [f'{c["mean_speed"]:g} m/s seed {c["seed"]}: '
               f'{(r or {}).get("status", "not run")}: {(r or {}).get("reason", "")}'.strip()
               for c, r in bad]
    summary = summarise(manifest, results)
    entry = summary['controllers'][0] if summary['controllers'] else {}
    bins = [b for b in summary['bins'] if b['completed']]
    weights = [b['probability'] for b in bins]
    ok = [results[c['id']] for c in cases
          if c['id'] in results and not _failed(results[c['id']])]
    values = {
        'tracking_rms': _weighted([b['rms_error_capped_reference_after_transient']
                                   for b in bins], weights),
        'aep': entry.get('aep_MWh', math.nan),
        'lifetime_tower_del': entry.get('lifetime_tower_del_Nm', math.nan),
        'lifetime_shaft_del': entry.get('lifetime_shaft_del_Nm', math.nan),
        'pitch_travel': finite_mean([_metric(r, 'loads_after_transient.pitch_travel_deg')
                                     for r in ok]),
    }
    measured = {
        'max_rotor_speed_ratio': max((_metric(r, 'max_rotor_speed') for r in ok),
                                     default=math.nan) / turbine.rated_rotor_speed,
        'time_above_rated_power_s': max((_metric(
            r, 'loads_after_transient.time_above_rated_power_s') for r in ok),
                                        default=math.nan),
    }
    violations = {k: measured[k] - limit for k, limit in spec.constraints.items()}
    for k, v in violations.items():
        if not v <= 0:
            reasons.append(f'{k} = {measured[k]:.4g} > {spec.constraints[k]:g}')
    objective_values = [values[n] for n, _ in spec.objectives]
    if not all(math.isfinite(v) for v in objective_values):
        reasons.append('an objective could not be computed (no completed case)')
    return {'values': dict(zip([n for n, _ in spec.objectives], objective_values, strict=False)),
            'not_completed': len(bad), 'all_values': values, 'measured': measured,
            'violations': violations, 'feasible': not reasons, 'reason': '; '.join(reasons)}


def _failed(result: dict) -> bool:
    return result.get('status') != 'completed'


def _metric(result: dict, key: str) -> float:
    """Return the finite number at dotted ``key`` of a result's metrics, else NaN."""
    value = metric_value(result.get('metrics') or {}, key)
    return value if math.isfinite(value) else math.nan


def _weighted(values, weights) -> float:
    pairs = [(v, w) for v, w in zip(values, weights, strict=False) if math.isfinite(v) and w > 0]
    total = sum(w for _, w in pairs)
    return sum(v * w for v, w in pairs) / total if total > 0 else math.nan


# ------------------------------------------------------------------------ the study
def make_sampler(spec: TuningSpec, number: int):
    """Return the sampler of trial ``number``, seeded by the file's seed and the number."""
    import optuna
    seed = (spec.seed * 1_000_003 + number) % (2 ** 32)
    if spec.sampler == 'random':
        return optuna.samplers.RandomSampler(seed=seed)
    if spec.sampler == 'nsga2':
        return optuna.samplers.NSGAIISampler(seed=seed,
                                             population_size=max(4, min(20, spec.trials // 5)))
    return optuna.samplers.TPESampler(seed=seed,
                                      n_startup_trials=max(4, min(20, spec.trials // 5)),
                                      multivariate=True)


def open_study(spec: TuningSpec, out: str, resume: bool):
    """Create (or with ``resume`` load) the study in ``<out>/study.log``."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend
    from optuna.study import StudyDirection
    log = os.path.join(out, 'study.log')
    if resume and not os.path.isfile(log):
        raise ConfigError(f'--resume: {out} holds no study (no study.log); run without '
                          f'--resume to start it')
    from .launch import check_not_a_file
    check_not_a_file(out)
    if not resume and os.path.exists(out) and os.listdir(out):
        raise ConfigError(f'output directory {out} exists and is not empty; choose another '
                          f'--out, remove it, or add --resume to continue its study')
    os.makedirs(out, exist_ok=True)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = JournalStorage(JournalFileBackend(log))
    directions = [StudyDirection[d.upper()] for _, d in spec.objectives]
    study = optuna.create_study(study_name=spec.name, storage=storage, directions=directions,
                                sampler=make_sampler(spec, 0), load_if_exists=resume)
    if resume and list(study.directions) != directions:
        raise ConfigError(f'--resume: the study in {out} has other objectives than '
                          f'{spec.path}; use the file it was started with')
    for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        study.tell(t.number, state=optuna.trial.TrialState.FAIL)   # left by a hard stop
    return study


def run_study(spec: TuningSpec, out: str, *, scheduler: str | None, workers: int,
              connect_timeout_s: float, resume: bool, trials: int | None,
              timeout_s: float | None, stop_grace_s: float = 60.0) -> dict:
    """Run the study until it has ``trials`` finished trials (or the timeout, or a stop).

    Returns ``{'study': study, 'ran': n, 'stopped': bool, 'wall_s': s}``.
    """
    import optuna

    from vswt_common.turbine import load_turbine_parameters

    from .campaign import Progress, close, connect, expand, run_campaign
    target = trials or spec.trials
    study = open_study(spec, out, resume)
    turbine = load_turbine_parameters(find_config('turbine.yaml'))
    write_spec_copy(spec, out)
    finished = [t for t in study.get_trials(deepcopy=False)
                if t.state in (optuna.trial.TrialState.COMPLETE,)]
    print(f'vswt tune {spec.name}: {len(finished)} trial(s) done, {max(0, target - len(finished))} '
          f'to run; {len(spec.free)} free parameter(s) of {spec.controller}, objectives '
          f'{", ".join(f"{n} ({d})" for n, d in spec.objectives)}; output {out}', flush=True)
    if len(finished) >= target:
        return {'study': study, 'ran': 0, 'stopped': False, 'wall_s': 0.0}
    client, cluster = connect(scheduler, workers, connect_timeout_s)
    t0 = time.monotonic()
    ran = 0
    stopped = False
    try:
        with children.supervising():
            while len(finished) < target:
                if children.stop_requested():
                    stopped = True
                    break
                if timeout_s is not None and time.monotonic() - t0 > timeout_s:
                    print(f'vswt tune: --timeout {timeout_s:g} s reached', flush=True)
                    break
                number = len(study.get_trials(deepcopy=False))
                study.sampler = make_sampler(spec, number)
                trial = study.ask()
                values = trial_values(spec, trial)
                tdir = os.path.join(out, 'trials', f'{trial.number:04d}')
                if os.path.isdir(tdir):
                    shutil.rmtree(tdir)
                t_trial = time.monotonic()
                try:
                    params = write_trial_params(spec, values, tdir, turbine)
                except Exception as exc:  # ROSCO's tuning refusing the loop settings
                    reason = f'{type(exc).__name__}: {str(exc)[:200]}'
                    trial.set_user_attr('reason', reason)
                    trial.set_user_attr('feasible', False)
                    study.tell(trial, state=optuna.trial.TrialState.FAIL)
                    _line(trial.number, values, None, reason)
                    continue
                campaign = load_trial_campaign(spec, tdir)
                cases = expand(campaign, turbine, extra_files=[params])
                manifest = {'name': campaign.name, 'campaign': campaign.data,
                            'cases': [c.to_dict() for c in cases]}
                with open(os.path.join(tdir, 'manifest.json'), 'w', encoding='utf-8') as f:
                    json.dump(manifest, f)
                progress = Progress(len(cases), workers, stream=_Quiet(),
                                    command='vswt tune')
                results = run_campaign(cases, tdir, client, 'none', campaign.data['retries'],
                                       progress, grace_s=stop_grace_s, command='vswt tune')
                if children.stop_requested():
                    trial.set_user_attr('reason', 'stopped')
                    study.tell(trial, state=optuna.trial.TrialState.FAIL)
                    stopped = True
                    break
                ev = evaluate(spec, manifest, {k: r.to_dict() for k, r in results.items()},
                              turbine)
                for key, value in constraint_values(spec, ev).items():
                    trial.set_constraint(key, value)     # feasible: every value <= 0
                trial.set_user_attr('feasible', ev['feasible'])
                trial.set_user_attr('reason', ev['reason'])
                trial.set_user_attr('measured', ev['measured'])
                trial.set_user_attr('all_values', ev['all_values'])
                trial.set_user_attr('wall_s', time.monotonic() - t_trial)
                vals = [ev['values'][n] for n, _ in spec.objectives]
                if all(math.isfinite(v) for v in vals):
                    study.tell(trial, vals)
                    finished.append(trial)
                else:
                    study.tell(trial, state=optuna.trial.TrialState.FAIL)
                ran += 1
                _line(trial.number, values, ev, ev['reason'])
    finally:
        close(client, cluster)
    return {'study': study, 'ran': ran, 'stopped': stopped, 'wall_s': time.monotonic() - t0}


def constraint_values(spec: TuningSpec, ev: dict) -> dict[str, float]:
    """Return the trial's constraint values for the sampler (each <= 0: satisfied).

    One per constraint of the file (its value minus its limit; 1.0 when it could not be
    measured), and ``cases_not_completed``, the count of cases that faulted or failed.
    """
    out = {k: (v if math.isfinite(v) else 1.0) for k, v in
           ((k, ev['violations'][k]) for k in spec.constraints)}
    out['cases_not_completed'] = float(ev['not_completed'])
    return out


class _Quiet:
    """A stream for the per-case progress lines of a trial (the trial prints one line)."""

    def write(self, _text):
        return 0

    def flush(self):
        return None


def _line(number: int, values: dict, ev: dict | None, reason: str) -> None:
    vals = ', '.join(f'{k} = {v:.4g}' for k, v in values.items())
    res = '' if ev is None else ', '.join(f'{k} {v:.4g}' for k, v in ev['values'].items())
    state = 'feasible' if ev is not None and ev['feasible'] else f'infeasible ({reason})'
    print(f'vswt tune: trial {number}: {vals} -> {res} {state}', flush=True)


def write_spec_copy(spec: TuningSpec, out: str) -> None:
    """Keep the tuning file beside its study (``tuning.yaml``)."""
    shutil.copyfile(spec.path, os.path.join(out, 'tuning.yaml'))


def stop_exit_code() -> int:
    """Exit code of a stopped study (128 + N), as the campaign's."""
    return children.stop_exit_code()


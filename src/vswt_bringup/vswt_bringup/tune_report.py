"""The outputs of a ``vswt tune`` study: trials table, Pareto front, chosen variant.

* ``trials.csv``: every trial, its state, feasibility and reason, objectives, parameters
  and the measured constraint figures;
* ``pareto.csv`` and ``pareto.png``: the feasible trials no other feasible trial
  dominates;
* ``tuned/<controller>.yaml``: the chosen trial's variant (:func:`chosen_trial`), a whole
  node section that ``vswt run --params`` and a campaign's ``params:`` take;
* ``tuning.json``: the counts, the front and the chosen trial.
"""

from __future__ import annotations

import json
import math
import os
import shutil

import yaml

from vswt_analysis.campaign_report import write_csv
from vswt_common.config import ConfigError

from .tune_spec import CONSTRAINTS, OBJECTIVES, TuningSpec


def trials_rows(spec: TuningSpec, study) -> tuple[list[str], list[list]]:
    """Return the trials table: number, state, feasibility, objectives, parameters."""
    head = (['number', 'state', 'feasible', 'reason', 'wall_s']
            + [n for n, _ in spec.objectives]
            + [f'param_{p.name}' for p in spec.free]
            + [f'measured_{k}' for k in CONSTRAINTS])
    rows = []
    for t in study.get_trials(deepcopy=False):
        values = t.values or [math.nan] * len(spec.objectives)
        measured = t.user_attrs.get('measured', {})
        rows.append([t.number, t.state.name, t.user_attrs.get('feasible', False),
                     t.user_attrs.get('reason', ''), t.user_attrs.get('wall_s')]
                    + list(values) + [t.params.get(p.name) for p in spec.free]
                    + [measured.get(k) for k in CONSTRAINTS])
    return head, rows


def pareto_front(spec: TuningSpec, study) -> list:
    """Return the feasible completed trials that no other feasible trial dominates."""
    import optuna
    done = [t for t in study.get_trials(deepcopy=False,
                                        states=(optuna.trial.TrialState.COMPLETE,))
            if t.user_attrs.get('feasible')]
    sign = [1.0 if d == 'minimize' else -1.0 for _, d in spec.objectives]

    def key(t):
        return [s * v for s, v in zip(sign, t.values, strict=False)]

    front = []
    for t in done:
        a = key(t)
        if not any(all(x <= y for x, y in zip(key(u), a,
                                              strict=False)) and key(u) != a for u in done):
            front.append(t)
    return sorted(front, key=lambda t: t.number)


def chosen_trial(spec: TuningSpec, front: list):
    """Return the trial the variant is written from.

    One objective: the best feasible trial. Several: the front's point nearest the utopia
    point once every objective is scaled to [0, 1] over the front (0: its best value on the
    front), by Euclidean distance; ties go to the lower trial number.
    """
    if not front:
        return None
    if len(spec.objectives) == 1:
        better = min if spec.objectives[0][1] == 'minimize' else max
        return better(front, key=lambda t: (t.values[0], t.number)
                      if better is min else (t.values[0], -t.number))
    sign = [1.0 if d == 'minimize' else -1.0 for _, d in spec.objectives]
    cols = list(zip(*[[s * v for s, v in zip(sign, t.values, strict=False)] for t in front],
                                             strict=False))
    lo = [min(c) for c in cols]
    span = [(max(c) - min(c)) or 1.0 for c in cols]

    def distance(t):
        return math.sqrt(sum(((s * v - lo[i]) / span[i]) ** 2
                             for i, (s, v) in enumerate(zip(sign, t.values, strict=False))))
    return min(front, key=lambda t: (distance(t), t.number))


def write_outputs(spec: TuningSpec, study, out: str, plots: bool = True,
                  trial: int | None = None) -> dict:
    """Write trials.csv, pareto.csv (+ pareto.png) and the chosen trial's variant file.

    ``trial`` N writes trial N's variant instead of the chosen one's (a completed trial,
    feasible or not: a point of the front picked by hand, or the one nearest to feasible
    when no trial is); ``tuning.json`` records which (``variant_trial``).

    Raises
    ------
    ConfigError
        ``trial`` is not a completed trial of the study.
    """
    head, rows = trials_rows(spec, study)
    write_csv(os.path.join(out, 'trials.csv'), head, rows)
    front = pareto_front(spec, study)
    phead = ['number'] + [n for n, _ in spec.objectives] + [f'param_{p.name}' for p in spec.free]
    write_csv(os.path.join(out, 'pareto.csv'), phead,
               [[t.number] + list(t.values) + [t.params.get(p.name) for p in spec.free]
                for t in front])
    chosen = chosen_trial(spec, front)
    variant = None
    picked = chosen
    if trial is not None:
        import optuna
        done = {t.number: t for t in study.get_trials(
            deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))}
        if trial not in done:
            raise ConfigError(f'--trial {trial}: not a completed trial of the study in {out} '
                              f'(completed: {len(done)}; see trials.csv)')
        picked = done[trial]
    if picked is not None:
        variant = write_variant(spec, picked, out)
    if plots and len(spec.objectives) >= 2:
        plot_front(spec, study, front, chosen, os.path.join(out, 'pareto.png'))
    info = {'name': spec.name, 'controller': spec.controller, 'trials': len(rows),
            'complete': sum(1 for r in rows if r[1] == 'COMPLETE'),
            'feasible': sum(1 for r in rows if r[2]), 'pareto': [t.number for t in front],
            'chosen': None if chosen is None else chosen.number,
            'chosen_values': None if chosen is None else dict(
                zip([n for n, _ in spec.objectives], chosen.values, strict=False)),
            'chosen_params': None if chosen is None else dict(chosen.params),
            'variant_file': variant,
            'variant_trial': None if picked is None else picked.number}
    with open(os.path.join(out, 'tuning.json'), 'w', encoding='utf-8') as f:
        json.dump(info, f, indent=1)
    return info


def write_variant(spec: TuningSpec, trial, out: str) -> str:
    """Write ``<out>/tuned/<controller>.yaml``: the variant's values with the trial's on top.

    It holds the whole node section (the base variant's files for the region, then the
    tuned values), so ``vswt run --params`` and a campaign's ``params:`` take it alone. For
    ROSCO it points at a copy of the trial's DISCON.IN under ``<out>/tuned/rosco``.
    """
    from .compare import variant_files
    tuned_dir = os.path.join(out, 'tuned')
    os.makedirs(tuned_dir, exist_ok=True)
    section: dict = {}
    if spec.controller == 'rosco':
        src = os.path.join(out, 'trials', f'{trial.number:04d}')
        dst = os.path.join(tuned_dir, 'rosco')
        if os.path.isdir(dst):
            shutil.rmtree(dst)
        shutil.copytree(src, dst, ignore=shutil.ignore_patterns('cases', '*.json', '*.yaml'))
        section['discon_file'] = os.path.abspath(os.path.join(dst, 'DISCON.IN'))
    elif spec.user:                  # a user's node: its own defaults, the tuned values
        section.update(trial.params)
    else:
        # flat (dotted) names, as the trial's values: a full-range law's file nests them
        from vswt_common.config import load_params_file
        for path in variant_files(spec.variant, [spec.controller], spec.region):
            section.update(load_params_file(path).sections.get(spec.controller, {}))
        section.update(trial.params)
    path = os.path.join(tuned_dir, f'{spec.controller}.yaml')
    with open(path, 'w', encoding='utf-8') as f:
        f.write(f'# vswt tune {spec.name}: trial {trial.number} of {spec.path}\n'
                f'# objectives: ' + ', '.join(f'{n} = {v:.6g}' for (n, _), v in
                                             zip(spec.objectives, trial.values,
                                                 strict=False)) + '\n')
        yaml.safe_dump({spec.section: {'ros__parameters': section}}, f, sort_keys=True)
    return path


def plot_front(spec: TuningSpec, study, front: list, chosen, path: str) -> None:
    """Plot the first two objectives of every trial, the front and the chosen one."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import optuna
    done = [t for t in study.get_trials(deepcopy=False,
                                        states=(optuna.trial.TrialState.COMPLETE,))]
    (n0, _), (n1, _) = spec.objectives[:2]
    fig, ax = plt.subplots(figsize=(7, 5))
    feas = [t for t in done if t.user_attrs.get('feasible')]
    infeas = [t for t in done if not t.user_attrs.get('feasible')]
    ax.plot([t.values[0] for t in infeas], [t.values[1] for t in infeas], 'x', color='0.6',
            label='infeasible')
    ax.plot([t.values[0] for t in feas], [t.values[1] for t in feas], 'o', ms=4, alpha=0.5,
            label='feasible')
    fr = sorted(front, key=lambda t: t.values[0])
    ax.plot([t.values[0] for t in fr], [t.values[1] for t in fr], 'o-', color='C3',
            label='Pareto front')
    if chosen is not None:
        ax.plot([chosen.values[0]], [chosen.values[1]], '*', ms=16, color='k',
                label=f'chosen (trial {chosen.number})')
    ax.set(xlabel=f'{n0} [{OBJECTIVES[n0][1]}]', ylabel=f'{n1} [{OBJECTIVES[n1][1]}]',
           title=f'vswt tune {spec.name}: {spec.controller}, {len(done)} trials')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

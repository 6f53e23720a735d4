"""``vswt table1``: the paper's Table 1 and Figs 7-12, reproduced through the node graph.

The scenario ``config/scenarios/table1.yaml`` (open loop u1 = u2 = 0.5 sin(0.5 t), plant
from [0.05, 0, ...], SMO from [0.06, 0.01, 0, ...], K = alpha = 0.1, NFDO with
Gamma = 2 x_hat + 0.5) is run twice through :func:`vswt_bringup.launch.run_scenario`:
without uncertainty and with it (``/** uncertainty: true``: friction (19) with
F_c = F_s = F_v = v_s = 0.001 and d(t) = 0.1 sin(0.5 t)). The two distributed runs go in
parallel, each with its own ROS domain; ``--composed`` runs them one after the other (a
composed run owns the process's rclpy context). ``--set NODE.PARAM=VALUE`` overrides a
scenario parameter in both runs (e.g. ``--set smo.injection=interpolated``), to compare
the choices docs/observers.md discusses through the same graph.

Every number and plot is computed afterwards from the recorded bags alone (topics
``/truth/plant_state``, ``/state_estimate``, ``/disturbance_estimate``, matched by header
stamp), so ``--analyze-only DIR`` reproduces them from a finished DIR:

* RMS of omega_r - omega_r_hat and of omega_g - omega_g_hat (the paper's Table 1 rows),
  and of ||T_Fd|| - ||T_hat_Fd|| (the error of the paper's Fig. 12; the paper gives no
  number for it), each over the whole run and after the start-up transient
  (t > ``--transient``, default min(10 s, horizon / 2));
* beside them the paper's values and the ratio ours / paper;
* PNG plots equivalent to Figs 7-12 (each with both cases).

Outputs in ``--out``: ``without_uncertainty/`` and ``with_uncertainty/`` (run directories:
bag, logs, summary), ``table1.json``, ``table1.md``, ``fig07_rotor_speed.png`` ...
``fig12_disturbance_error.png``.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

import numpy as np

from vswt_common import topics
from vswt_common.config import ConfigError
from vswt_common.state import STATE_NAMES

from .metrics import rms
from .series import load_run

#: The paper's Table 1 [rad/s]: row -> (without uncertainty, with uncertainty).
PAPER_TABLE1 = {
    'rotor_speed': (0.00017709, 0.00038772),
    'generator_speed': (1.3094, 3.3263),
}

CASES = (('without_uncertainty', False), ('with_uncertainty', True))
CASE_TITLE = {'without_uncertainty': 'without uncertainty',
              'with_uncertainty': 'with uncertainty'}

ROWS = (
    ('rotor_speed', 'Rotor speed estimation error omega_r - omega_r_hat', 'rad/s'),
    ('generator_speed', 'Generator speed estimation error omega_g - omega_g_hat', 'rad/s'),
    ('disturbance_norm', 'NFDO error ||T_Fd|| - ||T_hat_Fd||', 'state-derivative units'),
)

DEFAULT_TRANSIENT = 10.0

#: What is read from each topic (topic -> field -> width, as :func:`series.load_run` takes).
TABLE1_TOPICS = {
    topics.PLANT_STATE: {**{f: 1 for f in STATE_NAMES}, 'disturbance': 8},
    topics.STATE_ESTIMATE: {**{f: 1 for f in STATE_NAMES}, 'innovation': 1},
    topics.DISTURBANCE_ESTIMATE: {'disturbance': 8, 'norm': 1},
}


# -- reading the bag ---------------------------------------------------------------------------

def load_observer_series(bag_dir) -> dict:
    """Ground truth and both estimates from a bag, on their common stamps.

    Returns
    -------
    dict of ndarray
        ``time`` [s]; ``x`` and ``x_hat`` (N, 8); ``innovation`` (N,); ``t_fd`` and
        ``t_fd_hat`` (N, 8); ``t_fd_hat_norm`` (N,) as published.
    """
    series = load_run(bag_dir, TABLE1_TOPICS).series
    missing = [t for t, s in series.items() if not len(s)]
    if missing:
        raise ConfigError(f'{bag_dir}: no messages on {", ".join(missing)}; was the run made '
                          f'with the observers (vswt.observers: [smo, nfdo])?')
    truth = series[topics.PLANT_STATE]
    est = series[topics.STATE_ESTIMATE]
    dist = series[topics.DISTURBANCE_ESTIMATE]
    stamps = np.intersect1d(np.intersect1d(truth.stamps, est.stamps), dist.stamps)
    it = np.searchsorted(truth.stamps, stamps)
    ie = np.searchsorted(est.stamps, stamps)
    idist = np.searchsorted(dist.stamps, stamps)
    return {
        'time': np.array(stamps, dtype=float) * 1e-9,
        'x': np.column_stack([truth[f][it] for f in STATE_NAMES]).reshape(-1, 8),
        't_fd': truth['disturbance'][it].reshape(-1, 8),
        'x_hat': np.column_stack([est[f][ie] for f in STATE_NAMES]).reshape(-1, 8),
        'innovation': est['innovation'][ie],
        't_fd_hat': dist['disturbance'][idist].reshape(-1, 8),
        't_fd_hat_norm': dist['norm'][idist],
    }


def errors(series: dict) -> dict:
    """Return the three error signals of Figs 8, 10 and 12."""
    return {
        'rotor_speed': series['x'][:, 0] - series['x_hat'][:, 0],
        'generator_speed': series['x'][:, 1] - series['x_hat'][:, 1],
        'disturbance_norm': (np.linalg.norm(series['t_fd'], axis=1)
                             - np.linalg.norm(series['t_fd_hat'], axis=1)),
    }


def default_transient(horizon: float) -> float:
    """min(10 s, horizon / 2): a short run still has an 'after the transient' half."""
    return min(DEFAULT_TRANSIENT, 0.5 * horizon)


def case_metrics(series: dict, transient: float) -> dict:
    """RMS of each error over the whole run and for t > transient, plus a few extras."""
    t = series['time']
    late = t > transient
    out: dict[str, Any] = {
        'samples': int(t.size),
        'horizon_s': float(t[-1] + (t[1] - t[0])) if t.size > 1 else 0.0,
        'transient_s': float(transient)}
    for name, err in errors(series).items():
        out[name] = {'rms': rms(err), 'rms_after_transient': rms(err[late]),
                     'max_abs_after_transient': float(np.max(np.abs(err[late])))
                     if late.any() else float('nan')}
    vec = np.linalg.norm(series['t_fd'] - series['t_fd_hat'], axis=1)
    out['disturbance_vector'] = {'rms': rms(vec), 'rms_after_transient': rms(vec[late])}
    out['published_norm_consistent'] = bool(np.allclose(
        series['t_fd_hat_norm'], np.linalg.norm(series['t_fd_hat'], axis=1), rtol=1e-12,
        atol=1e-15))
    return out


# -- the report --------------------------------------------------------------------------------

def _fmt(v) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return '-'
    return f'{v:.5g}'


def _ratio(ours, paper) -> str:
    if paper is None or ours is None or not math.isfinite(ours) or paper == 0:
        return '-'
    return f'{ours / paper:.3g}'


def table_rows(metrics: dict) -> list[list[str]]:
    """Rows: quantity, then per case paper / ours whole run / ours t > transient / ratio."""
    rows = []
    for key, title, units in ROWS:
        row = [f'{title} [{units}]']
        for i, (case, _unc) in enumerate(CASES):
            m = metrics[case][key]
            paper = PAPER_TABLE1.get(key, (None, None))[i]
            row += [_fmt(paper), _fmt(m['rms']), _fmt(m['rms_after_transient']),
                    _ratio(m['rms'], paper)]
        rows.append(row)
    return rows


SHORT_TITLES = {'rotor_speed': 'omega_r - omega_r_hat [rad/s]',
                'generator_speed': 'omega_g - omega_g_hat [rad/s]',
                'disturbance_norm': '||T_Fd|| - ||T_hat_Fd||'}


def render_text(metrics: dict, transient: float) -> str:
    """Return the table for a terminal: one block of columns per case."""
    head = ['RMS error', 'paper', 'ours', f'ours t>{transient:g}s', 'ours/paper']
    lines = ['Table 1: RMS estimation errors, the paper and this testbed '
             f'(horizon {metrics[CASES[0][0]]["horizon_s"]:g} s, from the bags)']
    for i, (case, _unc) in enumerate(CASES):
        rows = [head]
        for key, _title, _units in ROWS:
            m = metrics[case][key]
            paper = PAPER_TABLE1.get(key, (None, None))[i]
            rows.append([SHORT_TITLES[key], _fmt(paper), _fmt(m['rms']),
                         _fmt(m['rms_after_transient']), _ratio(m['rms'], paper)])
        widths = [max(len(r[j]) for r in rows) for j in range(len(head))]
        lines.append(f'{CASE_TITLE[case]}:')
        for r in rows:
            lines.append('  ' + '  '.join(c.ljust(w) if j == 0 else c.rjust(w)
                                          for j, (c, w) in enumerate(zip(r, widths, strict=False))))
    lines.append('(the paper gives no number for the NFDO error; its Fig. 12 shows it)')
    return '\n'.join(lines)


def render_markdown(metrics: dict, transient: float, command: str) -> str:
    """Return Table 1 (paper and measured RMS estimation errors) as Markdown."""
    head = ['RMS error']
    for case, _ in CASES:
        t = CASE_TITLE[case]
        head += [f'paper, {t}', 'ours, whole run', f'ours, t > {transient:g} s',
                 'ours / paper']
    lines = [f'# Table 1: RMS estimation errors (horizon '
             f'{metrics[CASES[0][0]]["horizon_s"]:g} s)', '',
             f'Produced by `{command}`, from the recorded bags.', '',
             '| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for r in table_rows(metrics):
        lines.append('| ' + ' | '.join(c.replace('|', '\\|') for c in r) + ' |')
    lines += ['', 'The paper gives no number for the NFDO error (its Fig. 12 shows it).', '']
    for case, _ in CASES:
        m = metrics[case]
        lines.append(f'- {CASE_TITLE[case]}: {m["samples"]} samples; '
                     f'\\|\\|T_Fd - T_hat_Fd\\|\\| RMS {_fmt(m["disturbance_vector"]["rms"])} '
                     f'(t > {transient:g} s: '
                     f'{_fmt(m["disturbance_vector"]["rms_after_transient"])}); '
                     f'largest |omega_r - omega_r_hat| after the transient '
                     f'{_fmt(m["rotor_speed"]["max_abs_after_transient"])} rad/s')
    return '\n'.join(lines) + '\n'


# -- plots -------------------------------------------------------------------------------------

FIGURES = (
    ('fig07_rotor_speed.png', 'Fig. 7: rotor speed estimation', 'omega [rad/s]'),
    ('fig08_rotor_speed_error.png', 'Fig. 8: rotor speed estimation error',
     'omega_r - omega_r_hat [rad/s]'),
    ('fig09_generator_speed.png', 'Fig. 9: generator speed estimation', 'omega [rad/s]'),
    ('fig10_generator_speed_error.png', 'Fig. 10: generator speed estimation error',
     'omega_g - omega_g_hat [rad/s]'),
    ('fig11_disturbance.png', 'Fig. 11: disturbance and friction estimation',
     'norm [state-derivative units]'),
    ('fig12_disturbance_error.png', 'Fig. 12: disturbance and friction estimation error',
     '||T_Fd|| - ||T_hat_Fd||'),
)


def write_plots(all_series: dict, out_dir: str) -> list[str]:
    """Figs 7-12 as PNG files (one panel per case); returns their paths."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    paths = []
    for index, (filename, title, ylabel) in enumerate(FIGURES):
        fig, axes = plt.subplots(len(CASES), 1, figsize=(8, 6), sharex=True, squeeze=False)
        for ax, (case, _unc) in zip(axes[:, 0], CASES, strict=False):
            s = all_series[case]
            t = s['time']
            err = errors(s)
            if index == 0:
                ax.plot(t, s['x'][:, 0], label='omega_r (plant)')
                ax.plot(t, s['x_hat'][:, 0], '--', label='omega_r_hat (SMO)')
            elif index == 1:
                ax.plot(t, err['rotor_speed'])
            elif index == 2:
                ax.plot(t, s['x'][:, 1], label='omega_g (plant)')
                ax.plot(t, s['x_hat'][:, 1], '--', label='omega_g_hat (SMO)')
            elif index == 3:
                ax.plot(t, err['generator_speed'])
            elif index == 4:
                ax.plot(t, np.linalg.norm(s['t_fd'], axis=1), label='||T_Fd|| (plant)')
                ax.plot(t, np.linalg.norm(s['t_fd_hat'], axis=1), '--',
                        label='||T_hat_Fd|| (NFDO)')
            else:
                ax.plot(t, err['disturbance_norm'])
            ax.set_title(CASE_TITLE[case], fontsize=10)
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
            if index in (0, 2, 4):
                ax.legend(loc='best', fontsize=8)
        axes[-1, 0].set_xlabel('t [s]')
        fig.suptitle(title)
        fig.tight_layout()
        path = os.path.join(out_dir, filename)
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


# -- running -----------------------------------------------------------------------------------

def analyze(out_dir: str, transient: float | None, command: str,
            plots: bool = True) -> tuple[dict, str]:
    """Return the metrics, report files and plots of the two runs in ``out_dir``.

    From their bags only; the plots unless ``plots`` is false. Returns the table1.json content and
    the text.
    """
    all_series = {}
    for case, _ in CASES:
        bag_dir = os.path.join(out_dir, case, 'bag')
        if not os.path.isdir(bag_dir):
            raise ConfigError(f'{bag_dir} does not exist; run `vswt table1 --out {out_dir}` '
                              f'first')
        all_series[case] = load_observer_series(bag_dir)
    if transient is None:
        horizon = min(float(s['time'][-1] + np.median(np.diff(s['time'])))
                      if s['time'].size > 1 else 0.0 for s in all_series.values())
        transient = default_transient(horizon)
    metrics = {case: case_metrics(all_series[case], transient) for case, _ in CASES}
    text = render_text(metrics, transient)
    written = write_plots(all_series, out_dir) if plots else []
    result = {'paper': {k: {'without_uncertainty': v[0], 'with_uncertainty': v[1]}
                        for k, v in PAPER_TABLE1.items()},
              'ours': metrics, 'transient_s': transient, 'command': command,
              'plots': [os.path.basename(p) for p in written]}
    with open(os.path.join(out_dir, 'table1.json'), 'w', encoding='utf-8') as f:
        json.dump(result, f, indent=2)
    with open(os.path.join(out_dir, 'table1.md'), 'w', encoding='utf-8') as f:
        f.write(render_markdown(metrics, transient, command))
    return result, text


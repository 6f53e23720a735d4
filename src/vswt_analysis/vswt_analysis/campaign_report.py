"""Tables, summary and plots of a ``vswt campaign`` from its stored case results.

ROS-free: everything here reads the campaign directory (``manifest.json`` and
``cases/<dir>/result.json``) or the decoded series of one case; the statistics are
:mod:`vswt_analysis.campaign_stats`. Written by the campaign itself at its end and by
``vswt campaign --report DIR`` (docs/campaigns.md):

* ``results/cases.csv``: one row per case (status, tracking, DELs, channel statistics);
* ``results/bins.csv``: one row per controller and mean speed bin, seeds combined;
* ``results/controllers.csv``: AEP over the bins with data, their coverage, lifetime DELs,
  for every wind class of the campaign (``wind_classes``);
* ``results/extremes.csv``: the largest and smallest value of each channel per controller,
  with the case of each;
* ``summary.md`` and ``campaign.json``; ``plots/power_curve.png`` (5-95 % band),
  ``plots/del_per_bin.png``, ``plots/time_at_limits.png`` and ``plots/aep_vs_tower_del.png``.
"""

from __future__ import annotations

import csv
import json
import math
import os
import threading

from vswt_common.config import ConfigError

from . import campaign_stats as cs
from .table2 import nan_to_none

#: Channels summarised per case after the transient: (name, unit).
CHANNELS = (('wind_speed', 'm/s'), ('rotor_speed', 'rad/s'), ('electrical_power', 'W'),
            ('pitch_deg', 'deg'), ('generator_torque', 'N m'),
            ('tower_base_moment', 'N m'), ('shaft_torque', 'N m'))


def case_label(case: dict) -> str:
    """``'14 m/s seed 2 rosco'`` (or ``rosco/estimator``): a case in progress lines, notes.

    The seed is the turbulence seed itself, not its place in the campaign, so a case reads
    the same in a selection (``--seeds``) as in the whole campaign.
    """
    return (f'{case["mean_speed"]:g} m/s seed {case["seed"]} '
            f'{case.get("label", case["controller"])}')


def label_of(case: dict) -> str:
    """Return a case's column: its controller, or ``controller/wind`` (several winds)."""
    return case.get('label') or case['controller']


def display(label: str) -> str:
    """``'QSMC/estimator'``: a column label as the tables print it."""
    ctrl, sep, mode = label.partition('/')
    return ctrl.upper() + sep + mode


def channel_stats(series, turbine, after: float) -> dict:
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


def write_json_atomic(path: str, data) -> None:
    """Write ``data`` as JSON to ``path`` through a temporary file renamed last."""
    tmp = f'{path}.tmp-{os.getpid()}-{threading.get_ident()}'
    with open(tmp, 'w', encoding='utf-8') as f:
        json.dump(nan_to_none(data), f, indent=1, sort_keys=True)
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


def scan_results(out: str) -> dict[str, dict]:
    """``{id: result}`` of every readable ``cases/*/result.json`` under ``out``.

    Finds the results of a case whatever its directory is called (a directory is named by
    the seed's index in its campaign, which a selection of seeds changes).
    """
    found: dict[str, dict] = {}
    cases = os.path.join(out, 'cases')
    for name in sorted(os.listdir(cases)) if os.path.isdir(cases) else []:
        try:
            with open(os.path.join(cases, name, 'result.json'), encoding='utf-8') as f:
                result = json.load(f)
        except (OSError, ValueError):
            continue
        if isinstance(result, dict) and result.get('id') and \
                result.get('dir') == f'cases/{name}':
            found.setdefault(result['id'], result)
    return found


def _get(metrics: dict, key: str):
    value: object = metrics
    for part in key.split('.'):
        if not isinstance(value, dict):
            return None
        value = value.get(part)
    return value


def _num(value) -> float:
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) \
        else math.nan


def metric_value(metrics: dict, key: str) -> float:
    """Return the number at dotted ``key`` of a case's metrics (NaN if it is none)."""
    return _num(_get(metrics, key))


#: Times at the actuator limits after the transient, per case (``loads_after_transient``).
LIMIT_KEYS = ('time_at_torque_limit_s', 'time_at_max_pitch_s', 'time_at_min_pitch_s')

#: The 1-s mean power percentiles of the power curve's band.
POWER_BAND = (5.0, 95.0)


def wind_classes(d: dict) -> list[str]:
    """Return the wind classes of a campaign's lifetime figures (the first: the headline)."""
    return list(d.get('wind_classes') or [d['wind_class']])


def _power_band(ok: list, transient: float) -> tuple[float, float]:
    """5th and 95th percentile of the completed seeds' 1-s mean power after the transient."""
    import numpy as np
    skip = int(math.ceil(transient))
    pts = [np.asarray(r['plot']['power'][skip:], dtype=float) for r in ok
           if r.get('plot') and len(r['plot'].get('power', ())) > skip]
    if not pts:
        return math.nan, math.nan
    lo, hi = np.percentile(np.concatenate(pts), POWER_BAND)
    return float(lo), float(hi)


def _lifetime(rows: list, speeds: list, edges, d: dict, wind_class: str) -> dict:
    """AEP and lifetime DELs of one controller's bin rows for one wind class."""
    v_ave = cs.CLASS_MEAN_SPEED_MPS[wind_class]
    probs = dict(zip(speeds, cs.bin_probabilities(edges, v_ave, d['weibull_shape']).tolist(),
                     strict=False))
    p = [probs[b['mean_speed']] for b in rows]
    power = [b['electrical_power']['mean'] for b in rows]
    covered = [probs[b['mean_speed']] for b in rows
               if math.isfinite(b['electrical_power']['mean'])]
    out = {'class_mean_speed_mps': v_ave, 'coverage': float(sum(covered)),
           'aep_MWh': cs.annual_energy_kwh(p, power) / 1000.0}
    for key in ('tower_del_Nm', 'shaft_del_Nm'):
        m = rows[0][key.replace('_Nm', '_wohler_exponent')] if rows else 4.0
        out[f'lifetime_{key}'] = cs.lifetime_del(
            p, [b[key] for b in rows], m, lifetime_years=d['lifetime_years'])
    return out


def extremes(cases: list, results: dict) -> list[dict]:
    """Per controller and channel: the largest and the smallest value, and the case of each.

    From each completed case's channel statistics after the transient
    (:data:`CHANNELS`); the IEC extreme-event table of a DLC, as pCrunch prints it.
    """
    rows = []
    ctrls = list(dict.fromkeys(label_of(c) for c in cases))
    for ctrl in ctrls:
        done = [(c, results[c['id']]) for c in cases if label_of(c) == ctrl
                and (results.get(c['id']) or {}).get('status') == 'completed'
                and results[c['id']].get('channels')]
        for name, unit in CHANNELS:
            vals = [(r['channels'][name]['max'], r['channels'][name]['min'], c)
                    for c, r in done
                    if math.isfinite(r['channels'][name].get('max', math.nan))]
            if not vals:
                continue
            hi = max(vals, key=lambda t: t[0])
            lo = min(vals, key=lambda t: t[1])
            rows.append({'label': ctrl, 'channel': name, 'unit': unit,
                         'max': hi[0], 'max_case': hi[2]['id'], 'max_speed': hi[2]['mean_speed'],
                         'max_seed': hi[2]['seed'],
                         'min': lo[1], 'min_case': lo[2]['id'], 'min_speed': lo[2]['mean_speed'],
                         'min_seed': lo[2]['seed']})
    return rows


def summarise(manifest: dict, results: dict) -> dict:
    """Compute the per-bin and per-controller figures from the stored results.

    The math is :mod:`campaign_stats` (ROS-free). Returns ``{'bins': [...],
    'controllers': [...], 'extremes': [...], 'probabilities': {...}, ...}``: per
    (controller, speed) the combined channel statistics over the completed seeds, the DELs
    combined by damage, the 5-95 % band of the 1-s mean power and the mean time at each
    actuator limit after the transient; per controller the AEP over the bins it ran and
    the lifetime tower and shaft DELs for every wind class of the campaign
    (``classes``; the first class's figures also at the top level), Weibull k =
    ``weibull_shape``; the extreme table (:func:`extremes`).
    """
    d = manifest['campaign']
    speeds = [float(v) for v in d['mean_speeds']]
    edges = cs.bin_edges(speeds, d['cut_in'], d['cut_out'])
    classes = wind_classes(d)
    v_ave = cs.CLASS_MEAN_SPEED_MPS[classes[0]]
    probs = cs.bin_probabilities(edges, v_ave, d['weibull_shape'])
    prob = dict(zip(speeds, probs.tolist(), strict=False))
    cases = manifest['cases']
    ctrls = list(dict.fromkeys(label_of(c) for c in cases))
    bins = []
    for ctrl in ctrls:
        for v in speeds:
            group = [c for c in cases if label_of(c) == ctrl and c['mean_speed'] == v]
            if not group:
                continue
            res = [results.get(c['id']) for c in group]
            ok = [r for r in res if r and r['status'] == 'completed' and r.get('metrics')]
            row = {'label': ctrl, 'controller': group[0]['controller'],
                   'wind_measurement': group[0].get('wind_measurement'),
                   'mean_speed': v, 'region': group[0]['region'],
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
            for key in ('rms_error_capped_reference_after_transient',
                        'rms_error_capped_reference'):
                row[key] = finite_mean([_num(r['metrics'].get(key)) for r in ok])
            for key in LIMIT_KEYS:
                row[key] = finite_mean([_num(_get(r['metrics'], f'loads_after_transient.{key}'))
                                  for r in ok])
            row['power_p05'], row['power_p95'] = _power_band(ok, float(group[0]['transient']))
            bins.append(row)
    controllers = []
    for ctrl in ctrls:
        rows = [b for b in bins if b['label'] == ctrl]
        first = next(c for c in cases if label_of(c) == ctrl)
        per_class = {wc: _lifetime(rows, speeds, edges, d, wc) for wc in classes}
        covered = [b for b in rows if math.isfinite(b['electrical_power']['mean'])]
        entry = {'label': ctrl, 'controller': first['controller'],
                 'wind_measurement': first.get('wind_measurement'), 'bins': len(rows),
                 'bins_with_data': len(covered), 'bins_in_campaign': len(speeds),
                 **{k: per_class[classes[0]][k] for k in
                    ('coverage', 'aep_MWh', 'lifetime_tower_del_Nm', 'lifetime_shaft_del_Nm')},
                 'classes': per_class}
        controllers.append(entry)
    return {'bins': bins, 'controllers': controllers, 'extremes': extremes(cases, results),
            'probabilities': {f'{v:g}': pv for v, pv in prob.items()},
            'bin_edges_mps': edges.tolist(), 'class_mean_speed_mps': v_ave,
            'wind_classes': classes, 'coverage': float(probs.sum())}


def _class_figure(entry: dict, wind_class: str, key: str) -> float:
    """Return a controller's figure for one wind class (no classes stored: its own)."""
    return entry.get('classes', {}).get(wind_class, entry).get(key, math.nan)


def finite_mean(values) -> float:
    """Return the mean of the finite values (NaN if there is none)."""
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


def write_csv(path: str, head: list, rows: list) -> None:
    """Write a table atomically (a temporary file renamed): floats by repr, NaN/None empty."""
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
    head = ['id', 'controller', 'wind_measurement', 'label', 'mean_speed_mps', 'seed_index',
            'seed', 'region', 'variant', 'status', 'reason', 'wall_time_s'] + \
        [h for _, h in CASE_COLUMNS] + \
        [f'{name}_{stat}' for name, _ in CHANNELS for stat in ('mean', 'std', 'min', 'max')]
    rows = []
    for c in cases:
        r = results.get(c['id']) or {}
        m = r.get('metrics') or {}
        ch = r.get('channels') or {}
        rows.append([c['id'], c['controller'], c.get('wind_measurement'), label_of(c),
                     c['mean_speed'], c['seed_index'], c['seed'],
                     c['region'], c['variant'], r.get('status', 'not run'),
                     r.get('reason', ''), r.get('wall_time_s')]
                    + [_get(m, k) for k, _ in CASE_COLUMNS]
                    + [(ch.get(name) or {}).get(stat) for name, _ in CHANNELS
                       for stat in ('mean', 'std', 'min', 'max')])
    write_csv(os.path.join(out, 'results', 'cases.csv'), head, rows)
    bhead = ['controller', 'wind_measurement', 'label', 'mean_speed_mps', 'region',
             'probability', 'runs', 'completed', 'failed', 'missing', 'tower_del_Nm',
             'shaft_del_Nm',
             'rms_error_capped_after_transient_rad_s', 'rms_error_capped_whole_run_rad_s',
             'power_p05_W', 'power_p95_W'] + \
        [f'{k}_after_transient' for k in LIMIT_KEYS] + \
        [f'{name}_{stat}' for name, _ in CHANNELS for stat in ('mean', 'std', 'min', 'max')]
    write_csv(os.path.join(out, 'results', 'bins.csv'), bhead, [
        [b['controller'], b['wind_measurement'], b['label'], b['mean_speed'], b['region'],
         b['probability'], b['runs'],
         b['completed'], b['failed'], b['missing'], b['tower_del_Nm'], b['shaft_del_Nm'],
         b['rms_error_capped_reference_after_transient'],
         b.get('rms_error_capped_reference', math.nan), b.get('power_p05'),
         b.get('power_p95')] + [b.get(k) for k in LIMIT_KEYS]
        + [b[name][stat] for name, _ in CHANNELS for stat in ('mean', 'std', 'min', 'max')]
        for b in summary['bins']])
    classes = summary.get('wind_classes') or [manifest['campaign']['wind_class']]
    chead = ['controller', 'wind_measurement', 'label', 'bins_with_data', 'bins_in_campaign',
             'coverage', 'aep_MWh', 'lifetime_tower_del_Nm', 'lifetime_shaft_del_Nm']
    per_class = ['coverage', 'aep_MWh', 'lifetime_tower_del_Nm', 'lifetime_shaft_del_Nm']
    write_csv(os.path.join(out, 'results', 'controllers.csv'),
               chead + [f'class_{wc}_{k}' for wc in classes for k in per_class],
               [[e[k] for k in chead]
                + [e.get('classes', {}).get(wc, {}).get(k) for wc in classes for k in per_class]
                for e in summary['controllers']])
    ehead = ['label', 'channel', 'unit', 'max', 'max_case', 'max_speed_mps', 'max_seed', 'min',
             'min_case', 'min_speed_mps', 'min_seed']
    write_csv(os.path.join(out, 'results', 'extremes.csv'), ehead,
               [[x['label'], x['channel'], x['unit'], x['max'], x['max_case'], x['max_speed'],
                 x['max_seed'], x['min'], x['min_case'], x['min_speed'], x['min_seed']]
                for x in summary.get('extremes', [])])

    d = manifest['campaign']
    n_done = sum(1 for r in results.values() if r['status'] == 'completed')
    n_missing = sum(1 for c in cases if c['id'] not in results)
    n_seeds = len(d['seeds']) if d.get('seeds') else d['seeds_per_speed']
    modes = list(dict.fromkeys(str(c.get('wind_measurement') or 'scenario') for c in cases))
    md = [f'# vswt campaign {manifest["name"]}', '',
          f'{len(cases)} cases: {len(d["mean_speeds"])} mean speeds x {n_seeds} '
          f'seeds x controllers{" x control-side winds" if len(modes) > 1 else ""}, '
          f'{d["horizon"]:g} s each (statistics after t > '
          f'{d["transient"]:g} s), IEC NTM category {d["turbulence_class"]}, wind class '
          f'{d["wind_class"]} (Weibull k = {d["weibull_shape"]:g}, annual mean '
          f'{summary["class_mean_speed_mps"]:g} m/s); {n_done} completed, '
          f'{len(results) - n_done} failed or stopped, {n_missing} not run.', '',
          f'Control-side wind: {", ".join(modes)}'
          + (' ("true": an idealisation, the control side gets the true wind)'
             if 'true' in modes else '')
          + (' (a column per controller and wind: CONTROLLER/wind)' if len(modes) > 1 else '')
          + '; docs/wind_measurement.md.', '',
          '## Per controller: AEP and lifetime DELs', '']
    for wc in classes:
        def fig(e, key, wc=wc):
            return _class_figure(e, wc, key)
        md += [f'Wind class {wc} (annual mean '
               f'{cs.CLASS_MEAN_SPEED_MPS[wc]:g} m/s):', '',
               _md_table(['controller', 'bins', 'coverage', 'AEP MWh',
                          'lifetime tower DEL MN m', 'lifetime shaft DEL MN m'],
                         [[display(e['label']), f'{e["bins_with_data"]}/{e["bins_in_campaign"]}',
                           _f(fig(e, 'coverage'), 3), _f(fig(e, 'aep_MWh'), 0),
                           _f(fig(e, 'lifetime_tower_del_Nm'), 2, 1e-6),
                           _f(fig(e, 'lifetime_shaft_del_Nm'), 3, 1e-6)]
                          for e in summary['controllers']]), '']
    md += [
          f'- AEP = sum_b p_b P_b 8766 h over the bins the controller ran; p_b from the '
          f'Weibull CDF of the class over the bin edges '
          f'{", ".join(f"{e:g}" for e in summary["bin_edges_mps"])}'
          f' m/s (coverage: the share of the year they represent, '
          f'{summary["coverage"]:.3f} for all bins of class {classes[0]}).',
          f'- Lifetime DEL: {d["lifetime_years"]:g} years of the same distribution, '
          f'referenced to 1e7 cycles, m = 4; bins without data count as no damage '
          f'(docs/campaigns.md).', '',
          '## Per controller and speed bin (seeds combined)', '',
          _md_table(['controller', 'V m/s', 'p', 'runs ok', 'omega_r mean/std/max rad/s',
                     'P_e mean/std/max MW', 'pitch mean/max deg', 'T_g mean kN m',
                     'M_tb mean/max MN m', 'T_s mean/max MN m', 'tower DEL MN m',
                     'shaft DEL MN m'],
                    [[display(b['label']), f'{b["mean_speed"]:g}', _f(b['probability'], 3),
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
          'damage, (mean DEL^m)^(1/m), m = 4, 1 Hz equivalent cycles.', '',
          '## Tracking, power band and time at the actuator limits, per bin', '',
          _md_table(['controller', 'V m/s', f'RMS e t>{d["transient"]:g}s rad/s',
                     'RMS e whole run rad/s', 'P_e 5 % / 95 % MW (1-s means)',
                     'torque limit s', 'max pitch s', 'min pitch s'],
                    [[display(b['label']), f'{b["mean_speed"]:g}',
                      _f(b['rms_error_capped_reference_after_transient'], 4),
                      _f(b.get('rms_error_capped_reference', math.nan), 4),
                      f'{_f(b.get("power_p05", math.nan), 2, 1e-6)} / '
                      f'{_f(b.get("power_p95", math.nan), 2, 1e-6)}']
                     + [_f(b.get(k, math.nan), 1) for k in LIMIT_KEYS]
                     for b in summary['bins']]), '',
          '- e = omega_r - omega_ref, omega_ref = min(lambda_opt v / R, omega_rated) in a '
          'Region II bin (v: the wind the plant feels) and omega_rated in a Region III bin; the '
          'mean RMS over the completed seeds, after the transient and over the whole run (the '
          'transient included). Power band and times after the transient; a time is '
          'the mean over the completed seeds of the time each command spent at the limit '
          '(docs/loads.md).', '']
    if summary.get('extremes'):
        md += ['## Extremes (largest and smallest value per channel, after the transient)', '',
               _md_table(['controller', 'channel', 'max', 'case of the max', 'min',
                          'case of the min'],
                         [[display(x['label']), f'{x["channel"]} [{x["unit"]}]',
                           f'{x["max"]:.4g}', f'{x["max_speed"]:g} m/s, seed {x["max_seed"]}',
                           f'{x["min"]:.4g}', f'{x["min_speed"]:g} m/s, seed {x["min_seed"]}']
                          for x in summary['extremes']]), '']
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
    """Power curve with its band, DEL and time at the limits per bin, AEP against DEL."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np

    from .plots import COLORS as _COLORS
    plot_dir = os.path.join(out, 'plots')
    os.makedirs(plot_dir, exist_ok=True)
    written = []
    ctrls = [e['label'] for e in summary['controllers']]

    def save(fig, name):
        path = os.path.join(plot_dir, name)
        fig.tight_layout()
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
        written.append(path)

    fig, ax = plt.subplots(figsize=(8, 5))
    for i, ctrl in enumerate(ctrls):
        rows = [b for b in summary['bins'] if b['label'] == ctrl and b['completed']]
        if not rows:
            continue
        x = np.array([b['wind_speed']['mean'] for b in rows]) + 0.08 * (i - len(ctrls) / 2)
        p = np.array([b['electrical_power']['mean'] for b in rows]) / 1e6
        lo = np.array([b.get('power_p05', np.nan) for b in rows]) / 1e6
        hi = np.array([b.get('power_p95', np.nan) for b in rows]) / 1e6
        color = _COLORS.get(ctrl.partition('/')[0])
        ax.plot(x, p, 'o-', color=color, label=display(ctrl))
        if np.isfinite(lo).any():
            ax.fill_between(x, lo, hi, color=color, alpha=0.15, lw=0)
    ax.set(xlabel='mean hub wind after the transient [m/s]', ylabel='P_e [MW]',
           title='Power curve: bin mean, band 5-95 % of the 1-s means, seeds pooled')
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save(fig, 'power_curve.png')

    def per_speed(ctrl, key):
        rows = sorted((b for b in summary['bins'] if b['label'] == ctrl and b['completed']),
                      key=lambda b: b['mean_speed'])
        return (np.array([b['mean_speed'] for b in rows]),
                np.array([b.get(key, np.nan) for b in rows], dtype=float))

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, key, title in ((axes[0], 'tower_del_Nm', 'tower-base fore-aft DEL'),
                           (axes[1], 'shaft_del_Nm', 'shaft torque DEL')):
        for ctrl in ctrls:
            x, y = per_speed(ctrl, key)
            ax.plot(x, y / 1e6, 'o-', ms=4, color=_COLORS.get(ctrl.partition('/')[0]),
                    label=display(ctrl))
        ax.set(xlabel='bin mean speed [m/s]', ylabel='DEL [MN m] (m = 4, 1 Hz, seeds combined)',
               title=title)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    save(fig, 'del_per_bin.png')

    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for ax, key, title in zip(axes, LIMIT_KEYS, ('at the torque limit', 'at the maximum pitch',
                                                 'at the minimum pitch'), strict=False):
        for ctrl in ctrls:
            x, y = per_speed(ctrl, key)
            ax.plot(x, y, 'o-', ms=4, color=_COLORS.get(ctrl.partition('/')[0]),
                    label=display(ctrl))
        ax.set(xlabel='bin mean speed [m/s]', ylabel='time [s] per case after the transient',
               title=f'time {title}')
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    save(fig, 'time_at_limits.png')

    fig, ax = plt.subplots(figsize=(7.5, 5))
    markers = {'true': 'o', 'anemometer': 's', 'estimator': '^'}
    for e in summary['controllers']:
        if math.isfinite(e['aep_MWh']) and math.isfinite(e['lifetime_tower_del_Nm']):
            # a legend, not labels at the points: close points stay readable
            ax.plot(e['lifetime_tower_del_Nm'] / 1e6, e['aep_MWh'],
                    markers.get(e.get('wind_measurement'), 'o'), ms=8, alpha=0.85,
                    color=_COLORS.get(e['controller']),
                    label=f'{display(e["label"])} ({e["bins_with_data"]}/'
                          f'{e["bins_in_campaign"]} bins)')
    ax.set(xlabel='lifetime tower-base DEL [MN m] (20 years, 1e7 cycles)',
           ylabel='AEP [MWh] (over the bins with data)',
           title='Energy against tower fatigue, per controller')
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc='center left', bbox_to_anchor=(1.01, 0.5))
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

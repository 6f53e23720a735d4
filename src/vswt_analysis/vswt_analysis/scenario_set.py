"""A scenario set's table from the bags: every controller per mean wind speed, over seeds.

The computation behind ``vswt compare --set NAME`` (the runs are the campaign's, started by
:mod:`vswt_bringup.compare_set`): which laws a mean speed runs (:func:`region_of`), the
per-(mean speed, controller) summary over the seeds (:func:`summarise`; DELs combined by
damage, (mean DEL^m)^(1/m)) and its table. Nothing here imports rclpy.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

#: Table columns: (key in the run's metrics, header, digits, how seeds are combined).
SET_COLUMNS = (
    ('rms_error_capped_reference_after_transient', 'RMS e t>T0 rad/s', 4, 'mean'),
    ('max_rotor_speed', 'max omega_r rad/s', 3, 'max'),
    ('max_electrical_power', 'max P_e MW', 2, 'max'),
    ('time_above_rated_power_s', 'P_e>rated s', 1, 'mean'),
    ('loads_after_transient.tower_base_del_Nm', 'tower DEL MN m', 3, 'del_tower'),
    ('loads_after_transient.shaft_del_Nm', 'shaft DEL MN m', 3, 'del_shaft'),
    ('loads_after_transient.pitch_travel_deg', 'pitch travel deg', 1, 'mean'),
    ('loads_after_transient.torque_rate_rms_Nm_per_s', 'RMS dTg/dt kN m/s', 2, 'mean'),
    ('loads_after_transient.energy_kWh', 'energy t>T0 kWh', 1, 'mean'),
    ('loads_after_transient.mean_power_W', 'mean P_e MW', 3, 'mean'),
    ('time_at_torque_limit_s', 'torque limit s', 1, 'mean'),
    ('time_at_max_pitch_s', 'pitch max s', 1, 'mean'),
)


_SCALE = {'max_electrical_power': 1e-6,
          'loads_after_transient.tower_base_del_Nm': 1e-6,
          'loads_after_transient.shaft_del_Nm': 1e-6,
          'loads_after_transient.torque_rate_rms_Nm_per_s': 1e-3,
          'loads_after_transient.mean_power_W': 1e-6}


def region_of(mean_speed: float, turbine) -> int:
    """2 below the rated wind (lower end of the holdable range), else 3."""
    from vswt_plant.model import holdable_wind_range
    return 2 if mean_speed < holdable_wind_range(turbine)[0] else 3


def _get(metrics: dict, key: str):
    value: Any = metrics
    for part in key.split('.'):
        if not isinstance(value, dict):
            return None
        value = value.get(part)
    return value


def _combine(values, how: str) -> float:
    """Combine one figure of several seeds: mean, max, or by damage (``del_*``)."""
    from .loads import SHAFT_WOHLER_EXPONENT, TOWER_WOHLER_EXPONENT
    exponents = {'del_tower': TOWER_WOHLER_EXPONENT, 'del_shaft': SHAFT_WOHLER_EXPONENT}
    vals = np.array([float(v) for v in values if v is not None], dtype=float)
    vals = vals[np.isfinite(vals)]
    if not vals.size:
        return float('nan')
    if how == 'max':
        return float(np.max(vals))
    if how in exponents:
        m = exponents[how]
        return float(np.mean(vals ** m) ** (1.0 / m))
    return float(np.mean(vals))


def summarise(cases, turbine, columns=SET_COLUMNS) -> list[dict]:
    """One row per (mean speed, column): every figure of ``columns`` over the seeds.

    A case's column is its ``column`` (``controller/wind`` when a set runs several
    control-side winds), else its controller; the row's ``controller`` is that column.
    """
    groups: dict = {}
    for c in cases:
        groups.setdefault((c.mean_speed, getattr(c, 'column', '') or c.controller),
                          []).append(c)
    rows = []
    for (v, ctrl), group in sorted(groups.items(), key=lambda kv: kv[0][0]):
        done = [c for c in group if c.status == 'completed' and c.metrics]
        row = {'mean_speed': v, 'controller': ctrl, 'region': group[0].region,
               'seeds': [c.seed for c in group], 'completed': len(done), 'runs': len(group),
               'statuses': {c.seed: c.status for c in group}, 'values': {}}
        for key, _, _, how in columns:
            row['values'][key] = _combine([_get(c.metrics, key) for c in done], how)
        rows.append(row)
    return rows


_SET = {column[0]: column for column in SET_COLUMNS}
#: Figures of the table by control-side wind (:func:`wind_table`): those of SET_COLUMNS a
#: measured wind moves, and the whole-run RMS error beside the one after the transient.
WIND_COLUMNS = (
    _SET['rms_error_capped_reference_after_transient'],
    ('rms_error_capped_reference', 'RMS e whole run rad/s', 4, 'mean'),
    _SET['loads_after_transient.mean_power_W'],
    _SET['loads_after_transient.tower_base_del_Nm'],
    _SET['time_at_torque_limit_s'],
    _SET['time_at_max_pitch_s'],
)

#: Short names of the control-side winds in the headers of :func:`wind_table`.
_WIND_SHORT = {'true': 'true', 'anemometer': 'anem', 'estimator': 'esti'}


def _by_law_and_wind(cases) -> dict:
    """``{(mean speed, controller): {wind: [completed cases]}}``, in speed order."""
    groups: dict = {}
    for c in sorted(cases, key=lambda c: (c.mean_speed, c.seed)):
        law = groups.setdefault((c.mean_speed, c.controller), {})
        cases_of_wind = law.setdefault(c.wind_measurement, [])
        if c.status == 'completed' and c.metrics:
            cases_of_wind.append(c)
    return groups


def wind_table(cases, modes, transient: float, columns=WIND_COLUMNS):
    """Return the header and rows of a set's figures side by side under each wind.

    A row per (mean speed, controller); per figure of ``columns`` a column per
    control-side wind of ``modes``, over the seeds (combined as in :func:`summarise`; a
    cell without a completed run is ``-``). The seeds behind each cell are the same
    ones only where every run completed: ``runs ok`` counts them per wind.
    """
    short = [_WIND_SHORT.get(m, m) for m in modes]
    head = ['V m/s', 'law', 'runs ok'] + [
        f'{h.replace("T0", f"{transient:g}s")}: {w}' for _, h, _, _ in columns for w in short]
    body = []
    for (v, law), winds in _by_law_and_wind(cases).items():
        ok = '/'.join(str(len(winds.get(m, []))) for m in modes)
        cells = [_fmt(key, _combine([_get(c.metrics, key) for c in winds.get(m, [])], how),
                      digits)
                 for key, _, digits, how in columns for m in modes]
        body.append([f'{v:g}', law.upper(), ok] + cells)
    return head, body


def seed_table(cases, modes, key: str = 'rms_error_capped_reference_after_transient',
               digits: int = 4):
    """Return the header and rows of one figure per seed and control-side wind.

    Shows whether a difference between winds holds seed by seed, not only on average.
    """
    short = [_WIND_SHORT.get(m, m) for m in modes]
    seeds = sorted({c.seed for c in cases})
    head = ['V m/s', 'law'] + [f'seed {s}: {w}' for s in seeds for w in short]
    body = []
    for (v, law), winds in _by_law_and_wind(cases).items():
        cells = []
        for s in seeds:
            for m in modes:
                found = [c for c in winds.get(m, []) if c.seed == s]
                cells.append(_fmt(key, _get(found[0].metrics, key) if found else None,
                                  digits))
        body.append([f'{v:g}', law.upper()] + cells)
    return head, body


def _fmt(key, value, digits):
    if value is None or not math.isfinite(float(value)):
        return '-'
    return f'{value * _SCALE.get(key, 1.0):.{digits}f}'


def table(rows, transient: float) -> tuple[list[str], list[list[str]]]:
    """Return the header and rows of the run-set table."""
    head = ['V_hub m/s', 'region', 'controller', 'runs ok'] + [
        h.replace('T0', f'{transient:g}s') for _, h, _, _ in SET_COLUMNS]
    out = []
    for r in rows:
        out.append([f'{r["mean_speed"]:g}', str(r['region']), r['controller'],
                    f'{r["completed"]}/{r["runs"]}']
                   + [_fmt(k, r['values'][k], d) for k, _, d, _ in SET_COLUMNS])
    return head, out


def rated_wind(turbine) -> float:
    """Return the rated wind [m/s]: the lower end of the holdable range (eq. (3) at rated speed)."""
    from vswt_plant.model import holdable_wind_range
    return holdable_wind_range(turbine)[0]

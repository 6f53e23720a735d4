"""Table 2 of the paper from the bags: per-run metrics, the tables and their notes.

The computation behind ``vswt compare`` (the runs themselves are started by
:mod:`vswt_bringup.compare`): :func:`case_metrics` of one run from its decoded bag
(:func:`vswt_analysis.series.load_series`), Table 2 (RMS of omega_r - omega_ref over the
whole run, three rows per case: the paper's, ours literal, ours corrected), the per-run
table after the start-up transient, the loads table (:mod:`vswt_analysis.loads`) and the
control-period convergence table. Nothing here imports rclpy.
"""

from __future__ import annotations

import math

import numpy as np

from vswt_plant.model import holdable_wind_range

from .cases import Case
from .tables import md_table

#: Controllers of each region, in the column order of the paper's Table 2.
PAPER_CONTROLLERS = {2: ('swtc', 'qft', 'smc', 'qsmc'), 3: ('pi', 'qft', 'smc', 'qsmc')}


#: Beyond the paper: NREL's ROSCO (torque and pitch together, one run per wind case, tuned
#: by ``vswt rosco-tune``; it has no literal/corrected variants).
REFERENCE_CONTROLLERS = ('rosco',)


REFERENCE_VARIANT = 'tuned'


#: Columns of each region: the paper's controllers, then ROSCO.
REGION_CONTROLLERS = {r: c + REFERENCE_CONTROLLERS for r, c in PAPER_CONTROLLERS.items()}


#: The paper's Table 2 [rad/s]: (region, uncertainty) -> controller -> RMS.
PAPER_TABLE2 = {
    (2, True): {'swtc': 0.3904, 'qft': 0.0959, 'smc': 0.0120, 'qsmc': 0.0113},
    (2, False): {'swtc': 0.3735, 'qft': 0.0245, 'smc': 0.0115, 'qsmc': 0.0101},
    (3, True): {'pi': 0.2797, 'qft': 0.2146, 'smc': 0.1470, 'qsmc': 0.0298},
    (3, False): {'pi': 0.2618, 'qft': 0.1294, 'smc': 0.1427, 'qsmc': 0.0259},
}


VARIANTS = ('literal', 'corrected')


REGION_TITLE = {2: 'Torque control (Region II)', 3: 'Pitch control (Region III)'}


def paper_rms(region: int, uncertainty: bool, controller: str):
    """Return the paper's Table 2 value, or None for a controller the paper does not run."""
    return PAPER_TABLE2[(region, uncertainty)].get(controller)


CONVERGENCE_TOLERANCE = 0.02


def case_metrics(series, turbine, region: int, transient: float) -> dict:
    """Table 2, second-table and load figures of one run, from its decoded bag.

    Besides :func:`analysis.tracking_metrics`: the RMS against min(reference, rated speed)
    (in Region II the paper's reference lambda_opt v / R exceeds the rated speed above
    8.4 m/s, where ROSCO, like any real turbine, holds the rated speed), the Region III
    holdable-wind split, and :func:`loads.load_metrics` over the whole run
    (``loads``) and after the transient (``loads_after_transient``).
    """
    from vswt_common import topics
    from vswt_common.reference import optimal_rotor_speed

    from .loads import load_metrics
    from .metrics import rms, tracking_metrics
    m = tracking_metrics(series, turbine, region, transient)
    wind = series[topics.PLANT_STATE]        # the true wind, whatever the control side got
    meas = series[topics.ROTOR_SPEED]
    n = min(len(wind.time), len(meas.time))
    if n:
        v = wind['wind_speed'][:n]
        late = meas.time[:n] > transient
        capped = np.minimum(optimal_rotor_speed(v, turbine), turbine.rated_rotor_speed) \
            if region == 2 else np.full(n, turbine.rated_rotor_speed)
        err = meas['rotor_speed'][:n] - capped
        m.update(rms_error_capped_reference=rms(err),
                 rms_error_capped_reference_after_transient=rms(err[late]),
                 max_rotor_speed=float(np.max(meas['rotor_speed'][:n])))
    truth = series[topics.PLANT_STATE]
    if len(truth.time) > 1:
        power = truth['electrical_power']
        step = float(np.median(np.diff(truth.time)))
        m.update(max_electrical_power=float(np.max(power)),
                 time_above_rated_power_s=float(np.count_nonzero(
                     power > turbine.nominal_power) * step))
    if region == 3 and n:
        lo, hi = holdable_wind_range(turbine)
        err = meas['rotor_speed'][:n] - turbine.rated_rotor_speed
        ok = (v >= lo) & (v <= hi)
        period = float(np.median(np.diff(meas.time[:n]))) if n > 1 else 0.0
        m.update(holdable_wind_range_mps=[lo, hi], rms_where_holdable=rms(err[ok]),
                 rms_where_not_holdable=rms(err[~ok]),
                 time_not_holdable_s=float(np.count_nonzero(~ok) * period))
    m['loads'] = load_metrics(series, turbine)
    m['loads_after_transient'] = load_metrics(series, turbine, after=transient)
    return m


def nan_to_none(value):
    """Return ``value`` with NaN and infinities as None (in dicts and lists too)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: nan_to_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [nan_to_none(v) for v in value]
    return value


def _cell(case: Case | None, key: str = 'rms_tracking_error', digits: int = 4) -> str:
    if case is None:
        return '-'
    if case.status == 'not available':
        return 'n/a'
    value = case.metrics.get(key)
    if case.status == 'stopped' and case.metrics:
        return f'stop@{case.metrics.get("horizon_s", 0.0):.0f}s'
    if case.status != 'completed':
        return 'FAILED'
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return 'nan'
    return f'{value:.{digits}f}'


def region_columns(region: int, modes=None, controllers=None) -> list[str]:
    """Return Table 2's columns of a region: its controllers (or per controller and wind).

    With several control-side winds (``modes``), one column per controller and wind,
    ``controller/wind``. ``controllers`` maps a region to its controllers (default:
    :data:`REGION_CONTROLLERS`; ``vswt compare`` adds a user's columns).
    """
    names = list((controllers or REGION_CONTROLLERS)[region])
    if not modes or len(modes) < 2:
        return names
    return [f'{n}/{m}' for n in names for m in modes]


def _column_name(column: str) -> str:
    ctrl, sep, mode = column.partition('/')
    return ctrl.upper() + sep + mode


def table2_rows(cases: list[Case], regions, uncertainties, variants,
                modes=None, controllers=None) -> list[tuple]:
    """(block title, row label, [cells per region per column]) rows of Table 2."""
    index = {(c.region, c.uncertainty, c.variant, c.column): c
             for c in cases if not c.half}
    rows = []
    for unc in uncertainties:
        block = 'With uncertainty' if unc else 'Without uncertainty'
        paper = []
        for r in regions:
            for col in region_columns(r, modes, controllers):
                rms = paper_rms(r, unc, col.partition('/')[0])
                paper.append(f'{rms:.4f}' if rms is not None else '-')
        rows.append((block, 'paper', paper))
        for variant in variants:
            cells = []
            for r in regions:
                cells += [_cell(index.get((r, unc, REFERENCE_VARIANT if c.partition('/')[0] in
                                           REFERENCE_CONTROLLERS else variant, c)))
                          for c in region_columns(r, modes, controllers)]
            rows.append((block, f'ours, {variant}', cells))
    return rows


def format_table2(cases, regions, uncertainties, variants, horizon, period,
                  modes=None, controllers=None) -> str:
    """Return the Table 2 layout of the rotor speed tracking errors as text.

    ``controllers``: the columns of each region (see :func:`region_columns`).
    """
    width = 9 if not modes or len(modes) < 2 else 17
    label = 28
    head1 = ' ' * label
    head2 = f'{"Rotor speed tracking error":<{label}}'
    for r in regions:
        names = region_columns(r, modes, controllers)
        span = width * len(names) + 1
        head1 += '|' + f'{REGION_TITLE[r]:^{span}}'
        head2 += '|' + ''.join(f'{_column_name(n):>{width}}' for n in names) + ' '
    lines = [f'Table 2. RMS of omega_r - omega_ref [rad/s] over the whole run '
             f'(horizon {horizon:g} s, control period {period:g} s)', head1.rstrip(),
             head2.rstrip()]
    last_block = None
    for block, row, cells in table2_rows(cases, regions, uncertainties, variants, modes,
                                         controllers):
        if block != last_block:
            lines.append(block)
            last_block = block
        text = f'  {row:<{label - 2}}'
        i = 0
        for r in regions:
            k = len(region_columns(r, modes, controllers))
            text += '|' + ''.join(f'{c:>{width}}' for c in cells[i:i + k]) + ' '
            i += k
        lines.append(text.rstrip())
    return '\n'.join(lines)


def details_rows(cases: list[Case], transient: float) -> tuple[list[str], list[list[str]]]:
    """Return the header and rows of the per-case details table."""
    head = ['region', 'controller', 'uncertainty', 'variant', 'status', 'simulated s',
            'RMS whole', f'RMS t>{transient:g}s', f'max abs e t>{transient:g}s',
            'RMS vs min(ref,rated)', f'same t>{transient:g}s', 'max omega_r', 'max P_e MW',
            'P_e > rated s',
            'torque limit s', 'pitch max s', 'pitch min s', 'RMS holdable wind',
            'RMS not holdable', 'not holdable s']
    rows = []
    for c in cases:
        if c.half or c.status == 'not available':
            continue
        m = c.metrics

        def f(key, digits=4, m=m):
            v = m.get(key)
            if v is None or (isinstance(v, float) and not math.isfinite(v)):
                return '-'
            return f'{v:.{digits}f}'

        def mw(v):
            return '-' if v is None or not math.isfinite(v) else f'{v / 1e6:.2f}'
        rows.append([str(c.region), c.column, 'on' if c.uncertainty else 'off', c.variant,
                     c.status, f('horizon_s', 2), f('rms_tracking_error'),
                     f('rms_tracking_error_after_transient'),
                     f('max_abs_tracking_error_after_transient'),
                     f('rms_error_capped_reference'),
                     f('rms_error_capped_reference_after_transient'), f('max_rotor_speed'),
                     mw(m.get('max_electrical_power')), f('time_above_rated_power_s', 1),
                     f('time_at_torque_limit_s', 2), f('time_at_max_pitch_s', 2),
                     f('time_at_min_pitch_s', 2), f('rms_where_holdable'),
                     f('rms_where_not_holdable'), f('time_not_holdable_s', 2)])
    return head, rows


def _load_cell(metrics: dict, key: str, digits: int) -> str:
    v = (metrics or {}).get(key)
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return '-'
    return f'{v:,.{digits}f}' if abs(v) >= 1e4 else f'{v:.{digits}f}'


def loads_rows(cases: list[Case], transient: float) -> tuple[list[str], list[list[str]]]:
    """Load and actuator figures of every run (whole run, and DELs after the transient)."""
    from .loads import LOAD_COLUMNS
    head = ['region', 'controller', 'uncertainty', 'variant'] + [h for _, h, _ in LOAD_COLUMNS]
    head += [f'tower DEL t>{transient:g}s', f'shaft DEL t>{transient:g}s']
    rows = []
    for c in cases:
        if c.half or c.status == 'not available' or not c.metrics:
            continue
        whole = c.metrics.get('loads', {})
        late = c.metrics.get('loads_after_transient', {})
        rows.append([str(c.region), c.column, 'on' if c.uncertainty else 'off', c.variant]
                    + [_load_cell(whole, k, d) for k, _, d in LOAD_COLUMNS]
                    + [_load_cell(late, 'tower_base_del_Nm', 0),
                       _load_cell(late, 'shaft_del_Nm', 0)])
    return head, rows


def convergence_rows(cases: list[Case]) -> tuple[list[str], list[list[str]]]:
    """Return the header and rows of the half-period convergence table."""
    full = {(c.region, c.uncertainty, c.variant, c.column): c for c in cases if not c.half}
    head = ['region', 'controller', 'uncertainty', 'variant', 'period s', 'RMS', 'RMS at T/2',
            'change %', 'RMS t>10s', 'at T/2', 'change %', '< 2 %']
    rows = []
    for h in cases:
        if not h.half:
            continue
        c = full.get((h.region, h.uncertainty, h.variant, h.column))
        if c is None:
            continue
        cells = [str(c.region), c.column, 'on' if c.uncertainty else 'off', c.variant,
                 f'{c.period:g}']
        ok = c.status == 'completed' and h.status == 'completed'
        verdicts = []
        for key in ('rms_tracking_error', 'rms_tracking_error_after_transient'):
            a, b = c.metrics.get(key), h.metrics.get(key)
            if ok and a is not None and b is not None and math.isfinite(a) and math.isfinite(b) \
                    and a > 0:
                change = abs(b - a) / a
                verdicts.append(change < CONVERGENCE_TOLERANCE)
                cells += [f'{a:.4f}', f'{b:.4f}', f'{100 * change:.2f}']
            else:
                verdicts.append(False)
                cells += [_cell(c, key), _cell(h, key), '-']
        cells.append('yes' if all(verdicts) else 'NO')
        rows.append(cells)
    return head, rows


def table2_markdown(cases, regions, uncertainties, variants, modes=None,
                    controllers=None) -> str:
    """Return the Table 2 layout of the rotor speed tracking errors as Markdown.

    ``controllers``: the columns of each region (see :func:`region_columns`).
    """
    head = ['Rotor speed tracking error', '']
    for r in regions:
        head += [f'{_column_name(c)} (R{"II" if r == 2 else "III"})'
                 for c in region_columns(r, modes, controllers)]
    rows = [[block, label] + cells
            for block, label, cells in table2_rows(cases, regions, uncertainties, variants,
                                                   modes, controllers)]
    return md_table(head, rows)

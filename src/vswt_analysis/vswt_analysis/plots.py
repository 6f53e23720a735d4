"""The figures of the comparisons (matplotlib, Agg backend): Table 2 and scenario sets.

:func:`make_plots` draws the equivalents of the paper's Figs 15-22 from the runs of
``vswt compare``; :func:`make_set_plots` the power curve and DEL bars of a scenario set.
"""

from __future__ import annotations

import os

import numpy as np

from .cases import Case
from .table2 import REFERENCE_CONTROLLERS, REGION_CONTROLLERS

#: Line colour of each controller in every comparison figure.
COLORS = {'swtc': 'tab:blue', 'pi': 'tab:brown', 'qft': 'tab:orange', 'smc': 'tab:green',
           'qsmc': 'tab:red', 'rosco': 'tab:purple'}


def make_plots(cases: list[Case], plot_dir: str, turbine, controllers=None) -> list[str]:
    """Figs 15-22 equivalents for every (uncertainty, variant) case; returns the files.

    ``controllers`` maps a region to its controllers (default:
    :data:`vswt_analysis.table2.REGION_CONTROLLERS`).
    """
    columns = controllers or REGION_CONTROLLERS
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from vswt_common import topics
    from vswt_common.reference import optimal_rotor_speed

    written = []
    groups: dict = {}
    done = [c for c in cases if not c.half and c.series is not None]
    # several control-side winds: a figure set per wind (the same controllers in each)
    winds = sorted({c.wind_measurement or '' for c in done})
    for c in done:
        if c.controller not in REFERENCE_CONTROLLERS:
            groups.setdefault((c.uncertainty, c.variant, c.wind_measurement or ''),
                              {})[(c.region, c.controller)] = c
    for c in done:            # ROSCO's one run per case is drawn with every variant
        if c.controller in REFERENCE_CONTROLLERS:
            wind = c.wind_measurement or ''
            keys = [k for k in groups if k[0] == c.uncertainty and k[2] == wind] or [
                (c.uncertainty, c.variant, wind)]
            for key in keys:
                groups.setdefault(key, {})[(c.region, c.controller)] = c
    for (unc, variant, wind), runs in sorted(groups.items()):
        suffix = f'_{wind}' if len(winds) > 1 else ''
        sub = os.path.join(plot_dir,
                           f'{"with" if unc else "without"}_uncertainty_{variant}{suffix}')
        os.makedirs(sub, exist_ok=True)
        tag = f'{"with" if unc else "without"} uncertainty, {variant}' + (
            f', control-side wind {wind}' if suffix else '')

        def series(c, topic, name):
            s = c.series[topic]
            return s.time, s[name]

        def save(fig, name, sub=sub):
            path = os.path.join(sub, name)
            fig.tight_layout()
            fig.savefig(path, dpi=110)
            plt.close(fig)
            written.append(path)

        def region_runs(region, runs=runs):
            return [(ctrl, runs[(region, ctrl)]) for ctrl in columns[region]
                    if (region, ctrl) in runs]

        def note_missing(ax, region, runs=runs):
            missing = [c.upper() for c in columns[region]
                       if (region, c) not in runs]
            if missing:
                ax.text(0.01, 0.02, 'not run / not available: ' + ', '.join(missing),
                        transform=ax.transAxes, fontsize=8, color='gray')

        for region, fig_no, name in ((2, 15, 'fig15_rotor_speed_region2.png'),
                                     (3, 16, 'fig16_rotor_speed_region3.png')):
            rr = region_runs(region)
            if not rr:
                continue
            fig, ax = plt.subplots(figsize=(8, 4.5))
            t, v = series(rr[0][1], topics.PLANT_STATE, 'wind_speed')   # true wind
            ref = optimal_rotor_speed(v, turbine) if region == 2 else \
                np.full_like(t, turbine.rated_rotor_speed)
            ax.plot(t, ref, 'k--', lw=1.2, label='omega_opt' if region == 2 else 'omega_rated')
            for ctrl, c in rr:
                tt, w = series(c, topics.ROTOR_SPEED, 'rotor_speed')
                ax.plot(tt, w, color=COLORS.get(ctrl), lw=1.0, label=ctrl.upper())
            ax.set(xlabel='t [s]', ylabel='omega_r [rad/s]',
                   title=f'Fig. {fig_no}: rotor speed tracking, '
                         f'Region {"II" if region == 2 else "III"} ({tag})')
            note_missing(ax, region)
            ax.legend(loc='upper right', fontsize=8)
            ax.grid(alpha=0.3)
            save(fig, name)

        rr = region_runs(2)
        if rr:
            fig, ax = plt.subplots(figsize=(8, 4.5))
            for ctrl, c in rr:
                tt, u = series(c, topics.COMMAND, 'generator_torque_ref')
                ax.plot(tt, u / 1e3, color=COLORS.get(ctrl), lw=0.8, label=ctrl.upper())
            for s in (-1, 1):
                ax.axhline(s * turbine.max_generator_torque / 1e3, color='k', ls=':', lw=0.8)
            ax.set(xlabel='t [s]', ylabel='T_g,ref [kN m]',
                   title=f'Fig. 17: torque control effort u2 = T_g,ref, Region II ({tag})')
            note_missing(ax, 2)
            ax.legend(loc='upper right', fontsize=8)
            ax.grid(alpha=0.3)
            save(fig, 'fig17_torque_effort_region2.png')
        rr = region_runs(3)
        if rr:
            fig, ax = plt.subplots(figsize=(8, 4.5))
            for ctrl, c in rr:
                tt, u = series(c, topics.COMMAND, 'pitch_ref_deg')
                ax.plot(tt, u, color=COLORS.get(ctrl), lw=0.8, label=ctrl.upper())
            for lim in (turbine.min_pitch_deg, turbine.max_pitch_deg):
                ax.axhline(lim, color='k', ls=':', lw=0.8)
            ax.set(xlabel='t [s]', ylabel='theta_ref [deg]',
                   title=f'Fig. 18: pitch control effort u1 = theta_ref, Region III ({tag})')
            note_missing(ax, 3)
            ax.legend(loc='upper right', fontsize=8)
            ax.grid(alpha=0.3)
            save(fig, 'fig18_pitch_effort_region3.png')

        for fig_no, name, pairs in (
                (19, 'fig19_power_vs_wind_qsmc.png', ((2, 'qsmc'), (3, 'qsmc'))),
                (20, 'fig20_power_vs_wind_swtc_pi.png', ((2, 'swtc'), (3, 'pi')))):
            fig, ax = plt.subplots(figsize=(8, 4.5))
            drawn = []
            for region, ctrl in pairs:
                c = runs.get((region, ctrl))
                if c is None:
                    continue
                s = c.series[topics.PLANT_STATE]
                ax.plot(s['wind_speed'], s['electrical_power'] / 1e6, '.', ms=1.5,
                        label=f'{ctrl.upper()} (Region {"II" if region == 2 else "III"})')
                drawn.append(ctrl)
            ax.axhline(turbine.nominal_power / 1e6, color='k', ls=':', lw=0.8,
                       label='P_e,nom')
            if not drawn:
                ax.text(0.5, 0.5, f'{"QSMC" if fig_no == 19 else "SWTC and PI"}: '
                        f'not run or not available', ha='center', transform=ax.transAxes)
            ax.set(xlabel='v_w [m/s]', ylabel='P_e [MW]',
                   title=f'Fig. {fig_no}: power output vs wind speed ({tag})')
            ax.legend(loc='upper left', fontsize=8, markerscale=6)
            ax.grid(alpha=0.3)
            save(fig, name)

        for region, fig_no, name in ((2, 21, 'fig21_tracking_error_region2.png'),
                                     (3, 22, 'fig22_tracking_error_region3.png')):
            rr = region_runs(region)
            if not rr:
                continue
            fig, ax = plt.subplots(figsize=(8, 4.5))
            for ctrl, c in rr:
                tt, w = series(c, topics.ROTOR_SPEED, 'rotor_speed')
                t2, v = series(c, topics.PLANT_STATE, 'wind_speed')   # true wind
                n = min(len(tt), len(t2))
                ref = optimal_rotor_speed(v[:n], turbine) if region == 2 else \
                    turbine.rated_rotor_speed
                ax.plot(tt[:n], w[:n] - ref, color=COLORS.get(ctrl), lw=0.9, label=ctrl.upper())
            ax.axhline(0.0, color='k', lw=0.6)
            ax.set(xlabel='t [s]', ylabel='omega_r - omega_ref [rad/s]',
                   title=f'Fig. {fig_no}: rotor speed tracking error, Region '
                         f'{"II" if region == 2 else "III"} ({tag})')
            note_missing(ax, region)
            ax.legend(loc='upper right', fontsize=8)
            ax.grid(alpha=0.3)
            save(fig, name)
    return written


def plot_data(case) -> dict | None:
    """1-s averages of hub wind and electrical power (for the power curve)."""
    from vswt_common import topics
    if case.series is None:
        return None
    s = case.series[topics.PLANT_STATE]
    n = len(s.time)
    if n < 2:
        return None
    per = max(1, int(round(1.0 / float(np.median(np.diff(s.time))))))
    k = n // per
    wind = s['wind_speed'][:k * per].reshape(k, per).mean(axis=1)
    power = s['electrical_power'][:k * per].reshape(k, per).mean(axis=1)
    return {'wind': wind, 'power': power}


def _column_title(column: str) -> str:
    """``'QSMC/estimator'``: a column (controller, or controller/wind) in a legend."""
    ctrl, sep, mode = column.partition('/')
    return ctrl.upper() + sep + mode


def make_set_plots(cases, rows, plot_dir: str, turbine) -> list[str]:
    """Write the run-set plots into ``plot_dir``; return their paths."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    os.makedirs(plot_dir, exist_ok=True)
    written = []
    ctrls = list(dict.fromkeys(r['controller'] for r in rows))
    fig, ax = plt.subplots(figsize=(8, 5))
    for ctrl in ctrls:
        pts = [c.plot for c in cases if (getattr(c, 'column', '') or c.controller) == ctrl
               and c.status == 'completed' and getattr(c, 'plot', None)]
        if pts:
            ax.plot(np.concatenate([p['wind'] for p in pts]),
                    np.concatenate([p['power'] for p in pts]) / 1e6, '.', ms=2, alpha=0.5,
                    color=COLORS.get(ctrl.partition('/')[0]), label=_column_title(ctrl))
    ax.axhline(turbine.nominal_power / 1e6, color='k', ls=':', lw=0.8, label='P_e,nom')
    ax.set(xlabel='hub wind, 1-s mean [m/s]', ylabel='P_e, 1-s mean [MW]',
           title='Power against wind, every completed turbulent run')
    ax.legend(fontsize=8, markerscale=5)
    ax.grid(alpha=0.3)
    path = os.path.join(plot_dir, 'power_curve.png')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)

    speeds = sorted({r['mean_speed'] for r in rows})
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    width = 0.8 / max(1, len(ctrls))
    for ax, key, title in ((axes[0], 'loads_after_transient.tower_base_del_Nm',
                            'tower-base fore-aft DEL'),
                           (axes[1], 'loads_after_transient.shaft_del_Nm', 'shaft torque DEL')):
        for i, ctrl in enumerate(ctrls):
            vals = []
            for v in speeds:
                match = [r for r in rows if r['mean_speed'] == v and r['controller'] == ctrl]
                vals.append(match[0]['values'][key] / 1e6 if match else float('nan'))
            ax.bar(np.arange(len(speeds)) + (i - (len(ctrls) - 1) / 2) * width, vals,
                   width, color=COLORS.get(ctrl.partition('/')[0]), label=_column_title(ctrl))
        ax.set_xticks(np.arange(len(speeds)), [f'{v:g} m/s' for v in speeds])
        ax.set(ylabel='DEL [MN m] (m = 4, 1 Hz, after the transient)', title=title)
        ax.grid(alpha=0.3, axis='y')
    axes[0].legend(fontsize=8)
    path = os.path.join(plot_dir, 'del_bars.png')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)
    return written

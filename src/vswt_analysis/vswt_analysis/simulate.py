"""In-process closed-loop runs of the sliding-mode laws (QSMC, SMC) on the plant model.

A study harness without ROS: the law of :mod:`vswt_controller.qsmc` or
:mod:`vswt_controller.smc` steps the model of :mod:`vswt_plant` directly
(:func:`simulate_in_process`); :func:`study_table` runs every combination, and
``python -m vswt_analysis.simulate`` prints the in-process table of
docs/controllers_sliding.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vswt_controller.qsmc import (
    CONTROLLERS,
    PAPER_WIND,
    PAPER_X0,
    make_controller,
    settings_from_files,
    variant_files,
)


@dataclass
class InProcessResult:
    """Trajectory and figures of one in-process run (see :func:`simulate_in_process`)."""

    time: np.ndarray
    rotor_speed: np.ndarray
    reference: np.ndarray
    command: np.ndarray
    wind: np.ndarray
    surface: np.ndarray
    metrics: dict
    weights: dict
    controller: object = None


def simulate_in_process(params, controller, region, settings=None, *, horizon=100.0,
                        period=0.01, uncertainty=False, disturbance_estimate='nfdo',
                        state_estimate='true', x0=PAPER_X0, wind=None, transient=10.0,
                        substeps=4):
    """Run the closed loop of one sliding-mode law with the model of :mod:`vswt_plant`.

    Parameters
    ----------
    params : TurbineParameters
    controller : {'qsmc', 'smc'}
    region : {2, 3}
    settings : QsmcParameters or SmcParameters, optional
    horizon, period : float
        Simulated time and control period [s].
    uncertainty : bool
        Friction (19) and d(t) of :class:`vswt_plant.model.Uncertainty` (defaults) in
        the plant.
    disturbance_estimate : {'nfdo', 'true', 'none'}
        What the law gets as T̂_Fd: ``'nfdo'`` a stand-in for the NFDO of eqs (41)-(42)
        run on the true state (then eq. 46 makes its error obey dT̃/dt = dT/dt - D_f T̃
        with D_f = 2 I, i.e. T̂ is T_Fd through a first-order lag of 0.5 s), ``'true'``
        T_Fd itself, ``'none'`` zeros.
    state_estimate : {'true', 'decaying'}
        x̂ = x, or x̂ = x + (x̂0 - x0) exp(-t / 1 s) with the paper's observer start
        x̂0 = [0.5 0 ... 0] (a stand-in for the SMO's initial error).
    x0 : array_like, shape (8,)
        Initial plant state (the paper's [1.26 0 ... 0] by default).
    wind : callable, optional
        ``wind(t)`` [m/s]; the paper's wind of the region by default.
    transient : float
        Start of the "after transient" figures [s].

    Returns
    -------
    InProcessResult
        ``command`` is the law's output (before the plant), ``surface`` S̄ (QSMC) or S
        (SMC) at each step; ``metrics``: ``rms`` (whole run), ``rms_late`` (t > transient),
        ``max_late``,
        ``time_at_limit_s`` (control input at one of its limits), ``mean_step_change``
        (mean |u_c,k - u_c,k-1|, a chattering figure, t > transient), ``max_weight_norm``.
    """
    import math

    from vswt_common.reference import optimal_rotor_speed
    from vswt_plant.integrate import simulate
    from vswt_plant.model import TurbineModel, Uncertainty

    model = TurbineModel(params)
    law = make_controller(params, controller, region, settings, period)
    unc = Uncertainty() if uncertainty else None
    if wind is None:
        mean, amp, freq = PAPER_WIND[region]

        def wind(t):
            return mean + amp * math.sin(freq * t)
    x0 = np.asarray(x0, dtype=float)
    xhat0 = np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    lag = 1.0 - math.exp(-2.0 * period)
    state = {'d': np.zeros(8)}
    norms: dict[str, list[float]] = {k: [] for k in law.networks}
    commands, surface = [], []
    key = 'S_bar' if controller == 'qsmc' else 'S'

    def fn(t, x):
        if disturbance_estimate == 'none' or unc is None:
            d = None
        else:
            true = model.uncertainty_term(x, t, unc)
            if disturbance_estimate == 'true':
                d = true
            else:
                d = state['d']
                state['d'] = d + lag * (true - d)     # for the next step
        xhat = x if state_estimate == 'true' else x + (xhat0 - x0) * math.exp(-t)
        u = law.step(t, float(x[0]), xhat, wind(t), d)
        for k, net in law.networks.items():
            norms[k].append(float(np.linalg.norm(net.weights)))
        commands.append(u)
        surface.append(law.diagnostics[key])
        return u

    res = simulate(model, x0, horizon, period, fn, wind, uncertainty=unc, substeps=substeps)
    t = res.time[:-1]
    y = res.states[:-1, 0]
    ref = (optimal_rotor_speed(res.wind_speed, params) if region == 2
           else np.full(t.size, params.rated_rotor_speed))
    err = y - ref
    late = t > transient
    idx = law.index
    command_array = np.array(commands)           # the law's own output (before the plant)
    uc = command_array[:, idx]
    at_limit = (uc >= law.upper[idx] - 1e-9 * max(1.0, abs(law.upper[idx]))) | \
               (uc <= law.lower[idx] + 1e-9 * max(1.0, abs(law.lower[idx])))
    du = np.abs(np.diff(uc))[late[1:]] if late[1:].any() else np.array([np.nan])

    def rms(a):
        return float(np.sqrt(np.mean(a * a))) if a.size else float('nan')

    metrics = {
        'rms': rms(err), 'rms_late': rms(err[late]),
        'max_late': float(np.max(np.abs(err[late]))) if late.any() else float('nan'),
        'time_at_limit_s': float(np.count_nonzero(at_limit) * period),
        'mean_step_change': float(np.mean(du)),
        'max_weight_norm': max((max(v) for v in norms.values() if v), default=0.0),
    }
    return InProcessResult(t, y, ref, command_array, res.wind_speed, np.array(surface), metrics,
                           {k: np.array(v) for k, v in norms.items()}, law)


def study_table(horizon=100.0, period=0.01, regions=(2, 3), variants=('literal', 'corrected'),
                controllers=CONTROLLERS, uncertainties=(False, True),
                disturbance_estimate='nfdo', state_estimate='true', params=None,
                on_row=None):
    """Run every combination in-process; return a list of row dicts.

    ``on_row(row)`` is called as each one is done.
    """
    from vswt_common.turbine import load_turbine_parameters
    params = load_turbine_parameters() if params is None else params
    rows = []
    for region in regions:
        for controller in controllers:
            for variant in variants:
                files = variant_files(controller, variant, region)
                settings = settings_from_files(controller, files)
                for unc in uncertainties:
                    r = simulate_in_process(params, controller, region, settings,
                                            horizon=horizon, period=period, uncertainty=unc,
                                            disturbance_estimate=disturbance_estimate,
                                            state_estimate=state_estimate)
                    rows.append({'region': region, 'controller': controller,
                                 'variant': variant, 'uncertainty': unc,
                                 'files': [f.split('config/')[-1] for f in files],
                                 **r.metrics})
                    if on_row is not None:
                        on_row(rows[-1])
    return rows


def main(argv=None) -> int:
    """``python -m vswt_analysis.simulate``: the in-process table of docs/controllers_sliding.md."""
    import argparse
    import json
    parser = argparse.ArgumentParser(prog='python -m vswt_analysis.simulate',
                                     description='In-process runs of QSMC and SMC (no ROS).')
    parser.add_argument('--horizon', type=float, default=100.0)
    parser.add_argument('--period', type=float, default=0.01)
    parser.add_argument('--region', choices=('2', '3', 'both'), default='both')
    parser.add_argument('--variant', choices=('literal', 'corrected', 'both'), default='both')
    parser.add_argument('--controller', choices=CONTROLLERS + ('both',), default='both')
    parser.add_argument('--uncertainty', choices=('off', 'on', 'both'), default='both')
    parser.add_argument('--disturbance-estimate', choices=('nfdo', 'true', 'none'),
                        default='nfdo')
    parser.add_argument('--state-estimate', choices=('true', 'decaying'), default='true')
    parser.add_argument('--json', action='store_true')
    a = parser.parse_args(argv)
    def pick(v, all_):
        return (all_ if v == 'both' else (v,))

    def show(r):
        if not a.json:
            print(f'{r["region"]:>6} {r["controller"]:>5} {r["variant"]:>9} '
                  f'{"with" if r["uncertainty"] else "without":>7} {r["rms"]:8.4f} '
                  f'{r["rms_late"]:9.5f} {r["max_late"]:9.5f} {r["time_at_limit_s"]:8.2f}s '
                  f'{r["mean_step_change"]:10.4g} {r["max_weight_norm"]:7.3f}', flush=True)
    if not a.json:
        print(f'in-process, horizon {a.horizon:g} s, period {a.period:g} s, x0 = [1.26 0 ... 0], '
              f'x_hat: {a.state_estimate}, T_hat_Fd: {a.disturbance_estimate}')
        print(f'{"region":>6} {"law":>5} {"variant":>9} {"uncert.":>7} {"RMS":>8} '
              f'{"RMS t>10":>9} {"max t>10":>9} {"at limit":>9} {"mean|du|":>10} {"max|W|":>7}',
              flush=True)
    rows = study_table(a.horizon, a.period,
                       tuple(int(r) for r in pick(a.region, ('2', '3'))),
                       pick(a.variant, ('literal', 'corrected')),
                       pick(a.controller, CONTROLLERS),
                       tuple(u == 'on' for u in pick(a.uncertainty, ('off', 'on'))),
                       a.disturbance_estimate, a.state_estimate, on_row=show)
    if a.json:
        print(json.dumps(rows, indent=2))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

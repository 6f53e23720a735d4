#!/usr/bin/env python3
"""RMS of dv/dt, d2v/dt2 and d3v/dt3 of the wind as the sliding-mode laws see it.

SMC and QSMC differentiate the wind through the causal least-squares polynomial fit of
``vswt_controller.smc.PolynomialDifferentiator`` (0.5 s window, degree 4, the laws'
``reference.window`` and ``reference.degree``). This script runs one case on the core
engine (the graph's numbers, in process) and passes three winds through that same fit:

- the hub point's wind (``/truth/wind`` ``hub_wind_speed``),
- the rotor-effective wind the plant feels (``/truth/wind`` ``wind_speed``),
- the wind estimator's ``/wind`` (``wind_measurement: estimator``, fed back to the law).

Run (docs/rotor_wind.md)::

    .venv/bin/python tools/wind_derivatives.py                      # 14 m/s, 200 s, seed 1
    .venv/bin/python tools/wind_derivatives.py --plant-wind hub_point   # the plant as before
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def fit_derivatives(values, period, window, degree):
    """Return (n, 3): dv/dt, d2v/dt2, d3v/dt3 of each sample through the causal fit."""
    from vswt_controller.smc import PolynomialDifferentiator
    fit = PolynomialDifferentiator(period, window, degree, order=3)
    return np.array([fit.update(v)[1:4] for v in values])


def run_case(args):
    """Run the case on the core engine; return (period [s], {name: wind series})."""
    from vswt_bringup import engine, launch
    from vswt_common import topics
    from vswt_common.config import params_from_data
    from vswt_common.simtime import period_to_ns
    extra = {'wind': {'plant_wind': args.plant_wind,
                      'turbulence': {'mean_speed': args.mean_speed, 'seed': args.seed}}}
    if args.region is not None:
        extra['/**'] = {'region': args.region}
    variants = ROOT / 'config' / 'variants' / 'corrected'     # as the turbulent set runs
    files = [str(f) for f in (variants / f'{args.controller}.yaml',
                              variants / f'{args.controller}_region{args.region}.yaml')
             if f.is_file()]
    options = launch.RunOptions(scenario=str(ROOT / 'config' / 'scenarios' / 'turbulent.yaml'),
                                controller=args.controller, horizon=args.horizon,
                                wind_measurement='estimator', extra_params=extra,
                                extra_files=files, progress=False, engine='core')
    graph = launch.Graph(options)
    with tempfile.TemporaryDirectory() as tmp:
        params = graph.launch_params(str(Path(tmp) / 'bag'), False, '')
    setups = graph.setups(params_from_data(params, '<launcher>'))
    code, message, _, recording = engine.run_core(graph, setups)
    if code != 0:
        raise SystemExit(f'wind_derivatives: the case stopped: {message}')
    truth = np.column_stack([recording.column(topics.TRUE_WIND, name)
                             for name in ('wind_speed', 'hub_wind_speed')])
    estimate = recording.column(topics.WIND, 'wind_speed')
    period = period_to_ns(setups['clock'].values['control_period']) * 1e-9
    return period, {'hub point': truth[:, 1],
                    f'the plant\'s wind ({args.plant_wind.replace("_", "-")})': truth[:, 0],
                    'estimator /wind': estimate}


def _figure(x: float) -> str:
    """Three significant digits, thousands separated."""
    return f'{x:,.0f}' if abs(x) >= 100.0 else f'{x:.3g}'


def main(argv=None) -> int:
    """Print the table of docs/rotor_wind.md."""
    p = argparse.ArgumentParser(description=__doc__.split('\n', 1)[0])
    p.add_argument('--mean-speed', type=float, default=14.0, help='V_hub [m/s] (14)')
    p.add_argument('--seed', type=int, default=1, help='turbulence seed (1)')
    p.add_argument('--horizon', type=float, default=200.0, help='simulated time [s] (200)')
    p.add_argument('--controller', default='smc',
                   help='the law of the loop, its corrected variant (smc)')
    p.add_argument('--region', type=int, default=3, help='its region (3)')
    p.add_argument('--plant-wind', default='rotor_effective',
                   choices=('rotor_effective', 'hub_point'), help='wind.plant_wind')
    p.add_argument('--window', type=float, default=0.5, help='fit window [s] (0.5)')
    p.add_argument('--degree', type=int, default=4, help='fit degree (4)')
    p.add_argument('--transient', type=float, default=10.0, help='start-up transient [s]')
    args = p.parse_args(argv)
    from vswt_common.config import ConfigError
    try:
        period, winds = run_case(args)
    except ConfigError as exc:
        print(f'wind_derivatives: {exc}', file=sys.stderr)
        return 2
    n = len(next(iter(winds.values())))
    after = np.arange(n) * period > args.transient
    print(f'{args.horizon:g} s, NTM B {args.mean_speed:g} m/s, seed {args.seed}, '
          f'{args.controller} (region {args.region}) with the estimator, plant_wind: '
          f'{args.plant_wind}; causal fit {args.window:g} s, degree {args.degree}')
    print('| wind | RMS dv/dt m/s^2 | d2v/dt2 m/s^3 | d3v/dt3 m/s^4 | t > 10 s: dv/dt | '
          'd2v/dt2 | d3v/dt3 | std v m/s |')
    print('|---|---:|---:|---:|---:|---:|---:|---:|')
    for name, v in winds.items():
        d = fit_derivatives(v, period, args.window, args.degree)
        whole = np.sqrt(np.mean(d ** 2, axis=0))
        late = np.sqrt(np.mean(d[after] ** 2, axis=0))
        cells = ' | '.join(_figure(x) for x in (*whole, *late))
        print(f'| {name} | {cells} | {np.std(v):.3f} |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

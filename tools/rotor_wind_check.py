#!/usr/bin/env python3
"""The rotor filter against the disk mean of a full Veers field (docs/rotor_wind.md).

For each mean speed: the variance ratio var(rotor-effective) / var(hub point) that the
coherence predicts (sum of S(f) chi(f) over sum of S(f) on the series' bins), the mean
over seeds of the two-point synthesis that the plant uses (``ntm_rotor_series``), and the
mean over seeds of the disk mean of a full Veers field on a square grid over the rotor
(``veers_disk_field``, with its own expectation from the grid's coherence sums); then the
same per frequency band above 0.1 Hz, the hub-to-disk coherence, the bias of the cube-root
mean (mean of u^3)^(1/3) against the plain disk mean, and the time to generate a 600 s
case at 100 Hz.

Run::

    .venv/bin/python tools/rotor_wind_check.py [--seeds 20] [--grid 6]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BANDS = ((0.1, 0.3), (0.3, 1.0), (1.0, 2.5))


def main(argv=None) -> int:
    """Print the tables of docs/rotor_wind.md."""
    from vswt_common.turbine import load_turbine_parameters
    from vswt_wind import rotor
    from vswt_wind.profiles import (
        kaimal_spectrum,
        make_profile,
        ntm_rotor_series,
        ntm_sigma,
        turbulence_scale_parameter,
    )
    p = argparse.ArgumentParser(description=__doc__.split('\n', 1)[0])
    p.add_argument('--speeds', type=float, nargs='+', default=[8.0, 14.0, 18.0])
    p.add_argument('--seeds', type=int, default=20, help='seeds per figure (20)')
    p.add_argument('--grid', type=int, default=6, help='Veers grid points per radius (6)')
    p.add_argument('--time-step', type=float, default=0.2,
                   help='time step of the check series [s] (0.2: bands up to 2.5 Hz)')
    a = p.parse_args(argv)
    turbine = load_turbine_parameters(ROOT / 'config' / 'turbine.yaml')
    radius = turbine.rotor_radius
    length = 8.1 * turbulence_scale_parameter(turbine.hub_height)
    n = int(round(600.0 / a.time_step))
    freqs = np.arange(n // 2 + 1) / (n * a.time_step)
    points = rotor.disk_grid(radius, a.grid)
    dist = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    print(f'R = {radius:g} m, L_c = {length:g} m, NTM class B, 600 s at {a.time_step:g} s, '
          f'{a.seeds} seeds, Veers grid {len(points)} points ({a.grid} per radius)')
    print('| V_hub | sigma_1 | var ratio: coherence | two-point | Veers grid | grid '
          'expectation | ' + ' | '.join(f'{lo:g}-{hi:g} Hz: chi, two-point, Veers'
                                         for lo, hi in BANDS)
          + ' | hub-disk coherence 0.1-0.3 Hz: gamma, two-point, Veers '
            '| cube-root mean - plain mean m/s |')
    print('|' + '---:|' * (8 + len(BANDS)))
    for v in a.speeds:
        sigma = ntm_sigma(v, 'B')
        s = kaimal_spectrum(freqs, sigma, v, length)
        s[0] = s[-1] = 0.0
        chi = rotor.disk_coherence(freqs, v, length, radius)
        gamma = rotor.hub_disk_coherence(freqs, v, length, radius)
        kappa = rotor.coherence_decay(freqs, v, length)
        grid_chi = np.array([np.exp(-k * dist).mean() for k in kappa])
        two, veers = [], []
        two_band, veers_band = [], []
        two_cross, veers_cross = [], []
        cube = []
        lo_band = (freqs >= BANDS[0][0]) & (freqs < BANDS[0][1])
        for seed in range(a.seeds):
            hub, _, rot, _ = ntm_rotor_series(n, a.time_step, v, sigma, length, seed, radius)
            h, d = np.fft.rfft(hub - hub.mean()), np.fft.rfft(rot - rot.mean())
            two.append(rot.var() / hub.var())
            two_band.append([np.mean(np.abs(d[m]) ** 2 / np.abs(h[m]) ** 2) for m in
                             [(freqs >= lo) & (freqs < hi) for lo, hi in BANDS]])
            two_cross.append(np.mean(np.real(d * np.conj(h))[lo_band] / np.abs(h[lo_band]) ** 2))
            vh, vd, field = rotor.veers_disk_field(
                n, a.time_step, lambda f, sg=sigma, vv=v: kaimal_spectrum(f, sg, vv, length),
                v, length, seed, radius, a.grid, full=True)
            h, d = np.fft.rfft(vh), np.fft.rfft(vd)
            veers.append(vd.var() / vh.var())
            veers_band.append([np.mean(np.abs(d[m]) ** 2 / np.abs(h[m]) ** 2) for m in
                               [(freqs >= lo) & (freqs < hi) for lo, hi in BANDS]])
            veers_cross.append(np.mean(np.real(d * np.conj(h))[lo_band]
                                       / np.abs(h[lo_band]) ** 2))
            u = v + field
            cube.append(np.mean(np.cbrt(np.mean(u ** 3, axis=0)) - np.mean(u, axis=0)))
        two_band, veers_band = np.mean(two_band, axis=0), np.mean(veers_band, axis=0)
        cells = [f'{v:g}', f'{sigma:.3f}', f'{(s * chi).sum() / s.sum():.3f}',
                 f'{np.mean(two):.3f} ± {np.std(two) / np.sqrt(len(two)):.3f}',
                 f'{np.mean(veers):.3f} ± {np.std(veers) / np.sqrt(len(veers)):.3f}',
                 f'{(s * grid_chi).sum() / s.sum():.3f}']
        for i, (lo, hi) in enumerate(BANDS):
            m = (freqs >= lo) & (freqs < hi)
            cells.append(f'{chi[m].mean():.2e}, {two_band[i]:.2e}, {veers_band[i]:.2e} '
                         f'(grid {grid_chi[m].mean():.2e})')
        cells.append(f'{gamma[lo_band].mean():.3f}, {np.mean(two_cross):.3f}, '
                     f'{np.mean(veers_cross):.3f}')
        cells.append(f'{np.mean(cube):+.3f}')
        print('| ' + ' | '.join(cells) + ' |')
    params = {'mean_speed': 14.0, 'turbulence_class': 'B', 'seed': 1, 'duration': 600.0,
              'time_step': 0.01, 'hub_height': turbine.hub_height}
    make_profile('turbulence', params, rotor_radius=radius)
    t0 = time.perf_counter()
    for seed in range(10):
        make_profile('turbulence', {**params, 'seed': seed}, rotor_radius=radius)
    with_rotor = (time.perf_counter() - t0) / 10
    t0 = time.perf_counter()
    for seed in range(10):
        make_profile('turbulence', {**params, 'seed': seed})
    hub_only = (time.perf_counter() - t0) / 10
    print(f'600 s at 100 Hz: {with_rotor * 1e3:.0f} ms per case with the rotor-effective '
          f'series, {hub_only * 1e3:.0f} ms for the hub point alone (mean of 10 seeds)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

"""The rotor-effective wind: the disk mean of the wind over the rotor (docs/rotor_wind.md).

The expected figures are derived here from the IEC coherence model itself, by quadratures
that share nothing with :mod:`vswt_wind.rotor` but the formula of Coh(r, f): scipy's
adaptive quadrature over the distance between two points of the disk, whose density is
checked against random pairs of points.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import integrate

from vswt_common.config import ConfigError, ParamsFile, load_params_file
from vswt_common.lockstep import NodeSetup
from vswt_common.turbine import load_turbine_parameters
from vswt_wind import rotor
from vswt_wind.profiles import (
    kaimal_spectrum,
    make_profile,
    ntm_rotor_series,
    ntm_series,
    ntm_sigma,
    turbulence_scale_parameter,
)
from vswt_wind.steps import WindStep

from wind_files import smooth_field, write_bts

TURBINE_YAML = Path(__file__).resolve().parents[2] / 'config' / 'turbine.yaml'
#: The turbine's rotor radius R (Table A1), from config/turbine.yaml.
RADIUS = load_turbine_parameters(TURBINE_YAML).rotor_radius
V_HUB = 14.0
SIGMA = ntm_sigma(V_HUB, 'B')
LENGTH = 8.1 * turbulence_scale_parameter(90.0)      # L_1 = L_c = 8.1 Lambda_1


def iec_coherence(r, f):
    """IEC 61400-1 ed.3 (B.13): exp(-12 sqrt((f r / V)^2 + (0.12 r / L_c)^2))."""
    return np.exp(-12.0 * np.sqrt((f * r / V_HUB) ** 2 + (0.12 * r / LENGTH) ** 2))


def distance_density(d):
    """Density of |x1 - x2| for x1, x2 uniform on the disk: overlap area 2 pi d / A^2."""
    s = d / (2.0 * RADIUS)
    overlap = 2.0 * RADIUS ** 2 * (math.acos(s) - s * math.sqrt(1.0 - s * s))
    return 2.0 * math.pi * d * overlap / (math.pi * RADIUS ** 2) ** 2


def expected_disk_coherence(f):
    """chi(f) = E[Coh(|x1 - x2|, f)] over two uniform points of the disk (adaptive quad)."""
    cut = min(2.0 * RADIUS, 60.0 / (12.0 * max(f / V_HUB, 0.12 / LENGTH)))
    return integrate.quad(lambda d: iec_coherence(d, f) * distance_density(d), 0.0, cut,
                          limit=400, epsabs=0.0, epsrel=1e-11)[0]


def expected_hub_coherence(f):
    """gamma(f) = E[Coh(|x|, f)] for x uniform on the disk."""
    return integrate.quad(lambda r: iec_coherence(r, f) * 2.0 * r / RADIUS ** 2, 0.0, RADIUS,
                          epsabs=0.0, epsrel=1e-12)[0]


def test_the_distance_density_is_that_of_random_pairs_of_points():
    rng = np.random.default_rng(5)
    n = 400_000
    r = RADIUS * np.sqrt(rng.uniform(size=(2, n)))
    a = rng.uniform(0.0, 2.0 * np.pi, (2, n))
    d = np.hypot(r[0] * np.cos(a[0]) - r[1] * np.cos(a[1]),
                 r[0] * np.sin(a[0]) - r[1] * np.sin(a[1]))
    edges = np.linspace(0.0, 2.0 * RADIUS, 9)
    counts, _ = np.histogram(d, edges)
    expected = np.array([integrate.quad(distance_density, lo, hi)[0]
                         for lo, hi in zip(edges[:-1], edges[1:], strict=False)]) * n
    assert integrate.quad(distance_density, 0.0, 2.0 * RADIUS)[0] == pytest.approx(1.0)
    np.testing.assert_allclose(counts, expected, rtol=5.0 / np.sqrt(expected.min()))


@pytest.mark.parametrize('f', [0.0, 0.003, 0.05, 0.1, 0.3, 0.9, 1.0, 5.0, 40.0])
def test_the_coherence_integrals_agree_with_adaptive_quadrature(f):
    chi = rotor.disk_coherence(f, V_HUB, LENGTH, RADIUS)
    gamma = rotor.hub_disk_coherence(f, V_HUB, LENGTH, RADIUS)
    assert chi == pytest.approx(expected_disk_coherence(f), rel=1e-8)
    assert gamma == pytest.approx(expected_hub_coherence(f), rel=1e-10)
    assert gamma ** 2 <= chi <= gamma <= 1.0      # Cauchy-Schwarz: a valid 2x2 covariance


def _spectra(n, dt, seeds):
    """Periodograms |U|^2 of the hub and the rotor-effective series, one row per seed."""
    hub_p, rot_p = [], []
    for seed in seeds:
        hub, _, rot, _ = ntm_rotor_series(n, dt, V_HUB, SIGMA, LENGTH, seed, RADIUS)
        hub_p.append(np.abs(np.fft.rfft(hub - hub.mean())) ** 2)
        rot_p.append(np.abs(np.fft.rfft(rot - rot.mean())) ** 2)
    return np.array(hub_p), np.array(rot_p)


def test_rotor_variance_and_spectrum_fall_as_the_coherence_predicts():
    n, dt, seeds = 6000, 0.1, range(40)              # 600 s at 10 Hz, 40 seeds
    freqs = np.arange(n // 2 + 1) / (n * dt)
    hub_p, rot_p = _spectra(n, dt, seeds)
    # expected variance ratio: sum over the series' bins of S(f) chi(f) over sum of S(f)
    s = kaimal_spectrum(freqs, SIGMA, V_HUB, LENGTH)
    s[0] = s[-1] = 0.0
    used = np.flatnonzero(s * (freqs < 2.0))        # above 2 Hz S chi < 1e-9 of the total
    chi = np.zeros_like(freqs)
    chi[used] = [expected_disk_coherence(f) for f in freqs[used]]
    expected_ratio = (s * chi).sum() / s.sum()
    ratios = rot_p.sum(axis=1) / hub_p.sum(axis=1)   # = var(rotor) / var(hub), per seed
    error = ratios.std(ddof=1) / np.sqrt(ratios.size)
    assert expected_ratio < 0.6                      # the rotor averages a lot out
    assert abs(ratios.mean() - expected_ratio) < 4.0 * error, (ratios.mean(), expected_ratio)
    # above 0.1 Hz, band by band: mean of |U_rotor|^2 / |U_hub|^2 against mean chi
    for lo, hi in [(0.1, 0.3), (0.3, 1.0), (1.0, 2.0)]:
        band = np.flatnonzero((freqs >= lo) & (freqs < hi))
        ratio = rot_p[:, band] / hub_p[:, band]
        want = chi[band].mean()
        assert want < 0.06
        assert ratio.mean() == pytest.approx(want, rel=4.0 * ratio.std() / want
                                             / np.sqrt(ratio.size)), (lo, hi)


def test_the_hub_series_is_unchanged_and_the_rotor_one_deterministic():
    n, dt = 60_000, 0.01
    old, _ = ntm_series(n, dt, V_HUB, SIGMA, LENGTH, 3)
    hub, _, rot, _ = ntm_rotor_series(n, dt, V_HUB, SIGMA, LENGTH, 3, RADIUS)
    _, _, again, _ = ntm_rotor_series(n, dt, V_HUB, SIGMA, LENGTH, 3, RADIUS)
    _, _, other, _ = ntm_rotor_series(n, dt, V_HUB, SIGMA, LENGTH, 4, RADIUS)
    assert np.array_equal(hub, old)
    assert np.array_equal(rot, again)
    assert not np.array_equal(rot, other)
    assert rot.mean() == pytest.approx(V_HUB, abs=1e-9)


def test_a_600_s_case_at_100_hz_generates_fast():
    import time
    params = {'mean_speed': V_HUB, 'turbulence_class': 'B', 'seed': 1, 'duration': 600.0,
              'time_step': 0.01, 'hub_height': 90.0}
    make_profile('turbulence', params, rotor_radius=RADIUS)         # imports, caches
    t0 = time.perf_counter()
    wind = make_profile('turbulence', params, rotor_radius=RADIUS)
    elapsed = time.perf_counter() - t0
    assert wind.rotor_samples.shape == wind.samples.shape == (60_000,)
    assert elapsed < 1.0, elapsed


def test_the_veers_field_disk_mean_matches_the_two_point_synthesis():
    """The full Veers field over a disk grid: its hub-to-disk statistics are the rotor filter's.

    A grid of N points averages over N points, not the continuous disk: the field's
    expectations use the grid's own coherence sums, (1/N) sum_j Coh(|x_j|) and
    (1/N^2) sum_jk Coh(|x_j - x_k|), which tend to gamma and chi as the grid refines.
    """
    n, dt, m = 1200, 0.5, 4                           # 600 s at 2 Hz, 49 points
    freqs = np.arange(n // 2 + 1) / (n * dt)
    points = rotor.disk_grid(RADIUS, m)
    assert np.array_equal(points[0], [0.0, 0.0]) and len(points) == 49
    d = np.hypot(*(points[:, None, :] - points[None, :, :]).transpose(2, 0, 1))
    grid_chi = np.array([iec_coherence(d, f).mean() for f in freqs])
    grid_gamma = np.array([iec_coherence(d[0], f).mean() for f in freqs])
    s = kaimal_spectrum(freqs, SIGMA, V_HUB, LENGTH)
    s[0] = s[-1] = 0.0
    ratios, cross = [], []
    band = (freqs >= 0.1) & (freqs < 0.5)
    for seed in range(12):
        hub, disk = rotor.veers_disk_field(
            n, dt, lambda f: kaimal_spectrum(f, SIGMA, V_HUB, LENGTH), V_HUB, LENGTH, seed,
            RADIUS, m)
        uh, ud = np.fft.rfft(hub), np.fft.rfft(disk)
        ratios.append(disk.var() / hub.var())
        cross.append(np.real(ud * np.conj(uh))[band] / np.abs(uh[band]) ** 2)
    ratios = np.array(ratios)
    expected = (s * grid_chi).sum() / s.sum()
    assert abs(ratios.mean() - expected) < 4.0 * ratios.std(ddof=1) / np.sqrt(ratios.size)
    cross = np.array(cross)
    assert cross.mean() == pytest.approx(grid_gamma[band].mean(),
                                         abs=4.0 * cross.std() / np.sqrt(cross.size))
    # the grid's sums approach the disk's integrals as the grid refines (a lattice's
    # boundary error makes that slow, and not monotone, at the lowest frequencies)
    def grid_error(points_per_radius, f):
        g = rotor.disk_grid(RADIUS, points_per_radius)
        gd = np.hypot(*(g[:, None, :] - g[None, :, :]).transpose(2, 0, 1))
        return abs(iec_coherence(gd, f).mean() / expected_disk_coherence(f) - 1.0)

    for f in (0.2, 0.5):
        assert grid_error(16, f) < grid_error(8, f) < grid_error(4, f)
    assert grid_error(16, 0.0) < 0.005


# --------------------------------------------------------------------------------------
# Uniform profiles, .bts files, the wind node's step and its parameter

SINUSOID = {'mean': 7.0, 'amplitude': 4.0, 'frequency': 0.1, 'phase': 0.0}
STEP = {'initial_speed': 7.0, 'final_speed': 9.0, 'step_time': 1.0}


@pytest.mark.parametrize('name, params', [('sinusoid', SINUSOID), ('step', STEP)])
def test_a_uniform_profile_gives_the_same_rotor_effective_and_hub_wind(name, params):
    wind = make_profile(name, params, rotor_radius=RADIUS)
    assert wind.uniform
    for t in np.linspace(0.0, 50.0, 501):
        assert wind.rotor_effective(t) == wind(t)
    setup = _wind_setup({'profile': name, name: params})
    assert setup.values['plant_wind'] == 'rotor_effective'        # the default
    step = WindStep(setup)
    for k in range(0, 5000, 37):
        plant, hub = step.speeds(k * 10_000_000)
        assert plant == hub == wind(k * 10_000_000 * 1e-9)


def test_bts_rotor_wind_is_the_mean_over_the_grid_points_inside_the_disk(tmp_path):
    # 7 x 7 grid, 25 m apart, hub at the centre: the disk of R = 63 m holds the points
    # with y^2 + z^2 <= R^2 (21 of the 49), not the outer ones
    ny = nz = 7
    spacing = 25.0
    field = smooth_field(nt=40, ny=ny, nz=nz, seed=4, mean=11.0)
    path, step = write_bts(tmp_path / 'disk.bts', field, dy=spacing, dz=spacing, dt=0.05,
                           hub_height=90.0, z_bottom=90.0 - 3 * spacing)
    wind = make_profile('bts', {'file': str(path)}, rotor_radius=RADIUS)
    y = (np.arange(ny) - 3) * spacing
    z = (np.arange(nz) - 3) * spacing
    inside = (y[:, None] ** 2 + z[None, :] ** 2) <= RADIUS ** 2
    assert wind.disk_points == inside.sum() == 21
    disk = field[0][:, inside].mean(axis=1)          # (nt,) plain mean over the disk
    rotor_on_samples = np.array([wind.rotor_effective(k * 0.05) for k in range(40)])
    np.testing.assert_allclose(rotor_on_samples, disk, rtol=0, atol=0.5 * step * 1.001)
    assert abs(rotor_on_samples - field[0, :, 3, 3]).max() > 10 * step   # not the hub
    hub = np.array([wind(k * 0.05) for k in range(40)])
    np.testing.assert_allclose(hub, field[0, :, 3, 3], rtol=0, atol=0.5 * step * 1.001)
    assert wind.rotor_effective(0.025) == pytest.approx(0.5 * (rotor_on_samples[0]
                                                               + rotor_on_samples[1]))


def test_bts_without_a_grid_point_in_the_disk_says_so(tmp_path):
    field = smooth_field(nt=4, ny=2, nz=2, seed=1, mean=9.0)
    path, _ = write_bts(tmp_path / 'wide.bts', field, dy=200.0, dz=200.0, dt=0.1,
                        hub_height=90.0, z_bottom=-10.0)
    with pytest.raises(ValueError, match='no grid point lies within the rotor radius 63 m'):
        make_profile('bts', {'file': str(path)}, rotor_radius=RADIUS)


def test_turbulence_without_a_radius_has_no_rotor_wind():
    params = {'mean_speed': 9.0, 'turbulence_class': 'B', 'seed': 2, 'duration': 600.0,
              'time_step': 0.1, 'hub_height': 90.0}
    wind = make_profile('turbulence', params)
    assert wind.rotor_samples is None
    with pytest.raises(ValueError, match='built without rotor_radius'):
        wind.rotor_effective(1.0)
    with pytest.raises(ValueError, match='unknown parameter.*rotor_radius'):
        make_profile('turbulence', {**params, 'rotor_radius': 63.0})


def _flat(mapping, prefix=''):
    out = {}
    for key, value in mapping.items():
        if isinstance(value, dict):
            out.update(_flat(value, f'{prefix}{key}.'))
        else:
            out[f'{prefix}{key}'] = value
    return out


def _wind_setup(wind_values):
    return NodeSetup('wind', [load_params_file(TURBINE_YAML),
                              ParamsFile('s.yaml', {'wind': _flat(wind_values)})])


def test_plant_wind_selects_what_the_plant_feels():
    turb = {'mean_speed': 11.0, 'turbulence_class': 'A', 'seed': 9, 'duration': 600.0,
            'time_step': 0.05, 'hub_height': 90.0}
    rot = WindStep(_wind_setup({'profile': 'turbulence', 'turbulence': turb}))
    hub = WindStep(_wind_setup({'profile': 'turbulence', 'turbulence': turb,
                                'plant_wind': 'hub_point'}))
    reference = make_profile('turbulence', turb, rotor_radius=RADIUS)
    for k in range(0, 60_000, 997):
        stamp = k * 10_000_000
        v_rot, v_hub = rot.speeds(stamp)
        t = stamp * 1e-9
        assert v_hub == reference(t) and v_rot == reference.rotor_effective(t)
        assert hub.speeds(stamp) == (v_hub, v_hub)      # the hub point, as before
        assert hub.speed(stamp) == v_hub
    assert rot.profile.rotor_radius == RADIUS


def test_a_bad_plant_wind_is_one_line_naming_the_key_and_the_choices():
    with pytest.raises(ConfigError) as err:
        _wind_setup({'profile': 'sinusoid', 'plant_wind': 'blade_tip'})
    message = str(err.value)
    assert len(message.splitlines()) == 1
    for needle in ('s.yaml', 'plant_wind', 'blade_tip', 'rotor_effective', 'hub_point'):
        assert needle in message, message

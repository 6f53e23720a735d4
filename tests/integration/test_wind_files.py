"""The wind node process reads .hh and .bts files and generates turbulence: what it records.

``/wind`` (``wind_measurement: true``) carries the wind the plant feels, the rotor-effective
wind by default, and the hub point's beside it (``hub_wind_speed``).
"""


import numpy as np
import pytest
import yaml
from helpers import ROOT, run_cli

from wind_files import smooth_field, write_bts, write_hh

HORIZON = 2.0          # 200 steps at 0.01 s
N_STEPS = 200


def _run_with_wind(tmp_path, wind_parameters, field='wind_speed'):
    with open(ROOT / 'config' / 'scenarios' / 'region2.yaml') as f:
        data = yaml.safe_load(f)
    data['clock']['ros__parameters']['horizon'] = HORIZON
    data['wind']['ros__parameters'] = wind_parameters
    scenario = tmp_path / 'scenario.yaml'
    scenario.write_text(yaml.safe_dump(data))
    out = tmp_path / 'run'
    proc = run_cli(['run', '--scenario', scenario, '--out', out, '--no-progress'])
    assert proc.returncode == 0, proc.stdout + proc.stderr
    from vswt_analysis.series import RUN_FIELDS, load_series
    from vswt_common import topics
    wanted = {topics.WIND: {**RUN_FIELDS[topics.WIND], 'hub_wind_speed': 1}}
    series = load_series(out / 'bag', wanted)[topics.WIND]
    if field == 'both':
        return series.time, series['wind_speed'], series['hub_wind_speed']
    return series.time, series[field]


def _file_wind(times, speeds, t):
    return np.interp(t, times, speeds)     # linear, held beyond the ends


def test_wind_node_plays_hh_file(tmp_path):
    # uneven times, a gust column and a row past the horizon
    rows = [[0.0, 7.0, 0, 0, 0, 0.2, 0, 0.0], [0.37, 8.5, 10, 0, 0, 0.2, 0, 0.0],
            [1.0, 8.0, 0, 0, 0, 0.2, 0, 0.75], [1.555, 6.0, 0, 0, 0, 0.2, 0, 0.0],
            [3.0, 9.0, 0, 0, 0, 0.2, 0, 0.0]]
    path = write_hh(tmp_path / 'wind.hh', rows)
    t, v = _run_with_wind(tmp_path, {'profile': 'hh', 'hh': {'file': str(path)}})
    np.testing.assert_allclose(t, np.arange(N_STEPS) * 0.01, atol=1e-12)
    file_times = [r[0] for r in rows]
    file_speeds = [r[1] + r[7] for r in rows]
    np.testing.assert_allclose(v, _file_wind(file_times, file_speeds, t), rtol=0, atol=1e-9)
    assert v[100] == pytest.approx(8.75, abs=1e-12)        # t = 1.0: speed + gust


def test_wind_node_plays_bts_file(tmp_path):
    field = smooth_field(nt=60, ny=3, nz=3, seed=9, mean=8.0)   # 3 s at 0.05 s
    path, step = write_bts(tmp_path / 'turb.bts', field, dy=10.0, dz=10.0, dt=0.05,
                           hub_height=90.0, z_bottom=80.0)
    t, rotor, v = _run_with_wind(tmp_path, {'profile': 'bts', 'bts': {'file': str(path)}},
                                 'both')
    np.testing.assert_allclose(t, np.arange(N_STEPS) * 0.01, atol=1e-12)
    hub = field[0, :, 1, 1]                                       # grid centre = hub
    expected = _file_wind(np.arange(60) * 0.05, hub, t)
    np.testing.assert_allclose(v, expected, rtol=0, atol=0.5 * step * 1.001)
    on_samples = v[::5]                                           # t = k * 0.05
    np.testing.assert_allclose(on_samples, hub[:40], rtol=0, atol=0.5 * step * 1.001)
    # the 3 x 3 grid, 10 m apart, lies inside the 63 m rotor: the plant feels its mean
    disk = field[0].reshape(60, -1).mean(axis=1)
    np.testing.assert_allclose(rotor[::5], disk[:40], rtol=0, atol=0.5 * step * 1.001)
    assert np.abs(rotor - v).max() > 10 * step


def test_wind_node_turbulence_matches_the_profile(tmp_path):
    """The seeded NTM series the node publishes is the one built here (same seed)."""
    from vswt_wind.profiles import make_profile
    params = {'mean_speed': 9.0, 'turbulence_class': 'B', 'seed': 42, 'duration': 600.0,
              'time_step': 0.05, 'hub_height': 90.0}
    t, rotor, hub = _run_with_wind(tmp_path, {'profile': 'turbulence', 'turbulence': params},
                                   'both')
    from vswt_common.turbine import load_turbine_parameters
    radius = load_turbine_parameters(ROOT / 'config' / 'turbine.yaml').rotor_radius
    wind = make_profile('turbulence', params, rotor_radius=radius)
    np.testing.assert_allclose(hub, [wind(x) for x in t], rtol=0, atol=1e-9)
    np.testing.assert_allclose(rotor, [wind.rotor_effective(x) for x in t], rtol=0, atol=1e-9)
    assert np.abs(rotor - hub).max() > 0.1

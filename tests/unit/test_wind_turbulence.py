"""Tests of the IEC 61400-1 wind models (NTM turbulence, EOG) and the wind file readers."""

import math
import struct

import numpy as np
import pytest

from vswt_wind.profiles import (
    MAX_TURBULENCE_SAMPLES,
    BtsWind,
    HhWind,
    kaimal_spectrum,
    make_profile,
    ntm_sigma,
    turbulence_scale_parameter,
)

from wind_files import smooth_field, write_bts, write_hh

TURB = {'mean_speed': 11.4, 'turbulence_class': 'A', 'seed': 7, 'duration': 600.0,
        'time_step': 0.01, 'hub_height': 90.0}
EOG = {'mean_speed': 11.4, 'wind_class': 'I', 'turbulence_class': 'A',
       'rotor_diameter': 126.0, 'hub_height': 90.0, 'start_time': 10.0,
       'gust_duration': 10.5}


def turbulence(**changes):
    return make_profile('turbulence', {**TURB, **changes})


def eog(**changes):
    return make_profile('eog', {**EOG, **changes})


# --------------------------------------------------------------------------------------
# Normal turbulence model

def test_ntm_sigma_and_length_scale():
    assert ntm_sigma(11.4, 'A') == pytest.approx(0.16 * (0.75 * 11.4 + 5.6))
    assert ntm_sigma(11.4, 'B') == pytest.approx(0.14 * 14.15)
    assert ntm_sigma(11.4, 'C') == pytest.approx(0.12 * 14.15)
    assert turbulence_scale_parameter(90.0) == pytest.approx(42.0)
    assert turbulence_scale_parameter(50.0) == pytest.approx(35.0)
    wind = turbulence()
    assert wind.sigma == pytest.approx(2.264)
    assert wind.length_scale == pytest.approx(340.2)


def test_kaimal_spectrum_integrates_to_sigma_squared():
    from scipy.integrate import quad
    sigma, v, length = 2.264, 11.4, 340.2
    total, _ = quad(lambda f: float(kaimal_spectrum(f, sigma, v, length)), 0.0, np.inf,
                    limit=200)
    assert total == pytest.approx(sigma ** 2, rel=1e-6)
    assert float(kaimal_spectrum(0.0, sigma, v, length)) == pytest.approx(
        4 * sigma ** 2 * length / v)


@pytest.mark.parametrize('mean_speed, turbulence_class, seed', [
    (11.4, 'A', 0), (11.4, 'A', 1), (18.0, 'B', 3), (7.0, 'C', 12345)])
def test_turbulence_record_has_mean_and_sigma_exactly(mean_speed, turbulence_class, seed):
    # Deterministic amplitudes and a zero mean bin: the record's mean is V_hub and its
    # standard deviation is rescaled to sigma_1 exactly (docs/wind.md), so the sampling
    # tolerance of a single record is zero here.  (A generator with Gaussian amplitudes
    # would scatter sigma by about 1/sqrt(2 N), N = T / (2 T_int) = 600 / (2 * 29.8) ~ 10
    # independent samples at 11.4 m/s: +-22 % for one 10-min record.)
    wind = turbulence(mean_speed=mean_speed, turbulence_class=turbulence_class, seed=seed)
    assert wind.samples.size == 60000
    assert wind.clipped == 0
    assert wind.samples.mean() == pytest.approx(mean_speed, abs=1e-9)
    assert wind.samples.std() == pytest.approx(ntm_sigma(mean_speed, turbulence_class),
                                               rel=1e-9)


def test_turbulence_window_statistics_within_sampling_tolerance():
    """Ten 600 s windows of one 6000 s record: means and variances as the NTM predicts.

    T_int = S(0) / (4 sigma^2) = L_1 / V_hub = 29.8 s, so a 600 s window holds
    N = 600 / (2 T_int) ~ 10 independent samples: the window mean scatters by sigma_1 /
    sqrt(N) about V_hub (bound: 4 of those per window), and the average of the ten window
    variances by sqrt(2 / (10 N)) ~ 14 % (bound: 3 of those) about its expectation
    sum_k var_k (1 - sinc^2(f_k 600 s)), the record's variance less what a 600 s window
    mean takes out (7.5 % at 11.4 m/s).
    """
    v = 11.4
    wind = turbulence(duration=6000.0, time_step=0.1, seed=3)
    t_int = wind.length_scale / v
    n_indep = 600.0 / (2 * t_int)
    windows = wind.samples.reshape(10, -1)
    assert np.all(np.abs(windows.mean(axis=1) - v) < 4 * wind.sigma / math.sqrt(n_indep))
    n = wind.samples.size
    f = np.arange(n // 2 + 1) / (n * 0.1)
    var_k = kaimal_spectrum(f, wind.sigma, v, wind.length_scale) * f[1]
    var_k[0] = var_k[-1] = 0.0
    var_k *= wind.sigma ** 2 / var_k.sum()
    expected = np.sum(var_k * (1 - np.sinc(f * 600.0) ** 2))
    ratio = windows.var(axis=1).mean() / expected
    assert abs(ratio - 1) < 3 * math.sqrt(2 / (10 * n_indep))


def test_turbulence_periodogram_is_the_scaled_kaimal_spectrum():
    """Every bin of the record's periodogram is alpha^2 S(f_k) df.

    With alpha^2 = sigma_1^2 / sum S(f_k) df the rescaling (1.103 at 11.4 m/s, 600 s, 0.01 s).
    """
    wind = turbulence()
    n, dt = wind.samples.size, 0.01
    f = np.fft.rfftfreq(n, dt)
    s = kaimal_spectrum(f, wind.sigma, 11.4, wind.length_scale)
    variance = 2 * np.abs(np.fft.rfft(wind.samples - 11.4) / n) ** 2   # per bin
    alpha2 = wind.sigma ** 2 / np.sum(s[1:-1] * f[1])
    assert alpha2 == pytest.approx(1.103, abs=0.001)
    np.testing.assert_allclose(variance[1:-1], alpha2 * s[1:-1] * f[1], rtol=1e-8)
    assert variance[0] < 1e-20 and variance[-1] < 1e-20


def test_turbulence_welch_spectrum_follows_kaimal_in_bands():
    """Welch PSD is alpha^2 times the Kaimal spectrum within a factor 1.15.

    Welch PSD (8192-sample Hann segments) averaged over 5 seeds, band by band; the factor: leakage
    of the steep low-frequency end and the segment scatter; 1.07 is the worst seen.
    """
    from scipy.signal import welch
    psd = []
    for seed in range(5):
        wind = turbulence(seed=seed)
        f, p = welch(wind.samples, fs=100.0, nperseg=8192)
        psd.append(p)
    psd = np.mean(psd, axis=0)
    target = kaimal_spectrum(f, wind.sigma, 11.4, wind.length_scale)
    fk = np.fft.rfftfreq(60000, 0.01)
    alpha2 = wind.sigma ** 2 / np.sum(kaimal_spectrum(fk, wind.sigma, 11.4,
                                                      wind.length_scale)[1:-1] * fk[1])
    for lo, hi in [(0.02, 0.05), (0.05, 0.2), (0.2, 1.0), (1.0, 5.0), (5.0, 20.0),
                   (20.0, 45.0)]:
        band = (f >= lo) & (f < hi)
        ratio = psd[band].mean() / (alpha2 * target[band].mean())
        assert 1 / 1.15 < ratio < 1.15, (lo, hi, ratio)


def test_turbulence_reproducible_by_seed():
    state = np.random.get_state()[1].copy()
    a, b, c = turbulence(seed=11), turbulence(seed=11), turbulence(seed=12)
    assert np.array_equal(a.samples, b.samples)
    assert [a(t) for t in (0.0, 1.234, 599.99)] == [b(t) for t in (0.0, 1.234, 599.99)]
    assert not np.allclose(a.samples, c.samples)
    assert np.array_equal(np.random.get_state()[1], state)   # global RNG untouched
    assert not a.samples.flags.writeable


def test_turbulence_interpolates_and_repeats_with_duration():
    wind = turbulence(duration=700.0, time_step=0.05)
    s = wind.samples
    assert s.size == 14000
    assert wind(0.0) == s[0] and wind(0.05 * 17) == pytest.approx(s[17], abs=1e-12)
    assert wind(0.05 * 17.25) == pytest.approx(0.75 * s[17] + 0.25 * s[18])
    assert wind(699.975) == pytest.approx(0.5 * (s[-1] + s[0]))   # wraps continuously
    for t in (0.0, 3.21, 699.99):
        assert wind(t + 700.0) == pytest.approx(wind(t), abs=1e-9)
    assert type(wind(1.0)) is float


def test_turbulence_clips_at_zero():
    wind = turbulence(mean_speed=1.0, seed=2)    # sigma_1 = 1.02 m/s, about V_hub
    assert wind.clipped > 0
    assert wind.samples.min() == 0.0
    assert all(wind(t) >= 0.0 for t in np.arange(0.0, 600.0, 0.137))


@pytest.mark.parametrize('changes, fragment', [
    ({'mean_speed': 0.0}, 'turbulence.mean_speed = 0 is invalid: must be > 0'),
    ({'mean_speed': -3.0}, 'turbulence.mean_speed'),
    ({'mean_speed': '11'}, 'turbulence.mean_speed'),
    ({'turbulence_class': 'D'}, "turbulence.turbulence_class = 'D' is invalid: must be "
                                "one of 'A', 'B', 'C'"),
    ({'turbulence_class': 'a'}, 'turbulence_class'),
    ({'seed': -1}, 'turbulence.seed = -1 is invalid: must be an integer >= 0'),
    ({'seed': 1.5}, 'turbulence.seed'),
    ({'seed': True}, 'turbulence.seed'),
    ({'duration': 600.005}, 'whole multiple of turbulence.time_step'),
    ({'duration': 100.0}, 'turbulence.duration = 100 is invalid: must be >= 600 [s]'),
    ({'duration': 0.0}, 'turbulence.duration'),
    ({'time_step': 0.0}, 'turbulence.time_step = 0 is invalid'),
    ({'time_step': float('nan')}, 'turbulence.time_step'),
    ({'time_step': 200.0}, '= 3 samples is invalid: must be 4 to'),
    ({'duration': 0.01 * (MAX_TURBULENCE_SAMPLES + 1)}, 'samples is invalid'),
    ({'hub_height': 0.0}, 'turbulence.hub_height'),
])
def test_turbulence_parameter_errors(changes, fragment):
    with pytest.raises(ValueError) as info:
        turbulence(**changes)
    assert fragment in str(info.value)
    assert '\n' not in str(info.value)


def test_turbulence_keys_checked():
    with pytest.raises(ValueError, match='unknown parameter.*sed.*seed'):
        make_profile('turbulence', {**TURB, 'sed': 1})
    with pytest.raises(ValueError, match='missing parameter.*hub_height'):
        make_profile('turbulence', {k: v for k, v in TURB.items() if k != 'hub_height'})


# --------------------------------------------------------------------------------------
# Extreme operating gust

@pytest.mark.parametrize('mean_speed, gust', [(4.0, 3.49), (11.4, 5.75), (18.0, 7.76),
                                              (25.0, 9.89)])
def test_eog_gust_speed_reference_values(mean_speed, gust):
    """Class 1A, D = 126 m, hub 90 m: the V_gust of wetb's DLC EOG."""
    assert eog(mean_speed=mean_speed).gust_speed == pytest.approx(gust, abs=0.01)


def test_eog_gust_limited_by_v_e1():
    wind = eog(mean_speed=40.0, wind_class='III', turbulence_class='C')
    assert wind.v_e1 == pytest.approx(42.0)
    assert wind.gust_speed == pytest.approx(1.35 * (42.0 - 40.0))


def test_eog_shape():
    wind = eog()
    v, g, start, period = 11.4, wind.gust_speed, 10.0, 10.5
    for t in (0.0, 9.999, start, start + period, 20.51, 100.0):
        assert wind(t) == pytest.approx(v, abs=1e-12)
    t = np.arange(0.0, 30.0, 0.001)
    speed = np.array([wind(x) for x in t])
    assert t[np.argmax(speed)] == pytest.approx(start + period / 2, abs=0.002)
    assert speed.max() == pytest.approx(v + 0.74 * g, abs=1e-6)
    first, second = (t < start + period / 2), (t > start + period / 2)
    dip = 0.37 * 0.7244860247 * g
    for part, x in ((first, 0.2341), (second, 0.7659)):
        k = np.argmin(np.where(part, speed, np.inf))
        assert t[k] == pytest.approx(start + x * period, abs=0.003)
        assert speed[k] == pytest.approx(v - dip, abs=1e-6)
    assert speed.min() == pytest.approx(v - dip, abs=1e-6)
    assert np.all(speed[(t < start) | (t > start + period)] == v)


@pytest.mark.parametrize('changes, fragment', [
    ({'mean_speed': 56.0}, 'eog.mean_speed = 56 is invalid: must be < V_e1 = 56'),
    ({'mean_speed': 45.0, 'wind_class': 'III'}, 'V_e1 = 42'),
    ({'mean_speed': 0.3}, 'would make the wind speed negative'),
    ({'mean_speed': -1.0}, 'eog.mean_speed'),
    ({'wind_class': 'IV'}, "eog.wind_class = 'IV' is invalid: must be one of 'I', 'II', "
                           "'III'"),
    ({'turbulence_class': 'S'}, 'eog.turbulence_class'),
    ({'rotor_diameter': 0.0}, 'eog.rotor_diameter = 0 is invalid: must be > 0 [m]'),
    ({'hub_height': -90.0}, 'eog.hub_height'),
    ({'gust_duration': 0.0}, 'eog.gust_duration'),
    ({'start_time': float('inf')}, 'eog.start_time'),
])
def test_eog_parameter_errors(changes, fragment):
    with pytest.raises(ValueError) as info:
        eog(**changes)
    assert fragment in str(info.value)


# --------------------------------------------------------------------------------------
# OpenFAST/InflowWind .hh files

HH_ROWS = [
    [0.0, 8.0, 0.0, 0.0, 0.0, 0.2, 0.0, 0.0],
    [10.0, 10.0, 15.0, 0.1, 0.01, 0.2, 0.05, 1.5],   # gust speed adds to the hub speed
    [20.0, 9.0, -5.0, 0.0, 0.0, 0.14, 0.0, 0.0],
    [30.5, 6.25, 0.0, 0.0, 0.0, 0.14, 0.0, 0.0],
]


def test_hh_round_trip(tmp_path):
    path = write_hh(tmp_path / 'wind.hh', HH_ROWS)
    wind = make_profile('hh', {'file': str(path)})
    assert wind.times == (0.0, 10.0, 20.0, 30.5)
    assert wind.speeds == (8.0, 11.5, 9.0, 6.25)
    assert wind(-1.0) == 8.0 and wind(100.0) == 6.25
    assert wind(5.0) == pytest.approx(9.75)
    assert wind(25.25) == pytest.approx(7.625)
    assert type(wind(3.0)) is float


def test_hh_comments_blank_lines_commas_and_upflow_column(tmp_path):
    text = ('! header\n\n#another comment\n'
            '0, 7, 0, 0, 0, 0.2, 0, 0, 2.0\n'
            '   \n'
            '  5.0   9.0 0 0 0 0.2 0 0\t2.0\n')
    path = tmp_path / 'c.hh'
    path.write_text(text)
    wind = HhWind(str(path))
    assert wind.times == (0.0, 5.0) and wind.speeds == (7.0, 9.0)


@pytest.mark.parametrize('text, fragment', [
    ('! only comments\n\n', 'no data rows'),
    ('0 8 0 0 0 0.2 0\n', 'c.hh:1: expected 8 columns'),
    ('0 8 0 0 0 0.2 0 0 0 0\n', 'got 10'),
    ('0 8 0 0 0 0.2 0 x\n', 'not numbers'),
    ('0 nan 0 0 0 0.2 0 0\n', 'finite'),
    ('0 8 0 0 0 0.2 0 0\n0 9 0 0 0 0.2 0 0\n', 'c.hh:2: time 0 is not greater'),
    ('!h\n0 8 0 0 0 0.2 0 0\n1 2 0 0 0 0.2 0 -3\n', 'c.hh:3: hub wind speed'),
])
def test_hh_errors(tmp_path, text, fragment):
    path = tmp_path / 'c.hh'
    path.write_text(text)
    with pytest.raises(ValueError) as info:
        make_profile('hh', {'file': str(path)})
    assert fragment in str(info.value)


def test_hh_missing_file_and_name(tmp_path):
    with pytest.raises(ValueError, match='nothere.hh'):
        make_profile('hh', {'file': str(tmp_path / 'nothere.hh')})
    with pytest.raises(ValueError, match='hh.file'):
        make_profile('hh', {'file': ''})


# --------------------------------------------------------------------------------------
# TurbSim .bts files

def test_bts_round_trip(tmp_path):
    field = smooth_field(nt=50, ny=5, nz=7, seed=3)
    tower = np.random.default_rng(4).normal(8.0, 1.0, (3, 50, 2))
    path, step = write_bts(tmp_path / 'turb.bts', field, dy=3.0, dz=2.5, dt=0.05,
                           hub_height=90.0, z_bottom=82.5, tower=tower)
    wind = make_profile('bts', {'file': str(path)})
    assert (wind.hub_y, wind.hub_z, wind.hub_height) == (0.0, 90.0, 90.0)
    hub = field[0, :, 2, 3]
    assert np.max(np.abs(np.array(wind.speeds) - hub)) <= 0.5 * step * 1.001
    assert wind.times[:3] == (0.0, 0.05, 0.1)            # dt read as 0.05, not float32
    assert wind.times[-1] == pytest.approx(49 * 0.05, abs=1e-12)
    assert wind(0.025) == pytest.approx(0.5 * (wind.speeds[0] + wind.speeds[1]))
    assert wind(-1.0) == wind.speeds[0] and wind(1e3) == wind.speeds[-1]


def test_bts_hub_is_the_nearest_grid_point(tmp_path):
    field = smooth_field(nt=10, ny=4, nz=4, seed=5)
    # z = 80, 84, 88, 92: hub 89 m is nearest 88 m (index 2); y = -6, -2, 2, 6: the
    # lower of the two points 2 m from the centre line (index 1)
    path, step = write_bts(tmp_path / 'even.bts', field, dy=4.0, dz=4.0, dt=0.1,
                           hub_height=89.0, z_bottom=80.0, ident=7)
    wind = BtsWind(str(path))
    assert (wind.hub_y, wind.hub_z) == (-2.0, 88.0)
    assert np.max(np.abs(np.array(wind.speeds) - field[0, :, 1, 2])) <= 0.5 * step * 1.001


def _bts_bytes(tmp_path):
    path, _ = write_bts(tmp_path / 'ok.bts', smooth_field(nt=4, ny=3, nz=3), dy=2.0,
                        dz=2.0, dt=0.1, hub_height=90.0, z_bottom=88.0)
    return bytearray(path.read_bytes())


def test_bts_errors(tmp_path):
    data = _bts_bytes(tmp_path)
    cases = {}
    bad_id = bytearray(data)
    bad_id[0:2] = struct.pack('<h', 9)
    cases['bad_id.bts'] = (bad_id, 'file ID 9, expected 7')
    cases['short.bts'] = (data[:-2], 'truncated')
    cases['tiny.bts'] = (data[:20], 'too short for a TurbSim .bts header')
    bad_dt = bytearray(data)
    bad_dt[18 + 8:18 + 12] = struct.pack('<f', 0.0)
    cases['bad_dt.bts'] = (bad_dt, 'dt=0 must be > 0')
    for name, (content, fragment) in cases.items():
        path = tmp_path / name
        path.write_bytes(bytes(content))
        with pytest.raises(ValueError) as info:
            BtsWind(str(path))
        assert fragment in str(info.value) and name in str(info.value)
    field = smooth_field(nt=5, ny=3, nz=3, mean=0.0)
    path, _ = write_bts(tmp_path / 'neg.bts', field, 2.0, 2.0, 0.1, 90.0, 88.0)
    with pytest.raises(ValueError, match='neg.bts: hub-point u = .* is negative'):
        BtsWind(str(path))
    with pytest.raises(ValueError, match='nothere.bts'):
        make_profile('bts', {'file': str(tmp_path / 'nothere.bts')})
    with pytest.raises(ValueError, match='bts.file'):
        make_profile('bts', {'file': ''})


# --------------------------------------------------------------------------------------
# Scenario parameters of the new profiles

def _validate(params):
    from vswt_common.config import params_from_data, validate_node_parameters
    from vswt_common.schemas import schema_for
    data = {'wind': {'ros__parameters': params}}
    return validate_node_parameters('wind', [params_from_data(data, 's.yaml')],
                                    schema_for('wind'))


def test_scenario_parameters_of_new_profiles(tmp_path):
    from vswt_common.config import sub_mapping
    hh = write_hh(tmp_path / 'w.hh', HH_ROWS)
    for params in ({'profile': 'turbulence', 'turbulence': {'seed': 3, 'mean_speed': 18}},
                   {'profile': 'eog', 'eog': {'mean_speed': 25.0}},
                   {'profile': 'hh', 'hh': {'file': str(hh)}}):
        values = _validate(params)
        name = values['profile']
        profile = make_profile(name, sub_mapping(values, name))
        assert profile(0.0) >= 0.0
    values = _validate({'profile': 'turbulence'})
    wind = make_profile('turbulence', sub_mapping(values, 'turbulence'))
    assert (wind.mean_speed, wind.turbulence_class, wind.seed, wind.duration,
            wind.time_step, wind.hub_height) == (11.4, 'A', 0, 600.0, 0.01, 90.0)
    eog_default = make_profile('eog', sub_mapping(_validate({'profile': 'eog'}), 'eog'))
    assert eog_default.gust_speed == pytest.approx(5.75, abs=0.01)


@pytest.mark.parametrize('params, fragment', [
    ({'profile': 'turbulence', 'turbulence': {'sed': 3}}, "unknown parameter 'turbulence.sed'"),
    ({'profile': 'eog', 'eog': {'wind_class': 'IV'}}, "eog.wind_class = 'IV' is invalid"),
    ({'profile': 'turbulence', 'turbulence': {'seed': -1}}, 'turbulence.seed = -1'),
    ({'profile': 'turbulence', 'turbulence': {'time_step': 0}}, 'turbulence.time_step'),
    ({'profile': 'turbulence', 'turbulence': {'duration': 100.0}}, 'must be >= 600 [s]'),
    ({'profile': 'gust'}, "profile = 'gust' is invalid"),
])
def test_scenario_parameter_errors(params, fragment):
    from vswt_common.config import ConfigError
    with pytest.raises(ConfigError) as info:
        _validate(params)
    assert fragment in str(info.value)

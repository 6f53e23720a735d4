"""Loads and actuator metrics (vswt_analysis.loads) on signals known in closed form.

ROS-free: the series are built in memory, as series.load_series and series.load_run
return them.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from vswt_analysis import loads
from vswt_analysis.series import Series
from vswt_common import topics
from vswt_plant.aero import aerodynamic_torque
from vswt_plant.model import TurbineModel

ROOT = Path(__file__).resolve().parents[2]
DT = 0.01


def cosine(amplitude, cycles, per_cycle=20, offset=0.0):
    """offset + A cos(2 pi k / per_cycle), k = 0..cycles*per_cycle: peak to peak."""
    k = np.arange(cycles * per_cycle + 1)
    return offset + amplitude * np.cos(2.0 * np.pi * k / per_cycle)


# ------------------------------------------------------------------------------ fatigue
@pytest.mark.parametrize('m', [3.0, 4.0, 10.0])
@pytest.mark.parametrize('amplitude, cycles', [(1.0, 1), (2.5e6, 7), (0.3, 50)])
def test_del_of_a_constant_amplitude_sine_is_its_range(m, amplitude, cycles):
    x = cosine(amplitude, cycles, offset=5.0)
    assert loads.damage_equivalent_load(x, m, cycles) == pytest.approx(2 * amplitude,
                                                                       rel=1e-12)


@pytest.mark.parametrize('m', [4.0, 10.0])
@pytest.mark.parametrize('n_eq', [1.0, 3.0, 100.0, 600.0])
def test_del_scales_with_the_number_of_equivalent_cycles(m, n_eq):
    cycles, amplitude = 12, 1.5
    x = cosine(amplitude, cycles)
    expected = 2 * amplitude * (cycles / n_eq) ** (1 / m)
    assert loads.damage_equivalent_load(x, m, n_eq) == pytest.approx(expected, rel=1e-12)


def test_rainflow_counts_of_the_astm_e1049_example():
    ranges, counts = loads.rainflow_cycles([-2, 1, -3, 5, -1, 3, -4, 4, -2])
    total = {}
    for r, c in zip(ranges, counts, strict=False):
        total[float(r)] = total.get(float(r), 0.0) + float(c)
    assert total == {3.0: 0.5, 4.0: 1.5, 6.0: 0.5, 8.0: 1.0, 9.0: 0.5}


@pytest.mark.parametrize('m', [4.0, 10.0])
def test_del_of_two_amplitudes_by_hand(m):
    """Three cycles of amplitude 1, then two of amplitude 3 (reversals only).

    ASTM E1049-85 by hand on 1 -1 1 -1 1 -1 3 -3 3 -3 3: each new point closes a half
    cycle of the previous range (the deque never holds more than three points), so the
    counts are five half cycles of range 2, one of range 4 (-1 to 3) and four of range 6.
    """
    x = np.array([1, -1, 1, -1, 1, -1, 3, -3, 3, -3, 3], dtype=float) * 1e6
    damage = 2.5 * 2e6 ** m + 0.5 * 4e6 ** m + 2.0 * 6e6 ** m
    for n_eq in (5.0, 600.0):
        assert loads.damage_equivalent_load(x, m, n_eq) == pytest.approx(
            (damage / n_eq) ** (1 / m), rel=1e-12)


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_del_depends_on_the_reversals_only(seed):
    """Linear in the signal's scale, blind to its offset and to points inserted on the slopes.

    Points inserted on the rising and falling stretches: what a finer sampling of the same turning
    points adds.
    """
    rng = np.random.default_rng(seed)
    x = np.cumsum(rng.normal(size=400))
    base = loads.damage_equivalent_load(x, 4.0, 10.0)
    assert base > 0.0
    assert loads.damage_equivalent_load(-3.0 * x + 7.0, 4.0, 10.0) == pytest.approx(
        3.0 * base, rel=1e-12)
    fine = np.interp(np.arange(0, len(x) - 1 + 1e-9, 0.25), np.arange(len(x)), x)
    assert loads.damage_equivalent_load(fine, 4.0, 10.0) == pytest.approx(base, rel=1e-12)


def test_del_of_huge_loads_with_a_steep_exponent_does_not_overflow():
    x = cosine(1e40, 3)                   # (2e40)^10 overflows a float
    assert loads.damage_equivalent_load(x, 10.0, 3.0) == pytest.approx(2e40, rel=1e-12)


@pytest.mark.parametrize('signal, expected', [
    ([], math.nan), ([5.0], math.nan), ([5.0, 5.0, 5.0], 0.0), ([0.0, 2.0], 2.0 * 0.5 ** 0.25),
    ([0.0, math.nan, 1.0], math.nan)])
def test_del_of_empty_short_and_flat_signals(signal, expected):
    got = loads.damage_equivalent_load(signal, 4.0, 1.0)
    if math.isnan(expected):
        assert math.isnan(got)
    else:
        assert got == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize('m, n_eq', [(0.0, 1.0), (-4.0, 1.0), (math.nan, 1.0), (4.0, 0.0),
                                     (4.0, -1.0), (4.0, math.inf)])
def test_del_rejects_a_bad_exponent_or_cycle_count(m, n_eq):
    with pytest.raises(ValueError, match='Woehler exponent|equivalent cycles'):
        loads.damage_equivalent_load([0.0, 1.0, 0.0], m, n_eq)


def test_rainflow_rejects_non_finite_and_2d_signals():
    with pytest.raises(ValueError, match='non-finite'):
        loads.rainflow_cycles([0.0, math.inf, 1.0])
    with pytest.raises(ValueError, match='1-D'):
        loads.rainflow_cycles(np.zeros((3, 2)))


# ------------------------------------------------------------------------ load models
def test_tower_base_moment_of_a_known_state(turbine):
    assert turbine.tower_stiffness == 1.6547e6 and turbine.hub_height == 90.0
    assert loads.tower_base_moment(0.5, turbine) == pytest.approx(1.6547e6 * 0.5 * 90.0)
    np.testing.assert_allclose(loads.tower_base_moment([-0.1, 0.0, 0.2], turbine),
                               [-1.6547e6 * 9.0, 0.0, 1.6547e6 * 18.0])


def test_shaft_torque_of_a_known_state(turbine):
    # K_s delta + D_s (omega_r - omega_g / N_g) with delta = 4e-3, omega_r = 1.2,
    # omega_g = 97 x 1.19: 8.7354e8 x 4e-3 + 8.3478e7 x 0.01
    got = loads.shaft_torque(4e-3, 1.2, 97.0 * 1.19, turbine)
    assert got == pytest.approx(3494160.0 + 834780.0, rel=1e-12)
    with pytest.raises(ValueError, match='different shapes'):
        loads.shaft_torque([0.0, 1.0], [1.0], [97.0], turbine)


@pytest.mark.parametrize('x', [
    [1.2, 115.0, 4e-3, 0.3, 0.05, 2.0, 0.5, 3.0e4],
    [0.9, 90.0, -1e-3, -0.2, -0.1, 10.0, -1.0, 6.0e4]])
def test_load_models_are_the_plants_own_forces(turbine, x):
    """T_s is the rotor and generator torque, K_t xi the tower spring force, as in the plant.

    T_s is the torque in the plant's rotor and generator equations and K_t xi the spring force in
    its tower equation (model.nominal_dynamics, eqs 7-13).
    """
    model = TurbineModel(turbine)
    wind = 9.0
    f = model.nominal_dynamics(np.array(x), wind)
    t_r = float(aerodynamic_torque(x[0], wind - x[4], x[5], turbine.rotor_radius,
                                   turbine.air_density, turbine.min_rotor_speed_for_aero))
    t_s = loads.shaft_torque(x[2], x[0], x[1], turbine)
    assert turbine.rotor_inertia * f[0] == pytest.approx(t_r - t_s, rel=1e-9)
    assert turbine.generator_inertia * f[1] == pytest.approx(
        t_s / turbine.gear_ratio - x[7], rel=1e-9)
    spring = loads.tower_base_moment(x[3], turbine) / turbine.hub_height
    assert turbine.tower_mass * f[4] == pytest.approx(
        t_r / turbine.rotor_radius - spring - turbine.tower_damping * x[4], rel=1e-9)


# ---------------------------------------------------------------- actuators and energy
@pytest.mark.parametrize('rate', [-3.0, 0.0, 0.5, 8.0])
def test_pitch_travel_of_a_ramp(rate):
    t = np.arange(500) * DT
    assert loads.pitch_travel(t, np.full(t.size, rate)) == pytest.approx(abs(rate) * 5.0)


@pytest.mark.parametrize('amplitude, omega', [(2.0, 2 * math.pi), (0.5, math.pi)])
def test_pitch_travel_of_a_sine(amplitude, omega):
    """theta = A sin(w t) over whole periods travels 4 A per period."""
    periods = 3
    t = np.arange(round(periods * 2 * math.pi / omega / 1e-3)) * 1e-3
    rate = amplitude * omega * np.cos(omega * t)
    assert loads.pitch_travel(t, rate) == pytest.approx(4 * amplitude * periods, rel=1e-5)


@pytest.mark.parametrize('slope', [-2500.0, 0.0, 1000.0])
def test_torque_rate_rms_of_a_ramp(slope):
    t = np.arange(300) * DT
    assert loads.rate_rms(t, 3e4 + slope * t) == pytest.approx(abs(slope), abs=1e-6)


def test_torque_rate_rms_of_a_ramp_then_a_hold():
    t = np.arange(201) * DT
    x = np.where(t <= 1.0, 1000.0 * t, 1000.0)        # 100 steps at 1000 N m/s, 100 at 0
    assert loads.rate_rms(t, x) == pytest.approx(1000.0 * math.sqrt(0.5), rel=1e-9)


@pytest.mark.parametrize('power, n', [(2e6, 1000), (5e6, 36000)])
def test_energy_of_constant_power(power, n):
    t = np.arange(n) * DT
    assert loads.energy(t, np.full(n, power)) == pytest.approx(power * n * DT, rel=1e-12)


@pytest.mark.parametrize('fn', [loads.pitch_travel, loads.rate_rms, loads.energy])
def test_short_series_give_nan_and_bad_stamps_raise(fn):
    assert math.isnan(fn([], []))
    assert math.isnan(fn([0.0], [1.0]))
    with pytest.raises(ValueError, match='different shapes'):
        fn([0.0, 0.01], [1.0])
    with pytest.raises(ValueError, match='increase'):
        fn([0.0, 0.01, 0.01], [1.0, 2.0, 3.0])


@pytest.mark.parametrize('torque, pitch, expected', [
    (1.0, 0.0, (0, 0, 3)),             # at min pitch only
    (7.12656e4, 25.0, (3, 3, 0)),      # torque and pitch at their maxima
    (-7.12656e4, 12.0, (3, 0, 0)),     # |T_g,ref| at the bound
    (7.12655e4, 24.9, (0, 0, 0))])
def test_time_at_limits(turbine, torque, pitch, expected):
    t = np.arange(3) * DT
    got = loads.time_at_limits(t, np.full(3, torque), np.full(3, pitch), turbine)
    assert [got[k] for k in ('time_at_torque_limit_s', 'time_at_max_pitch_s',
                             'time_at_min_pitch_s')] == pytest.approx(
        [e * DT for e in expected])


# --------------------------------------------------------------------------- the run
def run_series(kind, n=2000, transient_at=10.0):
    """20 s at 100 Hz with known loads.

    xi and delta oscillate with a large amplitude up to 10 s, a small one after; P_e = 1 MW then 3
    MW; pitch rate 1 deg/s then 0; T_g,ref at its bound for the first 2 s.
    """
    t = np.arange(n) * DT
    late = t > transient_at
    amp = np.where(late, 0.01, 0.1)
    phase = np.cos(2 * np.pi * t)
    plant = {'rotor_speed': np.full(n, 1.0), 'generator_speed': np.full(n, 97.0),
             'shaft_twist': 4e-3 + 1e-4 * amp * 10 * phase,
             'tower_displacement': 0.3 + amp * phase, 'tower_velocity': np.zeros(n),
             'pitch_deg': np.zeros(n), 'pitch_rate_deg': np.where(late, 0.0, 1.0),
             'generator_torque': 3e4 + 100.0 * t, 'electrical_power': np.where(late, 3e6, 1e6)}
    cmd = {'pitch_ref_deg': np.where(t < 1.0, 0.0, 3.0),
           'generator_torque_ref': np.where(t < 2.0, 7.12656e4, 3e4)}
    stamps = np.round(t * 1e9).astype(np.int64)
    if kind == 'analysis':      # header seconds (series.load_series): time given as is
        return {topics.PLANT_STATE: Series(stamps, plant, t),
                topics.COMMAND: Series(stamps, cmd, t)}, t
    return {topics.PLANT_STATE: Series(stamps, plant),
            topics.COMMAND: Series(stamps, cmd)}, t


@pytest.mark.parametrize('kind', ['analysis', 'report'])
def test_whole_run_and_after_the_transient(turbine, kind):
    series, t = run_series(kind)
    whole = loads.load_metrics(series, turbine)
    after = loads.load_metrics(series, turbine, after=10.0)
    kh = turbine.tower_stiffness * turbine.hub_height
    assert whole['samples'] == 2000 and after['samples'] == 999     # t = 10.0 s excluded
    assert whole['duration_s'] == pytest.approx(20.0)
    assert after['equivalent_cycles'] == pytest.approx(9.99)
    # After 10 s, xi - 0.3 = a cos(2 pi t), a = 0.01 m, from t = 10.01 s (c a, c =
    # cos(0.02 pi), just past a peak) through 10 valleys and 9 peaks to c a at 19.99 s:
    # 18 half cycles of range 2a and two of (1 + c) a. The whole run is dominated by the
    # 0.2 m cycles of t <= 10 s.
    c = math.cos(0.02 * math.pi)
    damage = 9 * (0.02 * kh) ** 4 + ((1 + c) * 0.01 * kh) ** 4
    assert after['tower_base_del_Nm'] == pytest.approx((damage / 9.99) ** 0.25, rel=1e-9)
    assert whole['tower_base_del_Nm'] > 5 * after['tower_base_del_Nm']
    assert after['tower_base_moment_max_abs_Nm'] == pytest.approx(0.31 * kh, rel=1e-4)
    assert whole['pitch_travel_deg'] == pytest.approx(10.01)      # 1001 samples t <= 10 s
    assert after['pitch_travel_deg'] == 0.0
    assert after['pitch_ref_travel_deg'] == 0.0 and whole['pitch_ref_travel_deg'] == 3.0
    assert whole['torque_rate_rms_Nm_per_s'] == pytest.approx(100.0, rel=1e-9)
    assert whole['energy_kWh'] == pytest.approx((1001 * 1e6 + 999 * 3e6) * DT / 3.6e6)
    assert after['energy_kWh'] == pytest.approx(999 * 3e6 * DT / 3.6e6)
    assert after['mean_power_W'] == pytest.approx(3e6)
    assert whole['time_at_torque_limit_s'] == pytest.approx(2.0)
    assert after['time_at_torque_limit_s'] == 0.0
    assert whole['time_at_min_pitch_s'] == pytest.approx(1.0)
    # `after` is the same as cutting the series first.
    keep = t > 10.0
    cut = {k: Series(s.stamps[keep], {f: v[keep] for f, v in s.values.items()},
                     s.time[keep] if kind == 'analysis' else None) for k, s in series.items()}
    assert loads.load_metrics(cut, turbine) == pytest.approx(after, rel=1e-12)


def test_exponents_and_equivalent_frequency_are_parameters(turbine):
    series, _ = run_series('analysis')
    base = loads.load_metrics(series, turbine)
    other = loads.load_metrics(series, turbine, tower_wohler_exponent=10.0,
                               shaft_wohler_exponent=8.0, equivalent_frequency_hz=2.0)
    assert other['tower_del_wohler_exponent'] == 10.0
    assert other['shaft_del_wohler_exponent'] == 8.0
    assert other['equivalent_cycles'] == pytest.approx(2 * base['equivalent_cycles'])
    assert other['tower_base_del_Nm'] != pytest.approx(base['tower_base_del_Nm'])
    assert other['energy_kWh'] == base['energy_kWh']


def test_missing_or_empty_topics_give_nan(turbine):
    empty = Series(np.zeros(0, dtype=np.int64), {f: np.zeros(0) for f in (
        'rotor_speed', 'generator_speed', 'shaft_twist', 'tower_displacement',
        'pitch_rate_deg', 'generator_torque', 'electrical_power')})
    for series in ({}, {topics.PLANT_STATE: empty, topics.COMMAND: None}):
        m = loads.load_metrics(series, turbine)
        assert set(m) >= {key for key, _, _ in loads.LOAD_COLUMNS}
        for key in ('tower_base_del_Nm', 'shaft_del_Nm', 'pitch_travel_deg', 'energy_kWh',
                    'mean_power_W', 'time_at_torque_limit_s'):
            assert math.isnan(m[key]), key
    series, _ = run_series('analysis')
    after = loads.load_metrics(series, turbine, after=100.0)      # nothing after 100 s
    assert after['samples'] == 0 and math.isnan(after['tower_base_del_Nm'])


def test_load_columns_name_returned_keys(turbine):
    series, _ = run_series('analysis')
    m = loads.load_metrics(series, turbine)
    keys = [k for k, _, _ in loads.LOAD_COLUMNS]
    assert len(set(keys)) == len(keys) and len({h for _, h, _ in loads.LOAD_COLUMNS}) == len(keys)
    for key, header, digits in loads.LOAD_COLUMNS:
        assert key in m and isinstance(header, str) and header
        assert isinstance(digits, int) and digits >= 0
        assert math.isfinite(m[key])


@pytest.mark.parametrize('kind', ['analysis', 'report'])
def test_time_above_rated_power(turbine, kind):
    series, t = run_series(kind)
    s = series[topics.PLANT_STATE]
    assert loads.load_metrics(series, turbine)['time_above_rated_power_s'] == 0.0
    power = np.asarray(s['electrical_power']).copy()
    limit = loads.OVERPOWER_FACTOR * turbine.nominal_power
    power[100:250] = limit * 1.01           # 150 samples above
    power[300:320] = limit                  # at the limit: not above
    s.values['electrical_power'] = power
    assert loads.load_metrics(series, turbine)['time_above_rated_power_s'] == \
        pytest.approx(150 * DT)
    assert loads.load_metrics(series, turbine, after=10.0)['time_above_rated_power_s'] == 0.0

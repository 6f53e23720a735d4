"""The compiled kernels of the plant and the wind profiles give the bits of the Python code.

The ``ref_*`` functions and :class:`RefPlantSimulator` below are the pure-Python / numpy
implementations the kernels replaced, kept here (and only here) as the reference: the
aerodynamics of eqs (1)-(6), the friction of eq. (19), d(t), T_Fd of eq. (26), the model's
outputs, the plant's pure-float right-hand side and RK4 loop, the wind estimator's
C_p-and-slope, the plant node's outputs, and the sampled wind profiles. Every comparison is
bitwise (the float64 bit patterns, signed zeros included; a NaN must be a NaN where the
reference has one, its payload is not compared).
"""

import bisect
import math

import numpy as np
import pytest

from vswt_common import jit
from vswt_controller.pi import PiController, PiParameters
from vswt_controller.swtc import SwtcController
from vswt_plant import aero
from vswt_plant.aero import (
    aero_constants,
    aero_outputs,
    aerodynamic_power,
    aerodynamic_power_scalar,
    aerodynamic_torque,
    aerodynamic_torque_scalar,
    power_coefficient,
    power_coefficient_and_slope_scalar,
    power_coefficient_scalar,
    thrust_coefficient,
    thrust_force,
    tip_speed_ratio,
    tip_speed_ratio_scalar,
)
from vswt_plant.friction import (
    SQUARE_BY_POW,
    SQUARE_BY_PRODUCT,
    FrictionParameters,
    friction_torque,
    friction_torque_scalar,
)
from vswt_plant.integrate import PlantSimulator, advance_period, simulate
from vswt_plant.model import (
    NCONSTANTS,
    NSTATES,
    OUTPUT_NAMES,
    Uncertainty,
    disturbance_into,
    plant_outputs,
    plant_rhs,
    saturate_command,
    uncertainty_term_into,
)
from vswt_wind.profiles import (
    CsvWind,
    SinusoidWind,
    interpolate_samples,
    make_profile,
    periodic_sample,
)

from reference_plant import ref_friction_scalar, ref_power_coefficient_and_slope, ref_scalar_rhs

T = 0.01
NEG = 'reference_minus_measured'
UNCERTAINTIES = {
    'nominal': None,
    'paper': Uncertainty(),
    'stribeck': Uncertainty(friction=FrictionParameters(5.0, 8.0, 2.0, 0.3),
                            disturbance_amplitude=0.05, disturbance_frequency=1.3,
                            disturbance_gains=(1.0, 0.5, 0.0, 0.0, 2.0, 0.0, 0.0, 1.0)),
    'friction_only': Uncertainty(friction=FrictionParameters(5.0, 8.0, 2.0, 0.3),
                                 disturbance_amplitude=0.0),
    'disturbance_only': Uncertainty(friction=None),
}


# ======================================================================================
# The reference: the code the kernels replaced
# ======================================================================================
def ref_tip_speed_ratio(rotor_speed, relative_wind_speed, rotor_radius):
    w = np.asarray(rotor_speed, dtype=float)
    v = np.asarray(relative_wind_speed, dtype=float)
    moving = v > aero.MIN_RELATIVE_WIND
    with np.errstate(divide='ignore', invalid='ignore'):
        lam = np.where(moving, w * rotor_radius / np.where(moving, v, 1.0),
                       np.sign(w) * np.inf)
    return lam[()] if lam.ndim == 0 else lam


def ref_power_coefficient(tip_speed_ratio, pitch_deg):
    lam = np.asarray(tip_speed_ratio, dtype=float)
    dth = np.asarray(pitch_deg, dtype=float) - 2.0
    with np.errstate(invalid='ignore'):
        cp = ((0.5 - 0.0167 * dth) * np.sin(np.pi * (lam + 0.1) / (18.0 - 0.3 * dth))
              - 0.00184 * (lam - 3.0) * dth)
    return cp[()] if cp.ndim == 0 else cp


def ref_thrust_coefficient(tip_speed_ratio, pitch_deg):
    lam = np.asarray(tip_speed_ratio, dtype=float)
    with np.errstate(divide='ignore', invalid='ignore'):
        ct = ref_power_coefficient(lam, pitch_deg) / lam
    return ct[()] if np.ndim(ct) == 0 else ct


def ref_aerodynamic_power(rotor_speed, relative_wind_speed, pitch_deg, rotor_radius,
                          air_density):
    v = np.asarray(relative_wind_speed, dtype=float)
    moving = v > aero.MIN_RELATIVE_WIND
    vpos = np.where(moving, v, 0.0)
    lam = np.asarray(rotor_speed, dtype=float) * rotor_radius / np.where(moving, v, 1.0)
    power = (0.5 * air_density * math.pi * rotor_radius ** 2 * vpos ** 3
             * ref_power_coefficient(lam, pitch_deg))
    power = np.where(moving, power, 0.0)
    return power[()] if power.ndim == 0 else power


def ref_aerodynamic_torque(rotor_speed, relative_wind_speed, pitch_deg, rotor_radius,
                           air_density, min_rotor_speed=0.01):
    power = ref_aerodynamic_power(rotor_speed, relative_wind_speed, pitch_deg,
                                  rotor_radius, air_density)
    torque = power / np.maximum(np.asarray(rotor_speed, dtype=float), min_rotor_speed)
    return torque[()] if np.ndim(torque) == 0 else torque


def ref_thrust_force(rotor_speed, relative_wind_speed, pitch_deg, rotor_radius,
                     air_density, min_rotor_speed=0.01):
    return ref_aerodynamic_torque(rotor_speed, relative_wind_speed, pitch_deg,
                                  rotor_radius, air_density, min_rotor_speed) / rotor_radius


def ref_friction_torque(speed, params):
    w = np.asarray(speed, dtype=float)
    s = np.sign(w)
    torque = (params.coulomb * s
              + (params.stiction - params.coulomb)
              * np.exp(-(w / params.stiction_velocity) ** 2) * s
              + params.viscous * w)
    return torque[()] if torque.ndim == 0 else torque


def ref_disturbance(unc, t):
    return (unc.disturbance_amplitude * math.sin(unc.disturbance_frequency * t)
            * np.asarray(unc.disturbance_gains))


def ref_uncertainty_term(model, x, t, unc):
    x = np.asarray(x, dtype=float)
    if unc is None:
        return np.zeros(x.shape)
    fn = np.zeros(x.shape)
    if unc.friction is not None:
        fn[0] = -ref_friction_torque(x[0], unc.friction) / model.params.rotor_inertia
        fn[1] = -ref_friction_torque(x[1], unc.friction) / model.params.generator_inertia
    d = ref_disturbance(unc, t)
    return fn + (d if x.ndim == 1 else d[:, None])


def ref_outputs(model, x, wind_speed, unc=None):
    p = model.params
    x = np.asarray(x, dtype=float)
    vr = np.subtract(wind_speed, x[4])
    friction = None if unc is None else unc.friction
    zero = np.zeros(np.shape(x[0]))
    out = {
        'relative_wind_speed': vr,
        'tip_speed_ratio': ref_tip_speed_ratio(x[0], vr, p.rotor_radius),
        'power_coefficient': ref_power_coefficient(
            ref_tip_speed_ratio(x[0], vr, p.rotor_radius), x[5]),
        'aerodynamic_torque': ref_aerodynamic_torque(
            x[0], vr, x[5], p.rotor_radius, p.air_density, p.min_rotor_speed_for_aero),
        'aerodynamic_power': ref_aerodynamic_power(x[0], vr, x[5], p.rotor_radius,
                                                   p.air_density),
        'thrust_force': ref_thrust_force(x[0], vr, x[5], p.rotor_radius, p.air_density,
                                         p.min_rotor_speed_for_aero),
        'electrical_power': x[7] * x[1],
        'rotor_friction_torque': (zero if friction is None
                                  else ref_friction_torque(x[0], friction)),
        'generator_friction_torque': (zero if friction is None
                                      else ref_friction_torque(x[1], friction)),
    }
    if x.ndim == 1:
        out = {k: float(v) for k, v in out.items()}
    return out


class RefPlantSimulator:
    """The former PlantSimulator: python floats, a pure-float RK4 loop."""

    def __init__(self, model, x0, uncertainty=None, substeps=4, t0=0.0):
        self.model = model
        self.substeps = int(substeps)
        self.time = float(t0)
        self._x = [float(v) for v in np.asarray(x0, dtype=float).reshape(-1)]
        self._rhs = ref_scalar_rhs(model, uncertainty)
        self.applied_command = np.zeros(2)
        self.command_saturated = False

    @property
    def state(self):
        return np.array(self._x)

    def advance(self, u, wind_speed, period, saturate=True):
        if saturate:
            u, sat = saturate_command(u, self.model.params)
        else:
            u = np.asarray(u, dtype=float).reshape(-1)
            sat = False
        v = float(wind_speed)
        self.applied_command = u
        self.command_saturated = sat
        u0, u1 = float(u[0]), float(u[1])
        rhs = self._rhs
        n = self.substeps
        h = float(period) / n
        hh = 0.5 * h
        h6 = h / 6.0
        x = self._x
        t0 = self.time
        for i in range(n):
            t = t0 + i * h
            k1 = rhs(t, x, u0, u1, v)
            k2 = rhs(t + hh, [a + hh * b for a, b in zip(x, k1, strict=False)], u0, u1, v)
            k3 = rhs(t + hh, [a + hh * b for a, b in zip(x, k2, strict=False)], u0, u1, v)
            k4 = rhs(t + h, [a + h * b for a, b in zip(x, k3, strict=False)], u0, u1, v)
            x = [a + h6 * (b1 + 2.0 * (b2 + b3) + b4)
                 for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=False)]
        self._x = x
        self.time = t0 + float(period)
        return np.array(x)


def ref_node_outputs(model, uncertainty, x, wind_speed):
    """vswt_plant.plant_node.PlantNode._outputs as it is written there (x a list)."""
    t = model.params
    guard, R = t.min_rotor_speed_for_aero, t.rotor_radius
    k_power = 0.5 * t.air_density * math.pi * t.rotor_radius ** 2
    friction = None if uncertainty is None else uncertainty.friction
    w, vr = x[0], wind_speed - x[4]
    if not (vr > 0.0 and w > guard):
        o = ref_outputs(model, np.array(x), wind_speed, uncertainty)
        return tuple(o[k] for k in OUTPUT_NAMES)
    lam = w * R / vr
    dth = x[5] - 2.0
    cp = float((0.5 - 0.0167 * dth) * np.sin(np.pi * (lam + 0.1) / (18.0 - 0.3 * dth))
               - 0.00184 * (lam - 3.0) * dth)
    power = float(k_power * np.power(vr, 3) * cp)
    torque = power / w
    if friction is None:
        fr = fg = 0.0
    else:
        fr = float(ref_friction_torque(w, friction))
        fg = float(ref_friction_torque(x[1], friction))
    return (vr, lam, cp, torque, power, torque / R, x[7] * x[1], fr, fg)


def ref_interpolate(times, speeds, t):
    if t <= times[0]:
        return speeds[0]
    if t >= times[-1]:
        return speeds[-1]
    i = bisect.bisect_right(times, t)
    t0, t1 = times[i - 1], times[i]
    return speeds[i - 1] + (t - t0) / (t1 - t0) * (speeds[i] - speeds[i - 1])


def ref_turbulent(wind, t):
    position = (t / wind.time_step) % wind._n
    i = int(position)
    frac = position - i
    v0 = wind.samples[i]
    return float(v0 + frac * (wind.samples[(i + 1) % wind._n] - v0))


# ======================================================================================
# Helpers
# ======================================================================================
def assert_bits(actual, expected):
    """Equal float64 bit patterns; NaN where the reference has NaN (payload not compared)."""
    a = np.atleast_1d(np.asarray(actual, dtype=np.float64))
    b = np.atleast_1d(np.asarray(expected, dtype=np.float64))
    assert a.shape == b.shape
    nan = np.isnan(b)
    assert np.array_equal(np.isnan(a), nan)
    bad = np.flatnonzero(a[~nan].view(np.int64) != b[~nan].view(np.int64))
    assert bad.size == 0, (f'{bad.size} of {a.size} values differ, e.g. '
                           f'{a[~nan][bad[:3]].tolist()} != {b[~nan][bad[:3]].tolist()}')


def random_states(n, seed):
    """States in and around the operating range, with below-guard and reversed rotors."""
    rng = np.random.default_rng(seed)
    lo = np.array([0.0, 0.0, -5e-3, -0.1, -0.5, 0.0, -5.0, -7e4])
    hi = np.array([2.5, 190.0, 5e-3, 0.1, 0.5, 25.0, 5.0, 7e4])
    x = lo + (hi - lo) * rng.random((n, NSTATES))
    special = rng.random(n)
    x[special < 0.05, 0] = 0.0
    x[(special >= 0.05) & (special < 0.1), 0] = 0.004
    x[(special >= 0.1) & (special < 0.15), 0] = -0.2
    x[(special >= 0.15) & (special < 0.2), 1] = 0.0
    return x


def random_winds(n, seed):
    """Free-stream winds 0-30 m/s, with some exact zeros and near-still air."""
    rng = np.random.default_rng(seed)
    v = rng.uniform(0.0, 30.0, n)
    pick = rng.random(n)
    v[pick < 0.05] = 0.0
    v[(pick >= 0.05) & (pick < 0.1)] = 5e-4
    return v


@pytest.fixture(scope='module')
def aero_c(params):
    return aero_constants(params.rotor_radius, params.air_density,
                          params.min_rotor_speed_for_aero)


N_RANDOM = 5000


# ======================================================================================
# (a) Random in-range arguments
# ======================================================================================
@pytest.mark.parametrize('seed', [0, 1])
def test_power_coefficient_random(seed):
    rng = np.random.default_rng(seed)
    lam = rng.uniform(-2.0, 25.0, N_RANDOM)
    pitch = rng.uniform(-5.0, 45.0, N_RANDOM)
    expected = ref_power_coefficient(lam, pitch)
    assert_bits(power_coefficient(lam, pitch), expected)
    assert_bits([power_coefficient_scalar(a, b) for a, b in zip(lam, pitch,
                                                                strict=False)], expected)
    assert_bits([float(power_coefficient(a, b)) for a, b in zip(lam[:500], pitch[:500],
                                                                strict=False)],
                expected[:500])
    # the wind estimator's copy and the slope kernel
    pairs = [power_coefficient_and_slope_scalar(a, b) for a, b in zip(lam, pitch, strict=False)]
    refs = [ref_power_coefficient_and_slope(a, b) for a, b in zip(lam, pitch, strict=False)]
    assert_bits(np.array(pairs), np.array(refs))
    # broadcasting and shapes
    grid = power_coefficient(lam[:40].reshape(8, 5), pitch[:5])
    assert grid.shape == (8, 5)
    assert_bits(grid, ref_power_coefficient(lam[:40].reshape(8, 5), pitch[:5]))
    assert type(power_coefficient(9.0, 0.0)) is np.float64


@pytest.mark.skipif(not jit.ENABLED, reason='interpreted (VSWT_JIT=0), eq. (3) divides by '
                    'zero at theta = 60 deg and CPython raises where numpy gives inf')
def test_power_coefficient_edges():
    lam = np.array([np.inf, -np.inf, np.nan, 0.0, -0.0, 9.4419, 1e300])
    for pitch in (0.0, 2.0, 60.0, -1e-300):
        assert_bits(power_coefficient(lam, pitch), ref_power_coefficient(lam, pitch))
    assert_bits(thrust_coefficient(lam, 3.0), ref_thrust_coefficient(lam, 3.0))


@pytest.mark.parametrize('seed', [0, 1])
def test_aerodynamics_random(params, aero_c, seed):
    rng = np.random.default_rng(seed)
    w = random_states(N_RANDOM, seed)[:, 0]
    v = random_winds(N_RANDOM, seed) - rng.uniform(-0.5, 0.5, N_RANDOM)
    pitch = rng.uniform(0.0, 25.0, N_RANDOM)
    R, rho, guard = params.rotor_radius, params.air_density, params.min_rotor_speed_for_aero
    cases = [
        (tip_speed_ratio(w, v, R), ref_tip_speed_ratio(w, v, R)),
        (aerodynamic_power(w, v, pitch, R, rho), ref_aerodynamic_power(w, v, pitch, R, rho)),
        (aerodynamic_torque(w, v, pitch, R, rho, guard),
         ref_aerodynamic_torque(w, v, pitch, R, rho, guard)),
        (aerodynamic_torque(w, v, pitch, R, rho), ref_aerodynamic_torque(w, v, pitch, R, rho)),
        (thrust_force(w, v, pitch, R, rho, guard),
         ref_thrust_force(w, v, pitch, R, rho, guard)),
        (thrust_coefficient(w * R / 8.0, pitch), ref_thrust_coefficient(w * R / 8.0, pitch)),
    ]
    for actual, expected in cases:
        assert_bits(actual, expected)
    # the scalar kernels, one call per point
    assert_bits([tip_speed_ratio_scalar(a, b, R) for a, b in zip(w, v, strict=False)],
                ref_tip_speed_ratio(w, v, R))
    assert_bits([aerodynamic_power_scalar(a, b, c, aero_c) for a, b, c in zip(w, v, pitch,
                                                                              strict=False)],
                ref_aerodynamic_power(w, v, pitch, R, rho))
    assert_bits([aerodynamic_torque_scalar(a, b, c, aero_c) for a, b, c in zip(w, v, pitch,
                                                                               strict=False)],
                ref_aerodynamic_torque(w, v, pitch, R, rho, guard))
    # numpy scalars in, numpy scalars out, as before
    for a, b, c in zip(w[:300], v[:300], pitch[:300], strict=False):
        got = aerodynamic_torque(a, b, c, R, rho, guard)
        assert type(got) is np.float64
        assert_bits(got, ref_aerodynamic_torque(a, b, c, R, rho, guard))
        assert_bits(tip_speed_ratio(float(a), float(b), R), ref_tip_speed_ratio(a, b, R))


@pytest.mark.parametrize('name', list(UNCERTAINTIES))
def test_aero_outputs_and_node_outputs_random(model, name):
    """aero_outputs and plant_outputs against the model's numpy outputs and the node's copy."""
    unc = UNCERTAINTIES[name]
    x = random_states(N_RANDOM // 5, seed=3)
    v = random_winds(N_RANDOM // 5, seed=4)
    c = model.kernel_constants(unc)
    out = np.empty(9)
    for xi, vi in zip(x, v, strict=False):
        expected = [ref_outputs(model, xi, vi, unc)[k] for k in OUTPUT_NAMES]
        plant_outputs(xi, vi, c, out)
        assert_bits(out, expected)
        aero_outputs(xi[0], vi, xi[4], xi[5], c, out)
        assert_bits(out[:6], expected[:6])
        got = model.outputs(xi, vi, unc)
        assert list(got) == list(OUTPUT_NAMES) and all(type(g) is float for g in got.values())
        assert_bits(list(got.values()), expected)
        vr = vi - xi[4]
        if not 0.0 < vr <= aero.MIN_RELATIVE_WIND:
            # the node's own copy differs only there (it skips the still-air threshold)
            assert_bits(out[:6], ref_node_outputs(model, unc, xi.tolist(), vi)[:6])
    # many states at once: the numpy path, unchanged
    xs = x[:200].T
    many = model.outputs(xs, v[:200], unc)
    ref_many = ref_outputs(model, xs, v[:200], unc)
    for k in OUTPUT_NAMES:
        assert_bits(many[k], ref_many[k])


@pytest.mark.filterwarnings('ignore:overflow:RuntimeWarning')   # the reference at 1e300
@pytest.mark.parametrize('fr', [FrictionParameters(), FrictionParameters(5.0, 8.0, 2.0, 0.3),
                                FrictionParameters(0.0, 3.0, 0.1, 0.01)])
def test_friction_random(fr):
    rng = np.random.default_rng(5)
    w = rng.uniform(-3.0, 3.0, N_RANDOM) * rng.choice([1e-3, 1.0, 100.0], N_RANDOM)
    w[:4] = [0.0, -0.0, 1e-300, -1e-300]
    if jit.ENABLED:             # interpreted, math.pow overflows where numpy gives inf
        w[4:10] = [np.inf, -np.inf, 1e300, 0.3, -0.3, 189.0]
    args = (fr.coulomb, fr.stiction, fr.viscous, fr.stiction_velocity)
    # arrays: numpy squared by a product; scalars: by libm pow
    assert_bits(friction_torque(w, fr), ref_friction_torque(w, fr))
    assert_bits(friction_torque(w.reshape(50, -1), fr), ref_friction_torque(w.reshape(50, -1), fr))
    scalars = [ref_friction_torque(a, fr) for a in w]
    assert_bits([friction_torque(a, fr) for a in w], scalars)
    assert_bits([friction_torque(float(a), fr) for a in w], scalars)
    assert_bits([friction_torque_scalar(a, *args, SQUARE_BY_POW) for a in w], scalars)
    assert all(type(friction_torque(a, fr)) is np.float64 for a in w[:20])
    # the right-hand side's product form
    assert_bits([friction_torque_scalar(a, *args, SQUARE_BY_PRODUCT) for a in w],
                [ref_friction_scalar(a, *args) for a in w])


def test_the_two_squares_do_differ():
    """The reason for SQUARE_BY_POW: numpy's scalar square is libm pow, not a product."""
    r = np.random.default_rng(6).uniform(-5.0, 5.0, 20000)
    assert np.count_nonzero(np.array([np.float64(a) ** 2 for a in r]) != r * r) > 0


@pytest.mark.parametrize('name', list(UNCERTAINTIES))
def test_uncertainty_and_disturbance_random(model, name):
    unc = UNCERTAINTIES[name]
    x = random_states(N_RANDOM // 5, seed=7)
    t = np.random.default_rng(8).uniform(-10.0, 700.0, x.shape[0])
    c = model.kernel_constants(unc)
    out = np.empty(NSTATES)
    for xi, ti in zip(x, t, strict=False):
        expected = ref_uncertainty_term(model, xi, ti, unc)
        uncertainty_term_into(xi, ti, c, out)
        assert_bits(out, expected)
        assert_bits(model.uncertainty_term(xi, ti, unc), expected)
        if unc is not None:
            assert_bits(unc.disturbance(ti), ref_disturbance(unc, ti))
            disturbance_into(ti, unc.disturbance_amplitude, unc.disturbance_frequency,
                             np.asarray(unc.disturbance_gains), out)
            assert_bits(out, ref_disturbance(unc, ti))
    assert_bits(model.uncertainty_term(x[:50].T, 3.0, unc),
                ref_uncertainty_term(model, x[:50].T, 3.0, unc))


@pytest.mark.parametrize('name', list(UNCERTAINTIES))
def test_rhs_random(model, name):
    unc = UNCERTAINTIES[name]
    rng = np.random.default_rng(9)
    x = random_states(N_RANDOM // 2, seed=10)
    v = random_winds(x.shape[0], seed=11)
    u = np.column_stack([rng.uniform(-2.0, 27.0, x.shape[0]),
                         rng.uniform(-8e4, 8e4, x.shape[0])])
    t = rng.uniform(0.0, 700.0, x.shape[0])
    ref = ref_scalar_rhs(model, unc)
    new = model._scalar_rhs(unc)
    c = model.kernel_constants(unc)
    out = np.empty(NSTATES)
    for xi, vi, ui, ti in zip(x, v, u, t, strict=False):
        expected = ref(ti, xi.tolist(), ui[0], ui[1], vi)
        plant_rhs(ti, xi, ui[0], ui[1], vi, c, out)
        assert_bits(out, expected)
        got = new(ti, xi.tolist(), ui[0], ui[1], vi)
        assert type(got) is list
        assert_bits(got, expected)


@pytest.mark.parametrize('name', ['nominal', 'paper', 'stribeck'])
@pytest.mark.parametrize('substeps', [1, 4, 7])
def test_advance_random(model, name, substeps):
    """One period from random states, commands (some outside the limits), winds and times."""
    unc = UNCERTAINTIES[name]
    rng = np.random.default_rng(12 + substeps)
    x = random_states(300, seed=13)
    v = random_winds(300, seed=14)
    u = np.column_stack([rng.uniform(-3.0, 28.0, 300), rng.uniform(-9e4, 9e4, 300)])
    t = rng.uniform(0.0, 700.0, 300)
    period = rng.choice([0.01, 0.005, 0.02, 0.0125], 300)
    for saturate in (True, False):
        for xi, vi, ui, ti, pi in zip(x, v, u, t, period, strict=False):
            ref = RefPlantSimulator(model, xi, unc, substeps=substeps, t0=ti)
            new = PlantSimulator(model, xi, uncertainty=unc, substeps=substeps, t0=ti)
            expected = ref.advance(ui, vi, pi, saturate=saturate)
            got = new.advance(ui, vi, pi, saturate=saturate)
            assert_bits(got, expected)
            assert_bits(new.state, expected)
            assert_bits(new.applied_command, ref.applied_command)
            assert new.command_saturated == ref.command_saturated
            assert new.time == ref.time


def test_advance_takes_lists_and_tuples(model):
    ref = RefPlantSimulator(model, [1.26, 120.0, 0, 0, 0, 0, 0, 0])
    new = PlantSimulator(model, [1.26, 120.0, 0, 0, 0, 0, 0, 0])
    for u in ([3.0, 2e4], (30.0, -1e5), np.array([[1.0, 1e4]]), np.array([2, 30000])):
        assert_bits(new.advance(u, 8.0, T), ref.advance(u, 8.0, T))
        assert_bits(new.applied_command, ref.applied_command)
        assert new.command_saturated == ref.command_saturated


@pytest.mark.parametrize('u, v, period, match', [
    ([float('nan'), 0.0], 8.0, T, 'command'),
    ([0.0, float('inf')], float('nan'), 0.0, 'command'),
    ([0.0, 0.0, 1.0], 8.0, T, 'command'),
    ([0.0, 0.0], float('nan'), 0.0, 'wind_speed'),
    ([0.0, 0.0], 8.0, 0.0, 'period'),
    ([0.0, 0.0], 8.0, -T, 'period'),
])
@pytest.mark.parametrize('saturate', [True, False])
def test_advance_rejects_and_leaves_the_state(model, u, v, period, match, saturate):
    sim = PlantSimulator(model, [1.26, 120.0, 0, 0, 0, 0, 0, 0], t0=1.0)
    before = sim.state
    with pytest.raises(ValueError, match=match):
        sim.advance(u, v, period, saturate=saturate)
    assert_bits(sim.state, before)
    assert sim.time == 1.0


# ======================================================================================
# (b) Realistic trajectories: the paper's Region II and Region III cases
# ======================================================================================
def _region_case(params, region):
    if region == 'II':
        wind = SinusoidWind(mean=7.0, amplitude=4.0, frequency=0.1, phase=0.0)
        swtc = SwtcController(params)
        return wind, (lambda t, x: swtc(t, x)), [1.26, params.gear_ratio * 1.26, 0, 0, 0, 0,
                                                 0, 0]
    wind = SinusoidWind(mean=18.0, amplitude=7.0, frequency=0.1, phase=0.0)
    pi = PiController(params, T, PiParameters(error=NEG, output_units='rad'))
    return wind, (lambda t, x: pi.step(x[0])), [1.26, 0, 0, 0, 0, 0, 0, 0]


@pytest.fixture(scope='module', params=[(r, u) for r in ('II', 'III')
                                        for u in ('nominal', 'paper', 'stribeck')],
                ids=lambda p: f'region{p[0]}-{p[1]}')
def lockstep_run(request, model, params):
    """2,000 steps of the old and the new plant on the same commands and winds."""
    region, name = request.param
    unc = UNCERTAINTIES[name]
    wind, controller, x0 = _region_case(params, region)
    ref = RefPlantSimulator(model, x0, unc)
    new = PlantSimulator(model, x0, uncertainty=unc)
    n = 2000
    rec = {k: np.empty((n, NSTATES)) for k in ('ref', 'new', 'ref_d', 'new_d')}
    rec.update({k: np.empty((n, 9)) for k in ('ref_o', 'new_o')})
    winds = np.empty(n)
    for k in range(n):
        t = k * T
        v = wind(t)
        winds[k] = v
        xr = ref.state
        u = controller(t, xr)
        rec['ref_o'][k] = [ref_outputs(model, xr, v, unc)[o] for o in OUTPUT_NAMES]
        rec['new_o'][k] = list(model.outputs(new.state, v, unc).values())
        rec['ref_d'][k] = ref_uncertainty_term(model, xr, t, unc)
        rec['new_d'][k] = model.uncertainty_term(new.state, t, unc)
        rec['ref'][k] = ref.advance(u, v, T)
        rec['new'][k] = new.advance(u, v, T)
    return rec, winds


def test_trajectory_states(lockstep_run):
    rec, _ = lockstep_run
    assert np.all(np.isfinite(rec['ref']))
    assert_bits(rec['new'], rec['ref'])


def test_trajectory_outputs_and_uncertainty(lockstep_run):
    rec, _ = lockstep_run
    assert_bits(rec['new_o'], rec['ref_o'])
    assert_bits(rec['new_d'], rec['ref_d'])


@pytest.mark.parametrize('name', ['nominal', 'paper'])
def test_simulate_region_two(model, params, name):
    """simulate() (which resets plant.time to numpy floats) against the old loop."""
    unc = UNCERTAINTIES[name]
    wind, controller, x0 = _region_case(params, 'II')
    res = simulate(model, x0, 20.0, T, controller, wind, uncertainty=unc)
    ref = RefPlantSimulator(model, x0, unc)
    states = [ref.state]
    for k in range(res.inputs.shape[0]):
        states.append(ref.advance(res.inputs[k], res.wind_speed[k], T, saturate=False))
        ref.time = res.time[k + 1]
    assert_bits(res.states, np.array(states))


# ======================================================================================
# Wind profiles
# ======================================================================================
def test_csv_interpolation(tmp_path):
    rng = np.random.default_rng(15)
    times = np.cumsum(rng.uniform(0.01, 2.0, 400))
    speeds = rng.uniform(0.0, 25.0, 400)
    path = tmp_path / 'w.csv'
    path.write_text('time,wind_speed\n' + ''.join(f'{float(a)!r},{float(b)!r}\n'
                                                  for a, b in zip(times, speeds, strict=False)))
    wind = CsvWind(str(path))
    t = np.concatenate([rng.uniform(times[0] - 5, times[-1] + 5, N_RANDOM), times,
                        [times[0], times[-1], -1e300, 1e300]])
    expected = [ref_interpolate(wind.times, wind.speeds, a) for a in t]
    got = [wind(a) for a in t]
    assert all(type(g) is float for g in got)
    assert_bits(got, expected)
    ints = np.arange(-3, 700)
    assert_bits([wind(int(a)) for a in ints],
                [ref_interpolate(wind.times, wind.speeds, int(a)) for a in ints])


def test_interpolation_single_sample_and_nan():
    one = np.array([3.0])
    assert interpolate_samples(one, np.array([7.5]), -1.0) == 7.5
    assert interpolate_samples(one, np.array([7.5]), 9.0) == 7.5
    assert math.isnan(interpolate_samples(np.array([0.0, 1.0]), np.array([1.0, 2.0]), math.nan))


def test_turbulence_interpolation():
    wind = make_profile('turbulence', {'mean_speed': 11.4, 'turbulence_class': 'A', 'seed': 7,
                                       'duration': 600.0, 'time_step': 0.01,
                                       'hub_height': 90.0})
    rng = np.random.default_rng(16)
    t = np.concatenate([np.arange(60000) * 0.01,              # a 600 s run's steps
                        rng.uniform(-1000.0, 2000.0, N_RANDOM), [0.0, 600.0, 599.995, -0.0]])
    expected = [ref_turbulent(wind, a) for a in t]
    got = [wind(a) for a in t]
    assert all(type(g) is float for g in got)
    assert_bits(got, expected)
    # the one place the old code raised (IndexError): a position that rounds up to n
    assert periodic_sample(wind.samples, 0.01, -1e-300) == wind.samples[0]
    assert math.isnan(periodic_sample(wind.samples, 0.01, math.nan))


def test_file_profiles(tmp_path):
    from wind_files import smooth_field, write_bts, write_hh
    rows = [(k * 0.05, 8.0 + math.sin(k * 0.1), 0, 0, 0, 0, 0, 0.1 * (k % 3))
            for k in range(300)]
    write_hh(tmp_path / 'w.hh', rows)
    hh = make_profile('hh', {'file': str(tmp_path / 'w.hh')})
    field = smooth_field(200, 3, 3)
    write_bts(tmp_path / 'w.bts', field, dy=10.0, dz=10.0, dt=0.05, hub_height=90.0,
              z_bottom=80.0)
    bts = make_profile('bts', {'file': str(tmp_path / 'w.bts')})
    t = np.random.default_rng(17).uniform(-1.0, 16.0, N_RANDOM)
    for wind in (hh, bts):
        assert_bits([wind(a) for a in t], [ref_interpolate(wind.times, wind.speeds, a)
                                           for a in t])


# ======================================================================================
# A kernel's .py_func equals the compiled kernel
# ======================================================================================
@pytest.mark.skipif(not jit.ENABLED, reason='interpreted (VSWT_JIT=0): nothing is compiled')
def test_python_functions_equal_compiled(model, params, aero_c):
    rng = np.random.default_rng(18)
    unc = UNCERTAINTIES['stribeck']
    c = model.kernel_constants(unc)
    assert c.shape == (NCONSTANTS,)
    for _ in range(300):
        lam, pitch = rng.uniform(0.0, 20.0), rng.uniform(0.0, 25.0)
        w, v, xv = rng.uniform(0.02, 2.0), rng.uniform(3.0, 25.0), rng.uniform(-0.5, 0.5)
        for kern, args in ((power_coefficient_scalar, (lam, pitch)),
                           (power_coefficient_and_slope_scalar, (lam, pitch)),
                           (tip_speed_ratio_scalar, (w, v, params.rotor_radius)),
                           (aerodynamic_power_scalar, (w, v, pitch, aero_c)),
                           (aerodynamic_torque_scalar, (w, v, pitch, aero_c)),
                           (friction_torque_scalar, (w, 5.0, 8.0, 2.0, 0.3, SQUARE_BY_POW)),
                           (friction_torque_scalar, (w, 5.0, 8.0, 2.0, 0.3, SQUARE_BY_PRODUCT))):
            assert_bits(kern.py_func(*args), kern(*args))
        x = random_states(1, seed=int(rng.integers(1 << 30)))[0]
        x[0] = w
        t = rng.uniform(0.0, 600.0)
        a, b = np.empty(9), np.empty(9)
        plant_outputs.py_func(x, v, c, a)
        plant_outputs(x, v, c, b)
        assert_bits(a, b)
        aero_outputs.py_func(w, v, xv, pitch, c, a)
        aero_outputs(w, v, xv, pitch, c, b)
        assert_bits(a, b)
        a, b = np.empty(NSTATES), np.empty(NSTATES)
        plant_rhs.py_func(t, x, 3.0, 2e4, v, c, a)
        plant_rhs(t, x, 3.0, 2e4, v, c, b)
        assert_bits(a, b)
        uncertainty_term_into.py_func(x, t, c, a)
        uncertainty_term_into(x, t, c, b)
        assert_bits(a, b)
        gains = np.asarray(unc.disturbance_gains)
        disturbance_into.py_func(t, 0.05, 1.3, gains, a)
        disturbance_into(t, 0.05, 1.3, gains, b)
        assert_bits(a, b)
        states = [x.copy(), x.copy()]
        outs = [np.empty(NSTATES), np.empty(NSTATES)]
        applied = [np.empty(2), np.empty(2)]
        cmd = np.array([rng.uniform(-2, 27), rng.uniform(-8e4, 8e4)])
        codes = [f(states[i], cmd, v, t, T, 4, True, c, np.empty((5, NSTATES)), applied[i],
                   outs[i]) for i, f in enumerate((advance_period.py_func, advance_period))]
        assert codes[0] == codes[1]
        assert_bits(outs[0], outs[1])
        assert_bits(applied[0], applied[1])
    times, speeds = np.cumsum(rng.uniform(0.1, 1.0, 50)), rng.uniform(0, 20, 50)
    samples = rng.uniform(0, 20, 64)
    for t in rng.uniform(-5.0, 60.0, 300):
        assert_bits(interpolate_samples.py_func(times, speeds, t),
                    interpolate_samples(times, speeds, t))
        assert_bits(periodic_sample.py_func(samples, 0.01, t), periodic_sample(samples, 0.01, t))

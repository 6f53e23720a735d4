"""The observers' compiled kernels give the bits of the pure-Python code they replaced.

SMO (eqs 25-39), NFDO (eqs 41-52), the wind-speed EKF and the nacelle anemometer: each is
compared bit for bit (float64 equality and equality of the int64 views, so -0.0 and NaN
payloads count) with a reference copy of its former pure-Python implementation, kept here
and only here, on (a) thousands of random in-range arguments and (b) 2,000-step closed-loop
trajectories of the paper's Region II and Region III cases, with and without the plant's
uncertainty. The kernels' ``py_func`` (the same source run by CPython) are checked against
the compiled kernels too.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from vswt_common import jit
from vswt_observers import integration, nfdo, smo, wind_estimator
from vswt_observers.nfdo import FrictionDisturbanceObserver
from vswt_observers.smo import SlidingModeObserver
from vswt_observers.wind_estimator import WindSpeedEstimator, load_wind_estimator_parameters
from vswt_plant import aero, anemometer
from vswt_plant.aero import MIN_RELATIVE_WIND, power_coefficient, thrust_coefficient
from vswt_plant.anemometer import NacelleAnemometer, load_anemometer_parameters
from vswt_plant.integrate import PlantSimulator
from vswt_plant.model import Uncertainty

from reference_plant import ref_power_coefficient_and_slope, ref_scalar_rhs

PERIOD = 0.01
STEPS = 2000
COMPARED = {'values': 0}



def assert_bits(new, old):
    """Assert that ``new`` and ``old`` are the same float64 numbers, bit for bit."""
    a = np.asarray(new, dtype=np.float64)
    b = np.asarray(old, dtype=np.float64)
    assert a.shape == b.shape
    assert np.array_equal(a, b, equal_nan=True)
    assert np.array_equal(a.reshape(-1).view(np.int64), b.reshape(-1).view(np.int64)), \
        (a, b)
    COMPARED['values'] += a.size


@pytest.fixture(scope='module', autouse=True)
def _report_counts():
    yield
    print(f'\n[test_kernels_observers] float64 values compared bit for bit: '
          f'{COMPARED["values"]}')


# =========================================================================================
# Reference copies of the former pure-Python implementations (only for these tests)
# =========================================================================================
def ref_switching_function(sigma1, kind='sign', boundary_layer=0.0):
    if kind == 'sign':
        return 1.0 if sigma1 > 0.0 else (-1.0 if sigma1 < 0.0 else 0.0)
    if kind == 'saturation':
        z = sigma1 / boundary_layer
        return 1.0 if z > 1.0 else (-1.0 if z < -1.0 else z)
    raise ValueError(kind)


class RefSMO:
    """SlidingModeObserver.start/advance as they were."""

    def __init__(self, model, x0, alpha, k, switching='sign', boundary_layer=0.01,
                 injection='held', substeps=4, wind_input='relative'):
        self.switching = switching
        self.boundary_layer = float(boundary_layer)
        self.injection = injection
        self.substeps = int(substeps)
        self.wind_input = wind_input
        self._rhs = ref_scalar_rhs(model)
        self._x = [float(v) for v in np.asarray(x0, dtype=float)]
        self._alpha = [float(v) for v in np.broadcast_to(np.asarray(alpha, float), (8,))]
        self._k = [float(v) for v in np.broadcast_to(np.asarray(k, float), (8,))]
        self._y = math.nan
        self.time = 0.0
        self.innovation = math.nan

    def start(self, y0, t0=0.0):
        self._y = float(y0)
        self.time = float(t0)
        self.innovation = self._y - self._x[0]
        return np.array(self._x)

    def advance(self, u, wind_speed, y_next, period, disturbance=None):
        period = float(period)
        rhs = self._rhs
        u0, u1 = float(u[0]), float(u[1])
        v = float(wind_speed)
        free = self.wind_input == 'free'
        y0, y1 = self._y, float(y_next)
        alpha, k = self._alpha, self._k
        kind, phi = self.switching, self.boundary_layer
        dist = None if disturbance is None else [float(d) for d in disturbance]
        held = self.injection == 'held'
        if held:
            sigma = y0 - self._x[0]
            s = ref_switching_function(sigma, kind, phi)
            inj = [a * sigma + kk * s for a, kk in zip(alpha, k, strict=False)]
            if dist is not None:
                inj = [a + b for a, b in zip(inj, dist, strict=False)]

        def f(tau, x):
            d = rhs(tau, x, u0, u1, v + x[4] if free else v)
            if held:
                return [a + b for a, b in zip(d, inj, strict=False)]
            sigma_t = y0 + (y1 - y0) * (tau / period) - x[0]
            s_t = ref_switching_function(sigma_t, kind, phi)
            out = [a + al * sigma_t + kk * s_t for a, al, kk in zip(d, alpha, k, strict=False)]
            if dist is not None:
                out = [a + b for a, b in zip(out, dist, strict=False)]
            return out

        n = self.substeps
        h = period / n
        hh, h6 = 0.5 * h, h / 6.0
        x = self._x
        for i in range(n):
            tau = i * h
            k1 = f(tau, x)
            k2 = f(tau + hh, [a + hh * b for a, b in zip(x, k1, strict=False)])
            k3 = f(tau + hh, [a + hh * b for a, b in zip(x, k2, strict=False)])
            k4 = f(tau + h, [a + h * b for a, b in zip(x, k3, strict=False)])
            x = [a + h6 * (b1 + 2.0 * (b2 + b3) + b4)
                 for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=False)]
        self._x = x
        self._y = y1
        self.time += period
        self.innovation = y1 - x[0]
        return np.array(x)


class RefNFDO:
    """FrictionDisturbanceObserver.start/advance/estimate as they were."""

    def __init__(self, model, gamma_gain=2.0, gamma_offset=0.5, initial_estimate=None,
                 substeps=4, wind_input='relative'):
        self.gamma_gain = float(gamma_gain)
        self.gamma_offset = float(gamma_offset)
        self.initial_estimate = (np.zeros(8) if initial_estimate is None
                                 else np.asarray(initial_estimate, dtype=float))
        self.substeps = int(substeps)
        self.wind_input = wind_input
        self._rhs = ref_scalar_rhs(model)
        self._X = None
        self._x = None

    def gamma(self, x):
        return self.gamma_gain * np.asarray(x, dtype=float) + self.gamma_offset

    @property
    def estimate(self):
        c, b = self.gamma_gain, self.gamma_offset
        return np.array([X + c * x + b for X, x in zip(self._X, self._x, strict=False)])

    def start(self, x0):
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        self._x = [float(v) for v in x0]
        self._X = [float(v) for v in self.initial_estimate - self.gamma(x0)]
        return self.estimate

    def advance(self, x_next, u, wind_speed, period):
        period = float(period)
        x1 = [float(v) for v in np.asarray(x_next, dtype=float).reshape(-1)]
        x0 = self._x
        dx = [b - a for a, b in zip(x0, x1, strict=False)]
        rhs = self._rhs
        u0, u1 = float(u[0]), float(u[1])
        v = float(wind_speed)
        free = self.wind_input == 'free'
        c, b = self.gamma_gain, self.gamma_offset

        def f(tau, X):
            r = tau / period
            x = [a + r * d for a, d in zip(x0, dx, strict=False)]
            fx = rhs(tau, x, u0, u1, v + x[4] if free else v)
            return [-c * (Xi + c * xi + b + fi) for Xi, xi, fi in zip(X, x, fx, strict=False)]

        n = self.substeps
        h = period / n
        hh, h6 = 0.5 * h, h / 6.0
        X = self._X
        for i in range(n):
            tau = i * h
            k1 = f(tau, X)
            k2 = f(tau + hh, [a + hh * q for a, q in zip(X, k1, strict=False)])
            k3 = f(tau + hh, [a + hh * q for a, q in zip(X, k2, strict=False)])
            k4 = f(tau + h, [a + h * q for a, q in zip(X, k3, strict=False)])
            X = [a + h6 * (q1 + 2.0 * (q2 + q3) + q4)
                 for a, q1, q2, q3, q4 in zip(X, k1, k2, k3, k4, strict=False)]
        self._X = X
        self._x = x1
        return self.estimate


class RefEstimator:
    """WindSpeedEstimator as it was (numpy 3x3 algebra)."""

    def __init__(self, estimator, turbine, period):
        self.params = estimator
        self.turbine = p = turbine
        self.period = T = float(period)
        self.inertia = p.rotor_inertia + p.gear_ratio ** 2 * p.generator_inertia
        self.length_scale = estimator.turbulence_length_scale_radii * p.rotor_radius
        self._c = 0.5 * p.air_density * math.pi * p.rotor_radius ** 2
        self._min_speed = max(0.25 * p.min_generator_speed / p.gear_ratio,
                              p.min_rotor_speed_for_aero)
        from scipy.linalg import expm
        wn, zeta = p.pitch_natural_frequency, p.pitch_damping_ratio
        a = np.array([[0.0, 1.0, 0.0], [-wn * wn, -2.0 * zeta * wn, wn * wn], [0.0, 0.0, 0.0]])
        phi = expm(a * T)
        self._pitch_phi = phi[:2, :2]
        self._pitch_gamma = phi[:2, 2]
        self._torque_decay = math.exp(-T / p.generator_time_constant)
        self._pitch = np.zeros(2)
        self._torque_state = 0.0
        self.pitch_deg = 0.0
        self.torque = 0.0
        self.state = np.array([0.0, 0.0, estimator.initial_wind_speed])
        self.covariance = np.diag(estimator.initial_variances)
        self._started = False

    def aerodynamic_torque(self, rotor_speed, wind_speed, pitch_deg):
        w = max(float(rotor_speed), self._min_speed)
        v = max(float(wind_speed), self.params.min_wind_speed)
        lam = w * self.turbine.rotor_radius / v
        cp, slope = ref_power_coefficient_and_slope(lam, pitch_deg)
        c, r = self._c, self.turbine.rotor_radius
        torque = c * v ** 3 * cp / w
        d_omega = c * v * v * (slope * r * w - cp * v) / (w * w)
        d_wind = c * (3.0 * v * v * cp / w - v * r * slope)
        return torque, d_omega, d_wind

    def _actuators(self, pitch_ref_deg, torque_ref):
        p = self.turbine
        pitch_ref = min(max(float(pitch_ref_deg), p.min_pitch_deg), p.max_pitch_deg)
        tmax = p.max_generator_torque
        torque_ref = min(max(float(torque_ref), -tmax), tmax)
        if not self.params.actuator_model:
            return pitch_ref, torque_ref
        start_pitch, start_torque = self._pitch[0], self._torque_state
        self._pitch = self._pitch_phi @ self._pitch + self._pitch_gamma * pitch_ref
        self._torque_state = torque_ref + (start_torque - torque_ref) * self._torque_decay
        return (0.5 * (start_pitch + float(self._pitch[0])),
                0.5 * (start_torque + self._torque_state))

    def step(self, rotor_speed, pitch_ref_deg=None, generator_torque_ref=None):
        y = float(rotor_speed)
        est = self.params
        x = self.state
        P = self.covariance
        if not self._started:
            self._started = True
            x[0] = y
        else:
            pitch, torque = self._actuators(pitch_ref_deg, generator_torque_ref)
            self.pitch_deg, self.torque = pitch, torque
            T = self.period
            omega, v_t, v_m = float(x[0]), float(x[1]), float(x[2])
            v_m_model = max(v_m, est.min_wind_speed)
            tr, d_omega, d_wind = self.aerodynamic_torque(omega, v_t + v_m, pitch)
            decay_rate = math.pi * v_m_model / (2.0 * self.length_scale)
            J = self.inertia
            F = np.array([[d_omega / J, d_wind / J, d_wind / J],
                          [0.0, -decay_rate, -math.pi * v_t / (2.0 * self.length_scale)],
                          [0.0, 0.0, 0.0]])
            Q = np.diag([est.rotor_speed_process_noise,
                         math.pi * v_m_model ** 3 * est.turbulence_intensity ** 2
                         / self.length_scale,
                         est.mean_wind_process_noise])
            x = x + T * np.array([(tr - self.turbine.gear_ratio * torque) / J,
                                  -decay_rate * v_t, 0.0])
            phi = np.eye(3) + T * F
            P = phi @ P @ phi.T + T * Q
        s = P[0, 0] + est.measurement_noise
        gain = P[:, 0] / s
        x = x + gain * (y - x[0])
        P = P - np.outer(gain, P[0, :])
        P = 0.5 * (P + P.T)
        if not np.all(np.isfinite(x)):
            raise ValueError(f'wind estimator state is no longer finite: {x.tolist()}')
        self.state = x
        self.covariance = P
        return float(self.state[1] + self.state[2])


_BETZ_POWER = 16.0 / 27.0


def ref_induction_from_power(power_coefficient_value):
    cp = float(power_coefficient_value)
    if not cp > 0.0:
        return 0.0
    if cp >= _BETZ_POWER:
        return 1.0 / 3.0
    lo, hi = 0.0, 1.0 / 3.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if 4.0 * mid * (1.0 - mid) ** 2 < cp:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def ref_induction_from_thrust(thrust_coefficient_value):
    ct = float(thrust_coefficient_value)
    if not ct > 0.0:
        return 0.0
    if ct >= 1.0:
        return 0.5
    return 0.5 * (1.0 - math.sqrt(1.0 - ct))


class RefAnemometer:
    """NacelleAnemometer as it was (aero's numpy C_p)."""

    def __init__(self, params, turbine, period):
        self.params = params
        self.turbine = turbine
        self.period = float(period)
        self.every = int(round(1.0 / (params.sample_rate * self.period)))
        self.wake_factor = anemometer.wake_factor(params.distance_downstream,
                                                  turbine.rotor_radius)
        self._rng = np.random.default_rng(params.seed)
        self.lagged = None
        self.reading = 0.0
        self._steps = 0

    def induction(self, relative_wind, rotor_speed, pitch_deg):
        v = float(relative_wind)
        if not v > MIN_RELATIVE_WIND:
            return 0.0
        lam = float(rotor_speed) * self.turbine.rotor_radius / v
        if self.params.induction_from == 'power_coefficient':
            return ref_induction_from_power(power_coefficient(lam, pitch_deg))
        if not lam > 0.0:
            return 0.0
        return ref_induction_from_thrust(thrust_coefficient(lam, pitch_deg))

    def waked_wind(self, relative_wind, rotor_speed, pitch_deg):
        v = float(relative_wind)
        a = self.induction(v, rotor_speed, pitch_deg)
        return max(v * (1.0 - self.wake_factor * a), 0.0)

    def time_constant(self, speed):
        return self.params.distance_constant / max(float(speed), self.params.min_speed)

    def step(self, relative_wind, rotor_speed, pitch_deg):
        u = self.waked_wind(relative_wind, rotor_speed, pitch_deg)
        if self.lagged is None:
            self.lagged = u
        if self._steps % self.every == 0:
            noise = (float(self._rng.normal(0.0, self.params.noise_std))
                     if self.params.noise_std > 0.0 else 0.0)
            self.reading = max(self.lagged + noise, 0.0)
        decay = math.exp(-self.period / self.time_constant(u))
        self.lagged = u + (self.lagged - u) * decay
        self._steps += 1
        return self.reading


# =========================================================================================
# Random in-range arguments
# =========================================================================================
N_RANDOM = 4000


def random_states(rng, n):
    """States of eq. (22) over and beyond the operating range (pitch in deg)."""
    x = np.empty((n, 8))
    x[:, 0] = rng.uniform(-0.2, 4.0, n)
    x[:, 1] = rng.uniform(-20.0, 400.0, n)
    x[:, 2] = rng.uniform(-0.05, 0.05, n)
    x[:, 3] = rng.uniform(-1.0, 1.0, n)
    x[:, 4] = rng.uniform(-2.0, 2.0, n)
    x[:, 5] = rng.uniform(-5.0, 35.0, n)
    x[:, 6] = rng.uniform(-20.0, 20.0, n)
    x[:, 7] = rng.uniform(-5e4, 8e4, n)
    x[::50, 0] = 0.0                      # below the rotor-speed guard
    x[1::50, 0] = 0.005
    return x


def random_inputs(rng, n):
    u = np.column_stack([rng.uniform(-5.0, 35.0, n), rng.uniform(-5e4, 8e4, n)])
    v = rng.uniform(-1.0, 30.0, n)
    v[::40] = 0.0005                      # relative wind below MIN_RELATIVE_WIND
    return u, v


@pytest.mark.parametrize('wind_input', ['relative', 'free'])
def test_nominal_rhs_is_the_models_scalar_rhs(model, wind_input):
    rng = np.random.default_rng(2)
    x, (u, v) = random_states(rng, N_RANDOM), random_inputs(rng, N_RANDOM)
    old_rhs = ref_scalar_rhs(model)
    c = integration.nominal_constants(model)
    out = np.empty(8)
    new, old, py = [], [], []
    for i in range(N_RANDOM):
        ve = v[i] + x[i, 4] if wind_input == 'free' else v[i]
        integration.nominal_rhs(c, x[i], u[i, 0], u[i, 1], ve, out)
        new.append(out.copy())
        old.append(old_rhs(0.0, [float(a) for a in x[i]], float(u[i, 0]), float(u[i, 1]),
                           float(ve)))
        if i < 500:
            integration.nominal_rhs.py_func(c, x[i], u[i, 0], u[i, 1], ve, out)
            py.append(out.copy())
    assert_bits(new, old)
    assert_bits(py, old[:500])


def test_rk4_pieces_and_fma_match_python():
    rng = np.random.default_rng(3)
    a, b, c = rng.normal(size=(3, N_RANDOM)) * rng.choice([1e-3, 1.0, 1e5], (3, N_RANDOM))
    exact = [integration.fma(x, y, z) for x, y, z in zip(a, b, c, strict=False)]
    compiled = [_fma_kernel(x, y, z) for x, y, z in zip(a, b, c, strict=False)]
    assert_bits(compiled, exact)
    zeros = [(1.0, -0.0, 0.0), (-0.0, 1.0, -0.0), (1.0, 0.0, -0.0), (2.0, 3.0, -6.0)]
    assert_bits([_fma_kernel(*z) for z in zeros], [integration.fma(*z) for z in zeros])
    for period, n in ((0.01, 4), (0.01, 3), (0.02, 7), (1e-3, 1)):
        h = period / n
        assert_bits(integration.rk4_sizes(period, n), (h, 0.5 * h, h / 6.0))
        assert_bits(integration.rk4_sizes.py_func(period, n), (h, 0.5 * h, h / 6.0))
    x, k1, k2, k3, k4 = rng.normal(size=(5, 8))
    out = np.empty(8)
    integration.rk4_stage(x, k1, 0.00125, out)
    assert_bits(out, [p + 0.00125 * q for p, q in zip(x, k1, strict=False)])
    y = x.copy()
    integration.rk4_update(y, k1, k2, k3, k4, 0.0025 / 6.0)
    h6 = 0.0025 / 6.0
    assert_bits(y, [p + h6 * (q1 + 2.0 * (q2 + q3) + q4)
                    for p, q1, q2, q3, q4 in zip(x, k1, k2, k3, k4, strict=False)])


@jit.kernel
def _fma_kernel(a, b, c):
    return integration.fma(a, b, c)


def test_switching_term_is_the_switching_function():
    rng = np.random.default_rng(4)
    sigma = np.concatenate([rng.normal(0.0, 0.05, N_RANDOM), [0.0, -0.0, 0.01, -0.01]])
    for kind, phi in (('sign', 0.0), ('saturation', 0.01), ('saturation', 0.2)):
        old = [ref_switching_function(float(s), kind, phi) for s in sigma]
        assert_bits([smo.switching_function(s, kind, phi) for s in sigma], old)
        code = smo.SWITCHING_FUNCTIONS.index(kind)
        assert_bits([smo.switching_term.py_func(float(s), code, phi) for s in sigma], old)


SMO_OPTIONS = [
    dict(),
    dict(switching='saturation', boundary_layer=0.01),
    dict(injection='interpolated'),
    dict(injection='interpolated', switching='saturation', boundary_layer=0.05),
    dict(wind_input='free'),
    dict(injection='interpolated', wind_input='free', substeps=3),
    dict(substeps=1),
]


@pytest.mark.parametrize('disturbance', [False, True])
@pytest.mark.parametrize('options', SMO_OPTIONS, ids=lambda o: ','.join(
    f'{k}={v}' for k, v in o.items()) or 'default')
def test_smo_period_from_random_states(model, options, disturbance):
    rng = np.random.default_rng(5)
    n = 400
    x, (u, v) = random_states(rng, n), random_inputs(rng, n)
    y0 = x[:, 0] + rng.normal(0.0, 0.02, n)
    y1 = y0 + rng.normal(0.0, 0.01, n)
    alpha, k = rng.uniform(0.0, 0.5, 8), rng.uniform(0.0, 0.5, 8)
    dist = rng.normal(0.0, 0.1, (n, 8))
    for i in range(n):
        new = SlidingModeObserver(model, x[i], alpha, k, **options)
        old = RefSMO(model, x[i], alpha, k, **options)
        new.start(y0[i])
        old.start(y0[i])
        d = dist[i] if disturbance else None
        assert_bits(new.advance(u[i], v[i], y1[i], PERIOD, d),
                    old.advance(u[i], v[i], y1[i], PERIOD, d))
        assert_bits(new.innovation, old.innovation)


@pytest.mark.parametrize('wind_input', ['relative', 'free'])
def test_smo_dynamics_from_random_states(model, wind_input):
    rng = np.random.default_rng(11)
    n = 1000
    x, (u, v) = random_states(rng, n), random_inputs(rng, n)
    y = x[:, 0] + rng.normal(0.0, 0.02, n)
    dist = rng.normal(0.0, 0.1, (n, 8))
    alpha, k = rng.uniform(0.0, 0.5, 8), rng.uniform(0.0, 0.5, 8)
    obs = SlidingModeObserver(model, x[0], alpha, k, switching='saturation',
                              boundary_layer=0.01, wind_input=wind_input)
    rhs = ref_scalar_rhs(model)
    for i in range(n):
        xh = [float(a) for a in x[i]]
        ve = float(v[i]) + (xh[4] if wind_input == 'free' else 0.0)
        old = np.array(rhs(0.0, xh, float(u[i, 0]), float(u[i, 1]), ve))
        sigma = float(y[i]) - xh[0]
        old += alpha * sigma + k * ref_switching_function(sigma, 'saturation', 0.01)
        d = dist[i] if i % 2 else None
        if d is not None:
            old += d
        assert_bits(obs.dynamics(0.0, x[i], u[i], v[i], y[i], d), old)


def test_smo_kernel_py_func_is_the_kernel(model):
    rng = np.random.default_rng(6)
    for options in SMO_OPTIONS:
        obs = SlidingModeObserver(model, random_states(rng, 1)[0], 0.1, 0.2, **options)
        obs._buf[smo._DIST, :8] = rng.normal(0.0, 0.1, 8)
        for _ in range(20):
            x0 = random_states(rng, 1)[0]
            args = (rng.uniform(0.0, 10.0), rng.uniform(0.0, 4e4), rng.uniform(3.0, 25.0),
                    x0[0] + 0.01, x0[0] - 0.01, PERIOD, True)
            obs._buf[smo._X, :8] = x0
            buf_a, buf_b = obs._buf.copy(), obs._buf.copy()
            ra = smo._smo_advance(buf_a, *args)
            rb = smo._smo_advance.py_func(buf_b, *args)
            assert_bits(buf_a, buf_b)
            assert_bits(ra, rb)


@pytest.mark.parametrize('options', [dict(), dict(wind_input='free'),
                                     dict(gamma_gain=0.7, gamma_offset=-1.5, substeps=3),
                                     dict(initial_estimate=[0.3] * 8, substeps=1)])
def test_nfdo_period_from_random_states(model, options):
    rng = np.random.default_rng(7)
    n = 500
    x0, x1 = random_states(rng, n), random_states(rng, n)
    x1 = x0 + 0.01 * (x1 - x0)
    u, v = random_inputs(rng, n)
    for i in range(n):
        new = FrictionDisturbanceObserver(model, **options)
        old = RefNFDO(model, **options)
        assert_bits(new.start(x0[i]), old.start(x0[i]))
        assert_bits(new.advance(x1[i], u[i], v[i], PERIOD),
                    old.advance(x1[i], u[i], v[i], PERIOD))
        assert_bits(new.estimate, old.estimate)
    # the kernel's py_func
    obs = FrictionDisturbanceObserver(model, **options)
    obs.start(x0[0])
    buf_a, buf_b = obs._buf.copy(), obs._buf.copy()
    for i in range(20):
        args = (x1[i], float(u[i, 0]), float(u[i, 1]), float(v[i]), PERIOD)
        assert nfdo._nfdo_advance(buf_a, *args)
        assert nfdo._nfdo_advance.py_func(buf_b, *args)
        assert_bits(buf_a, buf_b)


def estimator_settings():
    return load_wind_estimator_parameters()


@pytest.mark.parametrize('actuator_model', [True, False])
def test_estimator_step_from_random_states(params, actuator_model):
    rng = np.random.default_rng(8)
    settings = load_wind_estimator_parameters(overrides={'actuator_model': actuator_model})
    n = 1500
    for _i in range(n):
        new = WindSpeedEstimator(settings, params, PERIOD)
        old = RefEstimator(settings, params, PERIOD)
        y = rng.uniform(0.0, 3.0)
        assert_bits(new.step(y), old.step(y))
        # a random state, covariance and actuator state
        state = np.array([rng.uniform(-0.1, 3.0), rng.normal(0.0, 2.0),
                          rng.uniform(-1.0, 30.0)])
        a = rng.normal(size=(3, 3))
        cov = a @ a.T * rng.choice([1e-4, 1.0, 10.0])
        new.state, old.state = state.copy(), state.copy()
        new.covariance, old.covariance = cov.copy(), cov.copy()
        actuators = rng.uniform(-2.0, 30.0), rng.uniform(-3.0, 3.0), rng.uniform(0.0, 5e4)
        new._actuator_state[:3] = actuators
        old._pitch = np.array(actuators[:2])
        old._torque_state = actuators[2]
        for _ in range(3):
            y = state[0] + rng.normal(0.0, 0.05)
            pr, tq = rng.uniform(-5.0, 40.0), rng.uniform(-8e4, 8e4)
            assert_bits(new.step(y, pr, tq), old.step(y, pr, tq))
            assert_bits(new.state, old.state)
            assert_bits(new.covariance, old.covariance)
            assert_bits([new.pitch_deg, new.torque], [old.pitch_deg, old.torque])


def test_estimator_pieces_and_py_funcs(params):
    rng = np.random.default_rng(9)
    lam, pitch = rng.uniform(-1.0, 25.0, N_RANDOM), rng.uniform(-5.0, 35.0, N_RANDOM)
    old = [ref_power_coefficient_and_slope(a, b) for a, b in zip(lam, pitch, strict=False)]
    assert_bits([wind_estimator.power_coefficient_and_slope(a, b)
                 for a, b in zip(lam, pitch, strict=False)], old)
    assert_bits([aero.power_coefficient_and_slope_scalar.py_func(a, b)
                 for a, b in zip(lam[:500], pitch[:500], strict=False)], old[:500])
    settings = estimator_settings()
    new, ref = WindSpeedEstimator(settings, params, PERIOD), RefEstimator(settings, params,
                                                                           PERIOD)
    w, v = rng.uniform(-0.5, 3.5, N_RANDOM), rng.uniform(-2.0, 35.0, N_RANDOM)
    assert_bits([new.aerodynamic_torque(a, b, c) for a, b, c in zip(w, v, pitch, strict=False)],
                [ref.aerodynamic_torque(a, b, c) for a, b, c in zip(w, v, pitch, strict=False)])
    # 3x3 products: numpy's matmul (OpenBLAS) and the kernel's fma emulation
    out = np.empty((3, 3))
    for i in range(N_RANDOM // 4):
        a, b = rng.normal(size=(2, 3, 3)) * rng.choice([1e-6, 1.0, 1e3], (2, 1, 1))
        a[2] = 0.0, 0.0, 1.0                 # Phi's last row, as in the filter
        if i % 3 == 0:
            a[1, 0] = -0.0
        wind_estimator._gemm3(a, b, False, out)
        assert_bits(out, a @ b)
        wind_estimator._gemm3(b, a, True, out)
        assert_bits(out, b @ a.T)
        if i < 100:
            wind_estimator._gemm3.py_func(b, a, True, out)
            assert_bits(out, b @ a.T)
    # the whole step's py_func
    est = WindSpeedEstimator(settings, params, PERIOD)
    est.step(1.0)
    buf_a, buf_b = est._buf.copy(), est._buf.copy()
    for _ in range(50):
        args = (1.0 + rng.normal(0.0, 0.05), rng.uniform(0.0, 20.0), rng.uniform(0.0, 5e4),
                True)
        assert wind_estimator._ekf_step(buf_a, *args)
        assert wind_estimator._ekf_step.py_func(buf_b, *args)
        assert_bits(buf_a, buf_b)


def test_anemometer_pieces_from_random_arguments(params):
    rng = np.random.default_rng(10)
    cp = np.concatenate([rng.uniform(-0.1, 0.7, N_RANDOM), [0.0, _BETZ_POWER, 0.5]])
    ct = np.concatenate([rng.uniform(-0.1, 1.2, N_RANDOM), [0.0, 1.0, 8.0 / 9.0]])
    assert_bits([anemometer.induction_from_power(c) for c in cp],
                [ref_induction_from_power(c) for c in cp])
    assert_bits([anemometer.induction_from_thrust(c) for c in ct],
                [ref_induction_from_thrust(c) for c in ct])
    assert_bits([anemometer._induction_from_power.py_func(c, 2.0) for c in cp[:300]],
                [ref_induction_from_power(c) for c in cp[:300]])
    v = np.concatenate([rng.uniform(-1.0, 30.0, N_RANDOM), [0.0, MIN_RELATIVE_WIND]])
    w = np.concatenate([rng.uniform(-0.3, 3.5, N_RANDOM), [1.0, 1.0]])
    pitch = np.concatenate([rng.uniform(-2.0, 30.0, N_RANDOM), [0.0, 0.0]])
    w[::30] = 0.0
    for source in anemometer.INDUCTION_SOURCES:
        settings = load_anemometer_parameters(overrides={'induction_from': source})
        new = NacelleAnemometer(settings, params, PERIOD)
        old = RefAnemometer(settings, params, PERIOD)
        assert_bits([new.induction(*a) for a in zip(v, w, pitch, strict=False)],
                    [old.induction(*a) for a in zip(v, w, pitch, strict=False)])
        assert_bits([new.waked_wind(*a) for a in zip(v, w, pitch, strict=False)],
                    [old.waked_wind(*a) for a in zip(v, w, pitch, strict=False)])
        assert_bits([anemometer._waked_wind.py_func(new._params, *a)
                     for a in zip(v[:300], w[:300], pitch[:300], strict=False)],
                    [old.waked_wind(*a) for a in zip(v[:300], w[:300], pitch[:300], strict=False)])
        assert_bits([new.time_constant(a) for a in v], [old.time_constant(a) for a in v])


# =========================================================================================
# Closed-loop trajectories: Region II and III, with and without uncertainty
# =========================================================================================
CASES = {          # region: (wind mean, amplitude) of config/scenarios/region{2,3}.yaml
    2: (7.0, 4.0),
    3: (18.0, 7.0),
}


def trajectory(params, model, region, uncertain):
    """Run plant + (reference) SMO + NFDO + QSMC; record every observer's inputs."""
    from vswt_controller.qsmc import make_controller
    mean, amplitude = CASES[region]
    x0 = [1.26, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    plant = PlantSimulator(model, x0, uncertainty=Uncertainty() if uncertain else None)
    obs = RefSMO(model, [1.2, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], 0.1, 0.1)
    dob = RefNFDO(model)
    law = make_controller(params, 'qsmc', region, None, PERIOD)
    rec = {'y': np.empty(STEPS), 'x': np.empty((STEPS, 8)), 'v': np.empty(STEPS),
           'u': np.empty((STEPS, 2))}
    u = np.zeros(2)
    v_prev = mean
    xhat = d = None
    for k in range(STEPS):
        t = k * PERIOD
        x = plant.state
        y = float(x[0])
        v = mean + amplitude * math.sin(0.1 * t)
        if k == 0:
            xhat = obs.start(y)
            d = dob.start(xhat)
        else:
            xhat = obs.advance(u, v_prev, y, PERIOD)
            d = dob.advance(xhat, u, v_prev, PERIOD)
        u = np.asarray(law.step(t, y, xhat, v, d), dtype=float)
        rec['y'][k], rec['x'][k], rec['v'][k], rec['u'][k] = y, x, v, u
        plant.advance(u, v, PERIOD)
        v_prev = v
    return rec


@pytest.fixture(scope='module')
def trajectories(params, model):
    return {(region, uncertain): trajectory(params, model, region, uncertain)
            for region in CASES for uncertain in (False, True)}


CASE_IDS = [(r, u) for r in CASES for u in (False, True)]


@pytest.mark.parametrize('case', CASE_IDS, ids=lambda c: f'region{c[0]}-unc{int(c[1])}')
@pytest.mark.parametrize('options', [dict(), dict(injection='interpolated',
                                                  switching='saturation',
                                                  boundary_layer=0.02, wind_input='free')],
                         ids=['default', 'interp-sat-free'])
def test_observers_along_a_trajectory(model, trajectories, case, options):
    rec = trajectories[case]
    feedback = bool(options)          # the NFDO estimate fed back into the SMO (option)
    x0 = [1.2, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    new_s, old_s = SlidingModeObserver(model, x0, 0.1, 0.1, **options), RefSMO(
        model, x0, 0.1, 0.1, **options)
    wind = options.get('wind_input', 'relative')
    new_d, old_d = FrictionDisturbanceObserver(model, wind_input=wind), RefNFDO(
        model, wind_input=wind)
    y, v, u = rec['y'], rec['v'], rec['u']
    xn, xo = new_s.start(y[0]), old_s.start(y[0])
    assert_bits(xn, xo)
    dn, do = new_d.start(xn), old_d.start(xo)
    assert_bits(dn, do)
    for k in range(1, STEPS):
        xn = new_s.advance(u[k - 1], v[k - 1], y[k], PERIOD, dn if feedback else None)
        xo = old_s.advance(u[k - 1], v[k - 1], y[k], PERIOD, do if feedback else None)
        assert_bits(xn, xo)
        assert_bits(new_s.innovation, old_s.innovation)
        dn = new_d.advance(xn, u[k - 1], v[k - 1], PERIOD)
        do = old_d.advance(xo, u[k - 1], v[k - 1], PERIOD)
        assert_bits(dn, do)
    assert_bits(new_d.internal_state, old_d._X)
    assert np.all(np.isfinite(xn)) and abs(xn[0] - y[-1]) < 0.05   # the observer tracks


@pytest.mark.parametrize('case', CASE_IDS, ids=lambda c: f'region{c[0]}-unc{int(c[1])}')
def test_estimator_and_anemometer_along_a_trajectory(params, trajectories, case):
    rec = trajectories[case]
    settings = estimator_settings()
    new_e, old_e = WindSpeedEstimator(settings, params, PERIOD), RefEstimator(
        settings, params, PERIOD)
    sensors = []
    for source in anemometer.INDUCTION_SOURCES:
        s = load_anemometer_parameters(overrides={'induction_from': source})
        sensors.append((NacelleAnemometer(s, params, PERIOD), RefAnemometer(s, params, PERIOD)))
    x, y, v, u = rec['x'], rec['y'], rec['v'], rec['u']
    for k in range(STEPS):
        if k == 0:
            assert_bits(new_e.step(y[k]), old_e.step(y[k]))
        else:
            assert_bits(new_e.step(y[k], *u[k - 1]), old_e.step(y[k], *u[k - 1]))
        assert_bits(new_e.state, old_e.state)
        assert_bits(new_e.covariance, old_e.covariance)
        assert_bits([new_e.pitch_deg, new_e.torque], [old_e.pitch_deg, old_e.torque])
        v_rel = v[k] - x[k, 4]
        for new_a, old_a in sensors:
            assert_bits(new_a.step(v_rel, x[k, 0], x[k, 5]), old_a.step(v_rel, x[k, 0],
                                                                        x[k, 5]))
            assert_bits(new_a.lagged, old_a.lagged)


def test_pure_python_mode_gives_the_same_bits(tmp_path):
    """``VSWT_JIT=0`` runs the kernels' Python source: same numbers as compiled."""
    script = tmp_path / 'run.py'
    script.write_text('''
import numpy as np
from vswt_common.turbine import load_turbine_parameters
from vswt_plant.model import TurbineModel
from vswt_observers.smo import SlidingModeObserver
from vswt_observers.nfdo import FrictionDisturbanceObserver
from vswt_observers.wind_estimator import WindSpeedEstimator, load_wind_estimator_parameters
from vswt_plant.anemometer import NacelleAnemometer, load_anemometer_parameters
p = load_turbine_parameters(); m = TurbineModel(p)
s = SlidingModeObserver(m, [1.2, 0.05, 0, 0, 0, 0, 0, 0], 0.1, 0.1)
d = FrictionDisturbanceObserver(m)
e = WindSpeedEstimator(load_wind_estimator_parameters(), p, 0.01)
a = NacelleAnemometer(load_anemometer_parameters(), p, 0.01)
out = [s.start(1.26), d.start(s.state), [e.step(1.26), a.step(7.0, 1.26, 0.0)]]
for k in range(30):
    y = 1.26 + 0.001 * k
    xh = s.advance([0.5, 3e4], 7.0, y, 0.01)
    out += [xh, d.advance(xh, [0.5, 3e4], 7.0, 0.01),
            [e.step(y, 0.5, 3e4), a.step(7.0 + 0.01 * k, y, 0.5)]]
np.save(__import__('sys').argv[1], np.concatenate([np.ravel(o) for o in out]))
''')
    results = []
    for flag in ('1', '0'):
        path = tmp_path / f'jit{flag}.npy'
        env = dict(os.environ, VSWT_JIT=flag)
        subprocess.run([sys.executable, str(script), str(path)], check=True, env=env)
        results.append(np.load(path))
    assert_bits(results[0], results[1])

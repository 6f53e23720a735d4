"""Tests of the aerodynamics, eqs (1)-(6)."""

import math

import numpy as np
import pytest
from scipy import optimize

from vswt_plant.aero import (
    aerodynamic_power,
    aerodynamic_torque,
    optimal_power_coefficient,
    power_coefficient,
    relative_wind_speed,
    thrust_coefficient,
    thrust_force,
    tip_speed_ratio,
)

RHO, R = 1.225, 63.0


def numeric_optimum(pitch_deg):
    res = optimize.minimize_scalar(lambda lam: -power_coefficient(lam, pitch_deg),
                                   bounds=(2.0, 16.0), method='bounded',
                                   options={'xatol': 1e-10})
    return res.x, -res.fun


def test_cp_max_at_zero_pitch_analytic():
    # theta = 0: Cp = 0.5334 sin(pi (lam + 0.1) / 18.6) + 0.00368 (lam - 3);
    # dCp/dlam = 0 -> cos(phi) = -0.00368 * 18.6 / (0.5334 pi)
    phi = math.acos(-0.00368 * 18.6 / (0.5334 * math.pi))
    lam = 18.6 * phi / math.pi - 0.1
    cp = 0.5334 * math.sin(phi) + 0.00368 * (lam - 3.0)
    assert optimal_power_coefficient(0.0) == pytest.approx((lam, cp), rel=1e-12)
    assert lam == pytest.approx(9.4419, abs=1e-4)
    assert cp == pytest.approx(0.55666, abs=1e-5)


@pytest.mark.parametrize('pitch_deg', [0.0, 1.0, 2.0, 5.0, 10.0, 20.0])
def test_cp_max_numeric_matches_analytic(pitch_deg):
    lam_num, cp_num = numeric_optimum(pitch_deg)
    lam_ana, cp_ana = optimal_power_coefficient(pitch_deg)
    assert lam_num == pytest.approx(lam_ana, abs=1e-6)
    assert cp_num == pytest.approx(cp_ana, abs=1e-12)


def test_cp_max_at_two_degrees_is_exact():
    # theta = 2 removes the linear term: the maximum is a pure sine peak
    assert optimal_power_coefficient(2.0) == pytest.approx((8.9, 0.5), abs=1e-12)


def test_paper_operating_point_is_near_but_not_at_the_maximum():
    # The paper reads lambda_opt = 9.5, Cp_max = 0.55 from its Fig. 5
    cp = power_coefficient(9.5, 0.0)
    assert cp == pytest.approx(0.55664, abs=1e-5)
    assert cp < optimal_power_coefficient(0.0)[1]
    assert abs(cp - 0.55) < 0.01


@pytest.mark.parametrize('lam, theta', [(7.0, 5.0), (4.0, 20.0), (12.0, 0.0), (0.0, 0.0)])
def test_cp_equation_3_by_hand(lam, theta):
    expected = ((0.5 - 0.0167 * (theta - 2)) * math.sin(math.pi * (lam + 0.1)
                                                       / (18 - 0.3 * (theta - 2)))
                - 0.00184 * (lam - 3) * (theta - 2))
    assert power_coefficient(lam, theta) == pytest.approx(expected, rel=1e-14)


def test_cp_is_negative_at_standstill():
    # The reason T_r = P_r / omega_r needs a guard: P_r(omega_r = 0) != 0
    assert power_coefficient(0.0, 0.0) == pytest.approx(-0.00203, abs=1e-5)


def test_pitching_reduces_cp_at_low_tip_speed_ratio():
    thetas = np.linspace(0.0, 25.0, 26)
    cp = power_coefficient(4.41, thetas)
    assert np.all(np.diff(cp) < 0.0)


def test_vectorised_broadcasting():
    w = np.linspace(0.2, 1.6, 5)[:, None]
    v = np.array([4.0, 8.0, 12.0])[None, :]
    theta = 3.0
    torque = aerodynamic_torque(w, v, theta, R, RHO)
    assert torque.shape == (5, 3)
    for i in range(5):
        for j in range(3):
            assert torque[i, j] == pytest.approx(
                aerodynamic_torque(float(w[i, 0]), float(v[0, j]), theta, R, RHO), rel=1e-14)


def test_tip_speed_ratio_and_relative_wind():
    assert tip_speed_ratio(1.26, 8.0, R) == pytest.approx(1.26 * 63 / 8)
    assert relative_wind_speed(8.0, 0.5) == pytest.approx(7.5)
    assert tip_speed_ratio(1.0, relative_wind_speed(8.0, 0.5), R) == pytest.approx(63 / 7.5)
    assert np.isinf(tip_speed_ratio(1.0, 0.0, R))


def test_power_equation_2():
    w, v, theta = 1.1, 9.0, 4.0
    lam = w * R / v
    expected = 0.5 * RHO * math.pi * R ** 2 * v ** 3 * power_coefficient(lam, theta)
    assert aerodynamic_power(w, v, theta, R, RHO) == pytest.approx(expected, rel=1e-14)


@pytest.mark.parametrize('w', [0.5, 1.26, 2.0])
def test_torque_is_power_over_speed_above_guard(w):
    v, theta = 8.0, 0.0
    assert aerodynamic_torque(w, v, theta, R, RHO, 0.01) == pytest.approx(
        aerodynamic_power(w, v, theta, R, RHO) / w, rel=1e-14)


@pytest.mark.parametrize('w', [0.0, 0.005, -0.3])
def test_torque_guard_below_min_speed(w):
    v, theta, guard = 8.0, 0.0, 0.01
    torque = aerodynamic_torque(w, v, theta, R, RHO, guard)
    assert np.isfinite(torque)
    assert torque == pytest.approx(aerodynamic_power(w, v, theta, R, RHO) / guard, rel=1e-14)


@pytest.mark.parametrize('w, v, theta', [(1.2, 8.0, 0.0), (1.26, 18.0, 21.0), (0.3, 4.0, 2.0)])
def test_thrust_equation_5_equals_torque_over_radius(w, v, theta):
    lam = w * R / v
    eq5 = 0.5 * RHO * math.pi * R ** 2 * v ** 2 * thrust_coefficient(lam, theta)
    force = thrust_force(w, v, theta, R, RHO)
    assert force == pytest.approx(eq5, rel=1e-12)
    assert force == pytest.approx(aerodynamic_torque(w, v, theta, R, RHO) / R, rel=1e-14)


def test_thrust_coefficient_equation_6():
    assert thrust_coefficient(9.5, 0.0) == pytest.approx(power_coefficient(9.5, 0.0) / 9.5)


@pytest.mark.parametrize('v', [0.0, -1.0])
def test_no_power_or_thrust_without_inflow(v):
    assert aerodynamic_power(1.0, v, 0.0, R, RHO) == 0.0
    assert aerodynamic_torque(1.0, v, 0.0, R, RHO) == 0.0
    assert thrust_force(1.0, v, 0.0, R, RHO) == 0.0


@pytest.mark.parametrize('v', [1e-2, 1e-3, 1e-4])
def test_power_vanishes_continuously_as_inflow_vanishes(v):
    # at theta = 0, |Cp| <= 0.5334 + 0.00368 |lam - 3|, so
    # |P_r| <= k (0.5334 v^3 + 0.00368 (w R v^2 + 3 v^3)) -> 0 as v -> 0+
    w, k = 1.0, 0.5 * RHO * math.pi * R ** 2
    bound = k * (0.5334 * v ** 3 + 0.00368 * (w * R * v ** 2 + 3 * v ** 3))
    assert abs(aerodynamic_power(w, v, 0.0, R, RHO)) <= bound
    assert bound < 0.2

"""Tests of the SWTC law eq. (84) and the rotor-speed references."""

import math

import numpy as np
import pytest
from scipy import optimize

from vswt_common.reference import optimal_rotor_speed, rated_rotor_speed
from vswt_controller.swtc import (
    SwtcController,
    SwtcParameters,
    optimal_gain,
    swtc_command,
    swtc_torque,
)
from vswt_plant.aero import aerodynamic_torque, power_coefficient
from vswt_plant.integrate import PlantSimulator


def test_optimal_gain(params):
    assert optimal_gain(params) == pytest.approx(
        0.5 * math.pi * 1.225 * 63 ** 5 * 0.55 / 9.5 ** 3, rel=1e-12)
    assert optimal_gain(params, SwtcParameters(optimal_gain=2.0)) == 2.0


@pytest.mark.parametrize('w', [0.5, 0.9, 1.26])
@pytest.mark.parametrize('eta, damping', [(1.0, 0.0), (0.95, 0.0), (1.0, 1e5), (0.9, 2e5)])
def test_law_generator_side(params, w, eta, damping):
    law = SwtcParameters(efficiency=eta, drivetrain_damping=damping)
    expected = (params.optimal_gain_k_opt * w ** 2 - damping * w) / eta / params.gear_ratio
    assert swtc_torque(w, params, law) == pytest.approx(expected, rel=1e-14)


def test_rated_speed_torque_is_within_limits(params):
    torque = swtc_torque(1.26, params)
    assert torque == pytest.approx(20050.26, abs=0.01)
    assert torque < params.rated_generator_torque < params.max_generator_torque


def test_literal_rotor_side_reading_saturates(params):
    law = SwtcParameters(torque_side='rotor')
    assert swtc_torque(1.0, params, law, saturate=False) == pytest.approx(
        params.optimal_gain_k_opt)
    for w in (0.3, 0.7, 1.26):
        assert swtc_torque(w, params, law) == params.max_generator_torque


@pytest.mark.parametrize('w, damping, expected', [(3.0, 0.0, 7.12656e4),
                                                   (-3.0, 0.0, 7.12656e4),  # K_opt w^2 is even
                                                   (0.5, 1e9, -7.12656e4)])
def test_saturation(params, w, damping, expected):
    law = SwtcParameters(drivetrain_damping=damping)
    assert swtc_torque(w, params, law) == expected
    assert abs(swtc_torque(w, params, law, saturate=False)) > params.max_generator_torque


def test_vectorised(params):
    w = np.array([0.5, 1.0, 1.26])
    np.testing.assert_allclose(swtc_torque(w, params), [swtc_torque(x, params) for x in w])


def test_command_holds_pitch_at_lower_limit(params):
    u = swtc_command(1.0, params)
    assert u[0] == params.min_pitch_deg == 0.0
    assert u[1] == pytest.approx(swtc_torque(1.0, params))
    np.testing.assert_array_equal(SwtcController(params)(0.0, np.array([1.0] + [0] * 7)), u)


@pytest.mark.parametrize('kwargs, fragment', [
    ({'efficiency': 0.0}, 'efficiency'),
    ({'efficiency': 1.2}, 'efficiency'),
    ({'drivetrain_damping': -1.0}, 'drivetrain_damping'),
    ({'torque_side': 'shaft'}, 'torque_side'),
    ({'optimal_gain': float('nan')}, 'optimal_gain'),
])
def test_bad_parameters(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        SwtcParameters(**kwargs)


def test_from_mapping():
    assert SwtcParameters.from_mapping({'efficiency': 0.9}).efficiency == 0.9
    with pytest.raises(ValueError, match='gain'):
        SwtcParameters.from_mapping({'gain': 1.0})


@pytest.mark.parametrize('wind', [5.0, 7.0, 8.0])
def test_swtc_holds_lambda_opt_in_steady_state(params, model, wind):
    """With K_opt built from C_p(lambda_opt) of eq. (3), the optimum is an equilibrium.

    The SWTC demand at omega_r,opt balances the rotor exactly.
    """
    cp_opt = power_coefficient(params.optimal_tip_speed_ratio, 0.0)
    consistent = params.replace(max_power_coefficient=float(cp_opt))
    x, u = model.steady_state(wind)                  # omega_r = lambda_opt v / R
    u_swtc = swtc_command(x[0], consistent)
    assert u_swtc[1] == pytest.approx(u[1], rel=1e-12)
    dx = model.derivatives(0.0, x, u_swtc, wind)
    assert np.all(np.abs(dx[:7]) < 1e-10) and abs(dx[7]) < 1e-6


def swtc_equilibrium_speed(params, wind):
    """omega_r at which N_g T_g,ref(omega_r) = T_r(omega_r, v), theta = 0."""
    def balance(w):
        tr = aerodynamic_torque(w, wind, 0.0, params.rotor_radius, params.air_density)
        return tr - params.gear_ratio * swtc_torque(w, params)
    return optimize.brentq(balance, 0.5 * 9.0 * wind / 63, 1.5 * 9.0 * wind / 63, xtol=1e-14)


def test_paper_gain_settles_near_lambda_opt(params):
    """With the paper's C_p,max = 0.55 the SWTC settles at lambda = 9.54 for every wind.

    C_p,max = 0.55 is below C_p(9.5) = 0.5566; the SWTC settles where C_p(lambda) / lambda^3 = 0.55
    / 9.5^3, i.e. lambda = 9.54.
    """
    target = 0.55 / 9.5 ** 3
    lam_star = optimize.brentq(lambda lam: power_coefficient(lam, 0.0) / lam ** 3 - target,
                               9.0, 10.5, xtol=1e-14)
    assert lam_star == pytest.approx(9.538, abs=1e-3)
    for wind in (5.0, 7.0, 9.0):
        w = swtc_equilibrium_speed(params, wind)
        assert w * params.rotor_radius / wind == pytest.approx(lam_star, rel=1e-9)


@pytest.mark.slow
def test_closed_loop_converges_to_swtc_equilibrium(params, model):
    wind = 7.0
    w_eq = swtc_equilibrium_speed(params, wind)
    x0, _ = model.steady_state(wind, rotor_speed=0.97 * w_eq)
    x0[7] = swtc_torque(x0[0], params)
    sim = PlantSimulator(model, x0)
    controller = SwtcController(params)
    for _ in range(30000):                           # 300 s
        sim.advance(controller(sim.time, sim.state), wind, 0.01)
    error0 = abs(x0[0] - w_eq)
    assert abs(sim.state[0] - w_eq) < 0.02 * error0


def test_optimal_rotor_speed_reference(params):
    assert optimal_rotor_speed(7.0, params) == pytest.approx(9.5 * 7.0 / 63.0)
    np.testing.assert_allclose(optimal_rotor_speed(np.array([3.0, 11.0]), params),
                               [9.5 * 3 / 63, 9.5 * 11 / 63])
    assert optimal_rotor_speed(7.0, params, tip_speed_ratio=9.44) == pytest.approx(
        9.44 * 7 / 63)
    # the paper's Region II reference exceeds the rated speed above 8.36 m/s
    assert optimal_rotor_speed(11.0, params) > rated_rotor_speed(params) == 1.26

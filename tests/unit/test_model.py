"""Tests of the eight-state turbine model, eqs (18) and (22)."""

import math

import numpy as np
import pytest

from vswt_plant.aero import aerodynamic_torque, power_coefficient, tip_speed_ratio
from vswt_plant.friction import FrictionParameters, friction_torque
from vswt_plant.model import (
    INPUT_NAMES,
    NSTATES,
    STATE_NAMES,
    STATE_UNITS,
    Uncertainty,
    saturate_command,
)


def random_states(n, seed=1):
    rng = np.random.default_rng(seed)
    lo = np.array([0.0, 0.0, -5e-3, -0.1, -0.5, 0.0, -5.0, 0.0])
    hi = np.array([2.0, 190.0, 5e-3, 0.1, 0.5, 25.0, 5.0, 7e4])
    return lo + (hi - lo) * rng.random((n, NSTATES))


# ---------------------------------------------------------------------------
# Structure and constants of eq. (22)
# ---------------------------------------------------------------------------
def test_state_and_input_names():
    assert STATE_NAMES == ('rotor_speed', 'generator_speed', 'shaft_twist',
                           'tower_displacement', 'tower_velocity', 'pitch_deg',
                           'pitch_rate_deg', 'generator_torque')
    assert len(STATE_UNITS) == NSTATES and STATE_UNITS[5] == 'deg'
    assert INPUT_NAMES == ('pitch_ref_deg', 'generator_torque_ref')


@pytest.mark.parametrize('name, formula', [
    ('A11', lambda p: -p.shaft_damping / p.rotor_inertia),
    ('A12', lambda p: p.shaft_damping / (p.rotor_inertia * p.gear_ratio)),
    ('A13', lambda p: -p.shaft_stiffness / p.rotor_inertia),
    ('A21', lambda p: p.shaft_damping / (p.generator_inertia * p.gear_ratio)),
    ('A22', lambda p: -p.shaft_damping / (p.generator_inertia * p.gear_ratio ** 2)),
    ('A23', lambda p: p.shaft_stiffness / (p.generator_inertia * p.gear_ratio)),
    ('A28', lambda p: -1.0 / p.generator_inertia),
    ('A32', lambda p: -1.0 / p.gear_ratio),
    ('A54', lambda p: -p.tower_stiffness / p.tower_mass),
    ('A55', lambda p: -p.tower_damping / p.tower_mass),
    ('A76', lambda p: -p.pitch_natural_frequency ** 2),
    ('A77', lambda p: -2.0 * p.pitch_damping_ratio * p.pitch_natural_frequency),
    ('A88', lambda p: -1.0 / p.generator_time_constant),
    ('g7', lambda p: p.pitch_natural_frequency ** 2),
    ('g8', lambda p: 1.0 / p.generator_time_constant),
])
def test_constants_of_eq_22(model, params, name, formula):
    assert getattr(model, name) == pytest.approx(formula(params), rel=1e-15)


def test_input_matrix(model):
    g = model.input_matrix
    expected = np.zeros((8, 2))
    expected[6, 0], expected[7, 1] = model.g7, model.g8
    np.testing.assert_array_equal(g, expected)


@pytest.mark.parametrize('x', random_states(5))
def test_f_is_linear_part_plus_aero_terms(model, params, x):
    v = 9.0
    tr = aerodynamic_torque(x[0], v - x[4], x[5], params.rotor_radius, params.air_density,
                            params.min_rotor_speed_for_aero)
    expected = model.state_matrix @ x
    expected[0] += tr / params.rotor_inertia                        # fbar_1
    expected[4] += tr / params.rotor_radius / params.tower_mass    # fbar_5 = F_t / M_t
    np.testing.assert_allclose(model.nominal_dynamics(x, v), expected, rtol=1e-12, atol=1e-12)


def test_equation_18_written_out(model, params):
    p = params
    x = np.array([1.1, 105.0, 2e-3, 0.02, 0.05, 4.0, 0.3, 2.5e4])
    u = np.array([6.0, 3e4])
    v = 10.0
    vr = v - x[4]
    tr = aerodynamic_torque(x[0], vr, x[5], p.rotor_radius, p.air_density)
    Ng = p.gear_ratio
    expected = [
        tr / p.rotor_inertia - p.shaft_damping / p.rotor_inertia * x[0]
        + p.shaft_damping / (p.rotor_inertia * Ng) * x[1]
        - p.shaft_stiffness / p.rotor_inertia * x[2],
        p.shaft_damping / (p.generator_inertia * Ng) * x[0]
        - p.shaft_damping / (p.generator_inertia * Ng ** 2) * x[1]
        + p.shaft_stiffness / (p.generator_inertia * Ng) * x[2] - x[7] / p.generator_inertia,
        x[0] - x[1] / Ng,
        x[4],
        (-p.tower_stiffness * x[3] - p.tower_damping * x[4] + tr / p.rotor_radius) / p.tower_mass,
        x[6],
        -p.pitch_natural_frequency ** 2 * x[5]
        - 2 * p.pitch_damping_ratio * p.pitch_natural_frequency * x[6]
        + p.pitch_natural_frequency ** 2 * u[0],
        (-x[7] + u[1]) / p.generator_time_constant,
    ]
    np.testing.assert_allclose(model.derivatives(0.0, x, u, v), expected, rtol=1e-12)


def test_nominal_dynamics_vectorised_over_states(model):
    xs = random_states(7)
    winds = np.linspace(4.0, 20.0, 7)
    batch = model.nominal_dynamics(xs.T, winds)
    assert batch.shape == (8, 7)
    for k in range(7):
        np.testing.assert_allclose(batch[:, k], model.nominal_dynamics(xs[k], winds[k]),
                                   rtol=1e-14)


# ---------------------------------------------------------------------------
# Uncertainty T_Fd = F_N + d
# ---------------------------------------------------------------------------
def test_friction_is_divided_by_inertias(model, params):
    fr = FrictionParameters(coulomb=10.0, stiction=20.0, viscous=3.0, stiction_velocity=0.5)
    unc = Uncertainty(friction=fr, disturbance_amplitude=0.0)
    x = np.array([1.2, 116.0, 0, 0, 0, 0, 0, 0])
    term = model.uncertainty_term(x, 3.0, unc)
    expected = np.zeros(8)
    expected[0] = -friction_torque(1.2, fr) / params.rotor_inertia
    expected[1] = -friction_torque(116.0, fr) / params.generator_inertia
    np.testing.assert_allclose(term, expected, rtol=1e-14)
    assert expected[0] != 0.0 and expected[1] != 0.0


@pytest.mark.parametrize('w, expected', [
    (0.0, 0.0),
    (2.0, 1.0 + (2.0 - 1.0) * math.exp(-16.0) + 0.1 * 2.0),
    (-2.0, -(1.0 + (2.0 - 1.0) * math.exp(-16.0)) - 0.1 * 2.0),
    (0.1, 1.0 + 1.0 * math.exp(-0.04) + 0.01),
])
def test_friction_equation_19(w, expected):
    fr = FrictionParameters(coulomb=1.0, stiction=2.0, viscous=0.1, stiction_velocity=0.5)
    assert friction_torque(w, fr) == pytest.approx(expected, rel=1e-14)


def test_disturbance_default_is_paper(model):
    unc = Uncertainty(friction=None)
    t = 2.0
    np.testing.assert_allclose(model.uncertainty_term(np.zeros(8), t, unc),
                               0.1 * math.sin(0.5 * t) * np.ones(8), rtol=1e-15)


def test_disturbance_gains_select_channels(model):
    gains = [1, 0, 0, 0, 0, 0, 0, 2]
    unc = Uncertainty(friction=None, disturbance_amplitude=0.3, disturbance_frequency=1.0,
                      disturbance_gains=np.array(gains))
    t = 0.7
    np.testing.assert_allclose(model.uncertainty_term(np.zeros(8), t, unc),
                               0.3 * math.sin(t) * np.array(gains, float))


def test_no_uncertainty_is_zero(model):
    np.testing.assert_array_equal(model.uncertainty_term(random_states(1)[0], 1.0, None),
                                  np.zeros(8))


@pytest.mark.parametrize('kwargs, fragment', [
    ({'disturbance_gains': [1.0] * 7}, 'disturbance_gains'),
    ({'disturbance_amplitude': float('nan')}, 'disturbance_amplitude'),
    ({'friction': 'paper'}, 'friction'),
])
def test_bad_uncertainty(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        Uncertainty(**kwargs)


@pytest.mark.parametrize('kwargs, fragment', [
    ({'stiction_velocity': 0.0}, 'stiction_velocity'),
    ({'coulomb': -1.0}, 'coulomb'),
    ({'viscous': float('nan')}, 'viscous'),
])
def test_bad_friction(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        FrictionParameters(**kwargs)


def test_uncertainty_from_mapping():
    unc = Uncertainty.from_mapping({'friction': {'coulomb': 2.0}, 'disturbance_amplitude': 0.2})
    assert unc.friction.coulomb == 2.0 and unc.friction.viscous == 0.001
    assert unc.disturbance_amplitude == 0.2
    assert Uncertainty.from_mapping({'friction': None}).friction is None
    with pytest.raises(ValueError, match='amplitude'):
        Uncertainty.from_mapping({'amplitude': 0.1})


def test_derivatives_sum_of_parts(model):
    x = random_states(1, seed=4)[0]
    u = np.array([3.0, 2e4])
    unc = Uncertainty()
    t, v = 1.7, 11.0
    expected = (model.nominal_dynamics(x, v) + model.input_matrix @ u
                + model.uncertainty_term(x, t, unc))
    np.testing.assert_allclose(model.derivatives(t, x, u, v, unc), expected, rtol=1e-14)


@pytest.mark.parametrize('unc', [None, Uncertainty(),
                                 Uncertainty(friction=FrictionParameters(5.0, 8.0, 2.0, 0.3))])
@pytest.mark.parametrize('seed', [0, 1, 2])
def test_scalar_fast_path_matches_vectorised(model, unc, seed):
    rhs = model._scalar_rhs(unc)
    rng = np.random.default_rng(seed)
    for x in random_states(20, seed=seed):
        # include below-guard rotor speeds and non-positive relative wind
        x[0] = rng.choice([x[0], 0.0, 0.004, -0.2])
        v = rng.choice([0.0, 0.3, 7.0, 18.0])
        u = np.array([rng.uniform(0, 25), rng.uniform(-7e4, 7e4)])
        t = rng.uniform(0, 100)
        np.testing.assert_allclose(rhs(t, list(x), u[0], u[1], v),
                                   model.derivatives(t, x, u, v, unc), rtol=1e-12, atol=1e-12)


# ---------------------------------------------------------------------------
# Outputs
# ---------------------------------------------------------------------------
def test_outputs(model, params):
    x = np.array([1.2, 116.4, 2e-3, 0.01, 0.2, 1.0, 0.0, 1.9e4])
    v = 8.2
    out = model.outputs(x, v, Uncertainty())
    assert out['relative_wind_speed'] == pytest.approx(8.0)
    assert out['tip_speed_ratio'] == pytest.approx(1.2 * 63 / 8.0)
    assert out['power_coefficient'] == pytest.approx(power_coefficient(1.2 * 63 / 8.0, 1.0))
    assert out['aerodynamic_torque'] == pytest.approx(out['aerodynamic_power'] / 1.2)
    assert out['thrust_force'] == pytest.approx(out['aerodynamic_torque'] / 63.0)
    assert out['electrical_power'] == pytest.approx(1.9e4 * 116.4)
    assert out['rotor_friction_torque'] == pytest.approx(friction_torque(1.2, FrictionParameters()))
    assert out['generator_friction_torque'] == pytest.approx(
        friction_torque(116.4, FrictionParameters()))
    assert all(type(val) is float for val in out.values())
    assert model.outputs(x, v)['rotor_friction_torque'] == 0.0


# ---------------------------------------------------------------------------
# Saturation
# ---------------------------------------------------------------------------
@pytest.mark.parametrize('u, expected, saturated', [
    ([5.0, 3e4], [5.0, 3e4], False),
    ([0.0, -7.12656e4], [0.0, -7.12656e4], False),
    ([-1.0, 3e4], [0.0, 3e4], True),
    ([30.0, 3e4], [25.0, 3e4], True),
    ([5.0, 1e5], [5.0, 7.12656e4], True),
    ([5.0, -1e5], [5.0, -7.12656e4], True),
])
def test_saturate_command(params, u, expected, saturated):
    sat, flag = saturate_command(u, params)
    np.testing.assert_array_equal(sat, expected)
    assert flag is saturated


@pytest.mark.parametrize('u', [[float('nan'), 0.0], [0.0, float('inf')], [1.0]])
def test_saturate_rejects_bad_command(params, u):
    with pytest.raises(ValueError, match='command'):
        saturate_command(u, params)


# ---------------------------------------------------------------------------
# Equilibria
# ---------------------------------------------------------------------------
def residual_scale(params):
    """Scale of each derivative, to compare residuals with (rad/s^2, N m/s, ...)."""
    return np.array([1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, params.rated_generator_torque])


@pytest.mark.parametrize('wind', [4.0, 6.0, 8.0, 11.0])
@pytest.mark.parametrize('pitch', [0.0, 5.0])
def test_steady_state_has_zero_derivatives(model, params, wind, pitch):
    x, u = model.steady_state(wind, pitch_deg=pitch)
    assert x[0] == pytest.approx(9.5 * wind / 63.0)
    assert x[1] == pytest.approx(97.0 * x[0])
    assert np.all(np.abs(model.derivatives(0.0, x, u, wind) / residual_scale(params)) < 1e-12)


def test_steady_state_torque_balance(model, params):
    x, u = model.steady_state(8.0)
    tr = aerodynamic_torque(x[0], 8.0, 0.0, params.rotor_radius, params.air_density)
    assert x[7] == pytest.approx(tr / params.gear_ratio, rel=1e-14)
    assert params.shaft_stiffness * x[2] == pytest.approx(tr, rel=1e-14)
    assert params.tower_stiffness * x[3] == pytest.approx(tr / params.rotor_radius, rel=1e-14)
    assert u[1] == x[7] and u[0] == x[5] == 0.0


@pytest.mark.parametrize('wind', [11.0, 18.0, 21.0])
def test_region_three_steady_state(model, params, wind):
    x, u = model.steady_state(wind, pitch_deg=None)
    assert x[0] == params.rated_rotor_speed
    assert x[7] == pytest.approx(params.rated_generator_torque, rel=1e-10)
    assert params.min_pitch_deg < x[5] < params.max_pitch_deg
    assert np.all(np.abs(model.derivatives(0.0, x, u, wind) / residual_scale(params)) < 1e-12)


def test_region_three_pitch_grows_with_wind(model):
    pitches = [model.steady_state(v, pitch_deg=None)[0][5] for v in (11.0, 12.0, 15.0, 18.0, 21.0)]
    assert np.all(np.diff(pitches) > 0)


@pytest.mark.parametrize('wind', [10.0, 22.0, 25.0])
def test_region_three_infeasible_outside_pitch_range(model, wind):
    # Below 10.75 m/s even theta = 0 gives less than the rated torque at 1.26 rad/s;
    # above 21.0 m/s even theta = 25 deg gives more: the pitch limit of the paper
    # cannot hold rated power up to its 25 m/s cut-out wind.
    with pytest.raises(ValueError, match='no pitch'):
        model.steady_state(wind, pitch_deg=None)


def test_steady_state_with_friction(model, params):
    fr = FrictionParameters(coulomb=500.0, stiction=800.0, viscous=100.0, stiction_velocity=0.1)
    x, u = model.steady_state(7.0, friction=fr)
    unc = Uncertainty(friction=fr, disturbance_amplitude=0.0)
    assert np.all(np.abs(model.derivatives(0.0, x, u, 7.0, unc) / residual_scale(params)) < 1e-12)
    # friction costs generator torque
    assert x[7] < model.steady_state(7.0)[0][7]


def test_steady_state_rejects_no_wind(model):
    with pytest.raises(ValueError, match='wind_speed'):
        model.steady_state(0.0)


# ---------------------------------------------------------------------------
# Linearisation and modes
# ---------------------------------------------------------------------------
def mode(eigenvalues, near):
    """Eigenvalue with positive imaginary part closest to |s| = near."""
    candidates = [s for s in eigenvalues if s.imag > 0]
    return min(candidates, key=lambda s: abs(abs(s) - near))


@pytest.fixture(scope='module', params=[6.0, 8.0])
def operating_point(request, model):
    wind = request.param
    x, u = model.steady_state(wind)
    A, B = model.linearize(x, u, wind)
    return wind, x, u, A, B, np.linalg.eigvals(A)


def test_linearize_input_matrix(model, operating_point):
    *_, B, _ = operating_point
    np.testing.assert_allclose(B, model.input_matrix, rtol=1e-8, atol=1e-12)


def test_linearize_linear_columns_are_exact(model, operating_point):
    # columns of states that enter f only linearly: delta, xi, theta-dot, T_g
    *_, A, _, _ = operating_point
    for j in (2, 3, 6, 7):
        np.testing.assert_allclose(A[:, j], model.state_matrix[:, j], rtol=1e-7, atol=1e-9)


def test_drive_train_mode(params, operating_point):
    """Two-mass torsional mode: s^2 + D_s mu s + K_s mu = 0, mu = 1/J_r + 1/(J_g N_g^2).

    Referring the generator to the rotor side (omega_g / N_g, inertia J_g N_g^2),
    eqs (18a)-(18c) give delta'' = -mu (D_s delta' + K_s delta) + (aero and T_g terms),
    so omega_dt = sqrt(K_s mu) = 14.158 rad/s and zeta_dt = D_s mu / (2 omega_dt) = 0.676.
    The aerodynamic damping perturbs it by dT_r/domega_r / J_r ~ 0.03 1/s, far below
    the 0.1 % tolerance.
    """
    mu = 1.0 / params.rotor_inertia + 1.0 / (params.generator_inertia * params.gear_ratio ** 2)
    omega = math.sqrt(params.shaft_stiffness * mu)
    zeta = params.shaft_damping * mu / (2.0 * omega)
    assert omega == pytest.approx(14.158, abs=1e-3)
    assert zeta == pytest.approx(0.6765, abs=1e-4)
    s = mode(operating_point[-1], omega)
    assert abs(s) == pytest.approx(omega, rel=1e-3)
    assert -s.real / abs(s) == pytest.approx(zeta, rel=1e-3)


def test_tower_mode(model, params, operating_point):
    """Tower: M_t xi'' + (D_t + c_aero) xi' + K_t xi = 0, omega = sqrt(K_t/M_t) = 1.978 rad/s.

    The thrust depends on the relative wind v - xi' (eq. 14), which adds the
    aerodynamic damping c_aero = dF_t/dv_w^r = (k v^2 / (omega_r R)) (3 C_p - lambda C_p')
    to the structural D_t; at these points it is 5 to 10 times D_t.
    """
    wind, x, *_ , eig = operating_point
    omega = math.sqrt(params.tower_stiffness / params.tower_mass)
    assert omega == pytest.approx(1.9783, abs=1e-4)
    k = 0.5 * params.air_density * math.pi * params.rotor_radius ** 2
    lam = x[0] * params.rotor_radius / wind
    h = 1e-6
    dcp = (power_coefficient(lam + h, 0.0) - power_coefficient(lam - h, 0.0)) / (2 * h)
    c_aero = k * wind ** 2 / (x[0] * params.rotor_radius) * (3 * power_coefficient(lam, 0.0)
                                                              - lam * dcp)
    zeta = (params.tower_damping + c_aero) / (2.0 * math.sqrt(params.tower_stiffness
                                                              * params.tower_mass))
    assert c_aero > 4 * params.tower_damping
    s = mode(eig, omega)
    assert abs(s) == pytest.approx(omega, rel=1e-3)
    assert -s.real / abs(s) == pytest.approx(zeta, rel=0.02)


def test_actuator_and_rigid_body_modes(params, operating_point):
    wind, x, *_, eig = operating_point
    wn, z = params.pitch_natural_frequency, params.pitch_damping_ratio
    s = mode(eig, wn)
    assert abs(s) == pytest.approx(wn, rel=1e-6)
    assert -s.real / abs(s) == pytest.approx(z, rel=1e-6)
    real = sorted(e.real for e in eig if abs(e.imag) < 1e-9)
    assert real[0] == pytest.approx(-1.0 / params.generator_time_constant, rel=1e-6)
    # rigid-body mode with T_g held: (dT_r/domega_r) / (J_r + J_g N_g^2) < 0
    h = 1e-6
    dtr = (aerodynamic_torque(x[0] + h, wind, 0.0, params.rotor_radius, params.air_density)
           - aerodynamic_torque(x[0] - h, wind, 0.0, params.rotor_radius, params.air_density)
           ) / (2 * h)
    rigid = dtr / (params.rotor_inertia + params.referred_generator_inertia)
    assert rigid < 0
    assert real[-1] == pytest.approx(rigid, rel=0.01)


def test_tip_speed_ratio_output_uses_relative_wind(model):
    x = np.array([1.0, 97.0, 0, 0, 1.0, 0, 0, 0])
    assert model.outputs(x, 8.0)['tip_speed_ratio'] == pytest.approx(
        tip_speed_ratio(1.0, 7.0, 63.0))

"""Normal form (53)-(58) of the turbine model: derived terms against the model itself.

Every derived term is checked against central finite differences of the model of
vswt_plant (f of eq. 22 with the relative wind of eq. 14 and C_p of eq. 3 in degrees), at
operating points of both regions moved off equilibrium, with and without a disturbance
in the vector field. The printed partials (54)-(57) and b̄ of eq. (53) are implemented
here as printed and compared with the same truth (docs/controllers_sliding.md lists
the differences).
"""

import math

import numpy as np
import pytest

from vswt_controller.normal_form import NormalForm, region_input_index
from vswt_plant.integrate import PlantSimulator


@pytest.fixture(scope='module')
def nf(params):
    return NormalForm(params)


SPREAD = np.array([0.05, 3.0, 1e-3, 0.01, 0.02, 0.7, 0.5, 2000.0])


def operating_points(model, seed=3):
    """(region, wind, state, input, disturbance): off-equilibrium points of both regions."""
    rng = np.random.default_rng(seed)
    points = []
    for region, v in ((2, 4.0), (2, 7.0), (2, 10.5), (3, 12.0), (3, 18.0), (3, 20.5)):
        x, u = model.steady_state(v, pitch_deg=0.0 if region == 2 else None)
        for with_d in (False, True):
            x1 = x + SPREAD * rng.standard_normal(8)
            x1[5] = abs(x1[5])
            u1 = u + np.array([1.0, 3000.0]) * rng.standard_normal(2)
            d = 0.1 * rng.standard_normal(8) if with_d else np.zeros(8)
            points.append((region, v, x1, u1, d))
    return points


def central(fun, x, direction, h):
    return (fun(x + h * direction) - fun(x - h * direction)) / (2.0 * h)


def z_component(nf, v, u, d, k):
    """Return Z_k+1 of the normal form as a function of the state alone (v, u, d bound)."""
    return lambda y: nf.evaluate(y, v, u, d, False).z[k]


def z3_dot_of(nf, v, u, d):
    """Return dZ3/dt of the normal form as a function of the state alone (v, u, d bound)."""
    return lambda y: nf.evaluate(y, v, u, d, False).z3_dot()


def first_component(fun):
    """Return the first component of a vector field, as a function of the state."""
    return lambda y: fun(y)[0]


def rel(a, b):
    return abs(a - b) / max(abs(b), 1e-12)


@pytest.fixture(scope='module')
def points(model):
    return operating_points(model)


# --------------------------------------------------------------------------------------
# Relative degree and the derived terms against finite differences of the model
# --------------------------------------------------------------------------------------
def test_relative_degree_is_three_for_both_inputs(nf, points):
    """L_g h = L_g L_f h = 0 (Z1, Z2 do not depend on x7, x8) and L_g L_f^2 h != 0."""
    e7, e8 = np.eye(8)[6], np.eye(8)[7]
    for _region, v, x, u, d in points:
        for e in (e7, e8):
            z1 = central(z_component(nf, v, u, d, 0), x, e, 1e-3)
            z2 = central(z_component(nf, v, u, d, 1), x, e, 1e-3)
            assert z1 == 0.0 and abs(z2) < 1e-12
        t = nf.evaluate(x, v, u, d)
        assert t.a[0] < -1e-4 and t.a[1] < -1e-4     # both inputs act on Z3-dot


def test_z2_is_the_model_rotor_acceleration(nf, model, points):
    for _region, v, x, u, d in points:
        f1 = model.derivatives(0.0, x, u, v)[0] + d[0]
        assert nf.evaluate(x, v, u, d).z[1] == pytest.approx(f1, rel=1e-12, abs=1e-14)


def test_z3_and_lf3h_against_finite_differences(nf, model, points):
    """Z3 = L_F Z2 (Z2 from the model itself) and L_F^3 h = L_F Z3, F = f + d."""
    for _region, v, x, u, d in points:
        F = model.nominal_dynamics(x, v) + d
        t = nf.evaluate(x, v, u, d)
        z3 = central(first_component(lambda y, v=v, d=d: model.nominal_dynamics(y, v) + d), x, F,
                     1e-4)
        l3 = central(z_component(nf, v, u, d, 2), x, F, 1e-4)
        assert rel(t.z[2], z3) < 1e-7
        assert rel(t.lf3h, l3) < 1e-7


def test_a_bar_against_finite_differences(nf, model, points):
    """ā = L_g L_F^2 h: pitch (Region III, per deg) and torque (Region II, per N m)."""
    for region, v, x, u, d in points:
        t = nf.evaluate(x, v, u, d)
        a1 = central(z_component(nf, v, u, d, 2), x, np.eye(8)[6], 1e-3)
        a2 = central(z_component(nf, v, u, d, 2), x, np.eye(8)[7], 1.0)
        assert rel(t.a[0], a1 * model.g7) < 1e-7
        assert rel(t.a[1], a2 * model.g8) < 1e-7
        # eq. (53) prints A12 A28 g8 for Region II: a constant
        assert t.a_bar(2) == pytest.approx(model.A12 * model.A28 * model.g8, rel=1e-12)
        assert t.a_bar(region) == t.a[region_input_index(region)]


def test_upsilon_c_against_finite_differences(nf, model, points):
    """Υ_c = d/dt (b̄ + ā u_c) along F + g u with u held (eq. 67)."""
    for region, v, x, u, d in points:
        t = nf.evaluate(x, v, u, d)
        field = model.derivatives(0.0, x, u, v) + d
        y4 = central(z3_dot_of(nf, v, u, d), x, field, 1e-4)
        assert rel(t.upsilon_c, y4) < 1e-7
        assert t.z3_dot() == pytest.approx(t.b_bar(region) + t.a_bar(region) * u[
            region_input_index(region)], rel=1e-12)


def test_terms_are_the_time_derivatives_of_a_model_trajectory(nf, model, params, points):
    """Integrate the model (RK4, 0.1 ms) with u held; differentiate omega_r(t) in time."""
    h = 1e-3
    for _region, v, x, u, _d in points[::3]:
        t = nf.evaluate(x, v, u)
        sim = PlantSimulator(model, x, substeps=10)
        w = [x[0]]
        for _ in range(4):
            w.append(sim.advance(u, v, h, saturate=False)[0])
        w = np.array(w)          # one-sided 5-point stencils (the plant only goes forward)
        d1 = (-25 * w[0] + 48 * w[1] - 36 * w[2] + 16 * w[3] - 3 * w[4]) / (12 * h)
        d2 = (35 * w[0] - 104 * w[1] + 114 * w[2] - 56 * w[3] + 11 * w[4]) / (12 * h * h)
        d3 = (-5 * w[0] + 18 * w[1] - 24 * w[2] + 14 * w[3] - 3 * w[4]) / (2 * h ** 3)
        assert d1 == pytest.approx(t.z[1], abs=1e-6 * max(1.0, abs(t.z[1])))
        assert d2 == pytest.approx(t.z[2], abs=2e-3 * max(1.0, abs(t.z[2])))
        assert d3 == pytest.approx(t.z3_dot(), abs=0.05 * max(1.0, abs(t.z3_dot())))


def test_steady_state_is_a_zero_of_the_normal_form(nf, model):
    for v, pitch in ((5.0, 0.0), (8.0, 0.0), (12.0, None), (20.0, None)):
        x, u = model.steady_state(v, pitch_deg=pitch)
        t = nf.evaluate(x, v, u)
        scale = abs(t.lf3h)
        assert abs(t.z[1]) < 1e-12 and abs(t.z[2]) < 1e-12
        assert abs(t.z3_dot()) < 1e-9 * scale and abs(t.upsilon_c) < 1e-9 * scale


def test_pitch_gain_is_negative_over_region_three(nf, model, params):
    """ā_III < 0 wherever Region III can be held: more pitch, less torque (sign of (68))."""
    for v in np.linspace(10.75, 21.0, 12):
        x, u = model.steady_state(v, pitch_deg=None)
        a = nf.evaluate(x, v, u).a_bar(3)
        assert -0.012 < a < -0.0019


# --------------------------------------------------------------------------------------
# The printed formulas (54)-(57) and b̄ of eq. (53)
# --------------------------------------------------------------------------------------
def printed_partials(params, x1, theta, v):
    """∂f̄1/∂x1, ∂²f̄1/∂x1², ∂f̄1/∂x6, ∂²f̄1/∂x6² exactly as printed in (54)-(57)."""
    R = params.rotor_radius
    K = 0.5 * params.air_density * math.pi * R ** 2 * v ** 3 / params.rotor_inertia
    lam = x1 * R / v
    a = 0.5 - 0.0167 * (theta - 2)
    b = 18 - 0.3 * (theta - 2)
    psi = math.pi * (lam + 0.1) / b
    cp = a * math.sin(psi) - 0.00184 * (lam - 3) * (theta - 2)
    dcp1 = (math.pi * R / v) / b * a * math.cos(psi) - 0.00184 * (R / v) * (theta - 2)
    ddcp1 = -((math.pi * R / v) / b) ** 2 * a * math.sin(psi)
    q = 0.3 * math.pi * (lam + 0.1) / b ** 2
    dcp6 = q * a * math.cos(psi) - 0.00184 * (lam - 3) - 0.0167 * math.sin(psi)
    ddcp6 = (0.09 * math.pi * (lam + 0.1) / b ** 3 * a * math.cos(psi)
             - a * q ** 2 * math.sin(psi)
             - 0.0167 * math.cos(math.pi * (lam + 0.1) / b ** 2) * q
             + 0.0167 * math.cos(psi) * math.pi * (lam + 0.1) / b ** 2)
    return {'f1': K * cp / x1,
            '54': K * (dcp1 / x1 - cp / x1 ** 2),
            '55': K * (cp / x1 ** 3 + ddcp1 / x1),
            '56': K / x1 * dcp6,
            '57': K / x1 * ddcp6}


def derived_partials(nf, params, x1, theta, v):
    x = np.array([x1, 0, 0, 0, 0.0, theta, 0, 0])     # x5 = 0: v_w^r = v_w
    g = dict(zip(nf.partial_orders, nf.aero_partials(x, v), strict=False))
    J = params.rotor_inertia
    return {'f1': g[(0, 0, 0)] / J, '54': g[(1, 0, 0)] / J, '55': g[(2, 0, 0)] / J,
            '56': g[(0, 0, 1)] / J, '57': g[(0, 0, 2)] / J, '16': g[(1, 0, 1)] / J}


CASES = [(1.06, 0.0, 7.0), (0.7, 0.0, 4.5), (1.26, 1.5, 11.0), (1.26, 21.4, 18.0),
         (1.3, 25.0, 22.0)]


@pytest.mark.parametrize('x1, theta, v', CASES)
def test_printed_54_and_56_agree_55_and_57_do_not(nf, params, x1, theta, v):
    pr = printed_partials(params, x1, theta, v)
    de = derived_partials(nf, params, x1, theta, v)
    assert rel(pr['f1'], de['f1']) < 1e-12
    assert rel(pr['54'], de['54']) < 1e-10
    assert rel(pr['56'], de['56']) < 1e-10
    assert rel(pr['55'], de['55']) > 0.05        # printed (55) is wrong ...
    assert rel(pr['57'], de['57']) > 0.05        # ... and so is printed (57)
    # ... and these are the corrected expressions (docs/controllers_sliding.md)
    R = params.rotor_radius
    K = 0.5 * params.air_density * math.pi * R ** 2 * v ** 3 / params.rotor_inertia
    lam, a, b = x1 * R / v, 0.5 - 0.0167 * (theta - 2), 18 - 0.3 * (theta - 2)
    psi, q = math.pi * (lam + 0.1) / b, 0.3 * math.pi * (lam + 0.1) / b ** 2
    cp = a * math.sin(psi) - 0.00184 * (lam - 3) * (theta - 2)
    dcp1 = (math.pi * R / v) / b * a * math.cos(psi) - 0.00184 * (R / v) * (theta - 2)
    ddcp1 = -((math.pi * R / v) / b) ** 2 * a * math.sin(psi)
    ddcp6 = (0.18 * math.pi * (lam + 0.1) / b ** 3 * a * math.cos(psi)
             - a * q ** 2 * math.sin(psi) - 2 * 0.0167 * q * math.cos(psi))
    assert rel(K * (ddcp1 / x1 - 2 * dcp1 / x1 ** 2 + 2 * cp / x1 ** 3), de['55']) < 1e-9
    assert rel(K / x1 * ddcp6, de['57']) < 1e-9


def absolute_wind_field(model, v):
    """f of eq. (22) with the aerodynamics on the free wind v_w (as (54)-(57) are printed)."""
    def field(x):
        x0 = np.array(x, dtype=float)
        x0[4] = 0.0
        f = model.nominal_dynamics(x0, v)
        f[3] = x[4]
        f[4] += model.A55 * x[4]
        return f
    return field


def printed_b_bar(model, p, x):
    """b̄ of eq. (53) as printed (with the partials given)."""
    A11, A12, A13 = model.A11, model.A12, model.A13
    A21, A22, A23, A28 = model.A21, model.A22, model.A23, model.A28
    A32, A76, A77, A88 = model.A32, model.A76, model.A77, model.A88
    F, F1, F11, F6, F66 = p['f1'], p['54'], p['55'], p['56'], p['57']
    x1, x2, x3, x6, x7, x8 = x[0], x[1], x[2], x[5], x[6], x[7]
    return ((A11 * F1 + F1 ** 2 + F11 * F + A11 ** 2 + F11 * A11 * x1 + F1 * A11 + A12 * A21
             + A13) * (F + A11 * x1 + A12 * x2 + A13 * x3)
            + (A11 * A12 + F1 * A12 + A12 * A22 + A13 * A32)
            * (A21 * x1 + A22 * x2 + A23 * x3 + A28 * x8)
            + (A11 * A13 + F1 * A13 + A12 * A23) * (x1 + A32 * x2)
            + F66 * x7 ** 2 + F6 * (A76 * x6 + A77 * x7) + A12 * A28 * A88 * x8)


def test_printed_b_bar_misses_terms_and_printed_lf2h_is_right(nf, model, params):
    """Against finite differences of the free-wind model (the paper's reading of (2)).

    The printed L_f^2 h is right; the printed b̄ (with correct partials) plus exactly the
    terms listed in docs/controllers_sliding.md is the truth, and without them it is off
    by more than 0.01 rad/s^4 at a Region III point with the pitch moving (3 deg/s).
    """
    rng = np.random.default_rng(7)
    for v, pitch in ((7.0, 0.0), (18.0, None), (14.0, None)):
        x, u = model.steady_state(v, pitch_deg=pitch)
        x = x + SPREAD * rng.standard_normal(8)
        x[4] = 0.0
        if pitch is None:
            x[6] = 3.0
        field = absolute_wind_field(model, v)
        F = field(x)
        z3 = central(first_component(field), x, F, 1e-4)

        def z3_of(y, field=field):
            return central(first_component(field), y, field(y), 1e-4)
        l3 = central(z3_of, x, F, 1e-3)
        de = derived_partials(nf, params, x[0], x[5], v)
        P = de['54'] + model.A11
        lf2h_printed = ((P * model.A11 + model.A12 * model.A21 + model.A13) * x[0]
                        + (P * model.A12 + model.A12 * model.A22 + model.A13 * model.A32) * x[1]
                        + (P * model.A13 + model.A12 * model.A23) * x[2]
                        + model.A12 * model.A28 * x[7] + de['56'] * x[6] + P * de['f1'])
        assert rel(lf2h_printed, z3) < 1e-6
        structure = printed_b_bar(model, de, x)        # printed b̄ with correct partials
        f1 = F[0]
        missing = (de['55'] * (model.A12 * x[1] + model.A13 * x[2]) * f1
                   + 2 * de['16'] * f1 * x[6] + P * de['56'] * x[6])
        assert rel(structure + missing, l3) < 1e-6
        as_printed = printed_b_bar(model, printed_partials(params, x[0], x[5], v), x)
        if pitch is None:
            assert abs(as_printed - l3) > 0.01 and abs(structure - l3) > 0.01


def test_region_three_b_bar_includes_the_fixed_torque(nf, model):
    """b̄ of Region III = L_F^3 h + A12 A28 g8 T_g,ref (eq. 53 prints no torque term)."""
    x, u = model.steady_state(18.0, pitch_deg=None)
    t = nf.evaluate(x, 18.0, u)
    term = model.A12 * model.A28 * model.g8 * u[1]
    assert term == pytest.approx(-11.84, abs=0.01)
    assert t.b_bar(3) - t.lf3h == pytest.approx(term, rel=1e-12)
    assert abs(t.b_bar(3) + t.a_bar(3) * u[0]) < 1e-9 * abs(term)


def test_wind_rate_terms_against_a_trajectory_in_a_varying_wind(nf, model):
    """With [v', v'', v'''] the terms are the time derivatives of omega_r in a time-varying wind.

    Continuous-wind RK4, central stencils; without them Z3 misses (∂Z2/∂v) v'.
    """
    from vswt_plant.integrate import rk4_step
    v0, amp, om = 16.0, 3.0, 0.8

    def wind(t):
        return v0 + amp * math.sin(om * t)
    rates = [amp * om * math.cos(0.0), -amp * om ** 2 * math.sin(0.0),
             -amp * om ** 3 * math.cos(0.0)]
    x, u = model.steady_state(v0, pitch_deg=None)
    x = x + np.array([0.02, 1.0, 1e-4, 0.005, 0.01, 0.3, 0.4, 500.0])
    h = 1e-3

    def traj(steps, dt):
        t, y, out = 0.0, x.copy(), []
        for _ in range(steps):
            fine = dt / 20
            for _ in range(20):
                y = rk4_step(lambda s, z: model.derivatives(s, z, u, wind(s)), t, y, fine)
                t += fine
            out.append(y[0])
        return out
    fwd, bwd = traj(2, h), traj(2, -h)
    w = np.array([bwd[1], bwd[0], x[0], fwd[0], fwd[1]])
    d1 = (w[0] - 8 * w[1] + 8 * w[3] - w[4]) / (12 * h)
    d2 = (-w[0] + 16 * w[1] - 30 * w[2] + 16 * w[3] - w[4]) / (12 * h * h)
    d3 = (-w[0] + 2 * w[1] - 2 * w[3] + w[4]) / (2 * h ** 3)
    t = nf.evaluate(x, v0, u, wind_rates=rates)
    held = nf.evaluate(x, v0, u)
    assert d1 == pytest.approx(t.z[1], rel=1e-6)
    assert d2 == pytest.approx(t.z[2], rel=1e-5)
    assert d3 == pytest.approx(t.z3_dot(), rel=1e-3)
    assert abs(held.z[2] - d2) > 100 * abs(t.z[2] - d2)     # the wind-rate term matters
    # Υ_c with the rates: the trajectory's fourth derivative (one more stencil level)
    fwd3, bwd3 = traj(3, h), traj(3, -h)
    w7 = np.array([bwd3[2], bwd3[1], bwd3[0], x[0], fwd3[0], fwd3[1], fwd3[2]])
    d4 = (-w7[0] + 12 * w7[1] - 39 * w7[2] + 56 * w7[3] - 39 * w7[4] + 12 * w7[5]
          - w7[6]) / (6 * h ** 4)
    assert d4 == pytest.approx(t.upsilon_c, rel=2e-3)
    assert abs(held.upsilon_c - d4) > 10 * abs(t.upsilon_c - d4)


# --------------------------------------------------------------------------------------
# The cache of the generated functions
# --------------------------------------------------------------------------------------
@pytest.mark.slow
def test_the_cached_normal_form_is_the_derived_one_bit_for_bit(tmp_path, monkeypatch):
    """A corrupt cache is derived anew; what is stored and loaded back computes the same."""
    from vswt_controller import normal_form as mod
    monkeypatch.setenv('VSWT_CACHE_DIR', str(tmp_path))
    path = mod.cache_file()
    assert path.startswith(str(tmp_path))
    (tmp_path / path.rsplit('/', 1)[1]).write_text('def aero(:\n')      # truncated
    assert mod._load_cached(path) is None
    derived = mod._derive()
    mod._store(path, derived)
    loaded = mod._load_cached(path)
    assert loaded is not None and all(fn is not None for fn in loaded)
    rng = np.random.default_rng(7)
    n_lie = 34 + len(mod.PARTIAL_ORDERS)
    for _ in range(20):
        a = rng.uniform(0.8, 1.5, 6)
        z = rng.uniform(0.5, 2.0, n_lie)
        assert loaded[0](*a) == derived[0](*a)
        assert loaded[1](*z) == derived[1](*z)
        assert loaded[2](*z) == derived[2](*z)

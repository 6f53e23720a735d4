"""The controllers' compiled kernels give the bits of the Python code they replace.

Each kernel is compared, bit for bit (``view(np.int64)``), with a reference copy of the
pure-Python/numpy implementation it replaced (kept here, and only here), on thousands of
random in-range arguments and on 2,000-step trajectories of the paper's Region II and III
cases, with and without the model uncertainty; and each kernel's ``.py_func`` with its
compiled self.
"""

from __future__ import annotations

import math
import sys
from dataclasses import replace

import numpy as np
import pytest

from vswt_common.jit import python_function
from vswt_common.turbine import load_turbine_parameters
from vswt_controller import normal_form as nfm
from vswt_controller import openloop, pi, qft, rbfnn, smc, swtc
from vswt_controller.normal_form_generated import POWERS
from vswt_controller.qsmc import QsmcController, settings_from_files, variant_files

PARAMS = load_turbine_parameters()


def bits(values) -> np.ndarray:
    """Return the float64 values as 64-bit patterns (NaNs and signed zeros compared too)."""
    return np.asarray(values, dtype=np.float64).reshape(-1).view(np.int64)


def same(a, b) -> bool:
    return np.array_equal(bits(a), bits(b))


# ======================================================================================
# Reference copies of the replaced implementations
# ======================================================================================
class RefNormalForm:
    """``NormalForm.evaluate`` as it was: the lambdified functions on Python floats."""

    def __init__(self, params):
        self.aero, self.lie, self.y4, _ = nfm._build()
        self.prm = tuple(float(getattr(params, n)) for n in nfm.PARAMETER_NAMES)
        self.rho, self.R = float(params.air_density), float(params.rotor_radius)
        self.guard = float(params.min_rotor_speed_for_aero)

    def partials(self, x, v):
        x1 = max(float(x[0]), self.guard)
        x5, x6, v = float(x[4]), float(x[5]), float(v)
        if v - x5 <= 0.0:
            return (0.0,) * len(nfm.PARTIAL_ORDERS)
        return tuple(self.aero(x1, x5, x6, v, self.rho, self.R))

    def evaluate(self, x, v, u, d=None, upsilon=True, w=None):
        xs = [float(t) for t in x]
        if xs[0] < self.guard:
            xs[0] = self.guard
        us = (float(u[0]), float(u[1]))
        ds = (0.0,) * 8 if d is None else tuple(float(t) for t in d)
        ws = (0.0, 0.0, 0.0) if w is None else tuple(float(t) for t in w)
        args = (*xs, *ws, *us, *ds, *self.prm, *self.partials(xs, v))
        z2, z3, l3, a1, a2 = self.lie(*args)
        y4 = float(self.y4(*args)) if upsilon else None
        return np.array([xs[0], z2, z3]), float(l3), np.array([a1, a2]), np.array(us), y4


class RefDifferentiator:
    def __init__(self, period, window=0.5, degree=4, order=4):
        self.period, self.n = float(period), max(2, int(round(window / period)) + 1)
        self.degree, self.order = int(degree), int(order)
        self._samples: list = []
        self._matrices: dict = {}

    def _matrix(self, n):
        m = self._matrices.get(n)
        if m is None:
            deg = min(self.degree, n - 1)
            span = (n - 1) * self.period
            tau = (np.arange(n) - (n - 1)) / (n - 1)
            coef = np.linalg.pinv(np.vander(tau, deg + 1, increasing=True))
            m = np.zeros((self.order + 1, n))
            for j in range(min(deg, self.order) + 1):
                m[j] = coef[j] * math.factorial(j) / span ** j
            self._matrices[n] = m
        return m

    def update(self, value):
        self._samples.append(float(value))
        if len(self._samples) > self.n:
            del self._samples[0]
        k = len(self._samples)
        if k == 1:
            out = np.zeros(self.order + 1)
            out[0] = self._samples[0]
            return out
        out = self._matrix(k) @ np.asarray(self._samples)
        out[0] = self._samples[-1]
        return out


def ref_basis(net, z):
    zs = (np.asarray(z, dtype=float).reshape(-1) - net._lower) * net._inv_span
    diff = zs[None, :] - net.centres
    return np.exp(-np.einsum('ij,ij->i', diff, diff) * net._inv_two_psi2)


def ref_adapt(weights, phi, s_bar, dt, eta, rho):
    if s_bar == 0.0 or dt <= 0.0 or eta == 0.0:
        return weights
    if rho == 0.0:
        return weights + eta * dt * s_bar * phi
    target = phi * (math.copysign(1.0, s_bar) / rho)
    decay = math.exp(-rho * eta * abs(s_bar) * dt)
    return target + (weights - target) * decay


class RefSliding:
    """The SMC (63) / QSMC (68) step as it was (networks' weights as plain arrays)."""

    def __init__(self, law):
        self.law = law                 # a fresh controller: its settings, networks, scales
        self.nf = RefNormalForm(law.params)
        self.wd = RefDifferentiator(law.period, law.settings.reference_window,
                                    law.settings.reference_degree)
        self.weights = {k: net.initial_weights.copy() for k, net in law.networks.items()}
        self.u = np.zeros(2)
        self.started = False
        self.qsmc = 'c' in law.networks

    def switch(self, s):
        st = self.law.settings
        if st.switching == 'sign':
            return 0.0 if s == 0.0 else math.copysign(1.0, s)
        return max(-1.0, min(1.0, s / st.boundary_layer))

    def step(self, y, xhat, v, disturbance=None):
        law, st, p = self.law, self.law.settings, self.law.params
        if not self.started:
            u = np.zeros(2)
            u[1 - law.index] = law.fixed_input
            u[law.index] = xhat[7] if law.region == 2 else xhat[5]
            self.u = np.clip(u, law.lower, law.upper)
            self.started = True
        wd = self.wd.update(v)
        if law.region == 2:
            r = (p.optimal_tip_speed_ratio / p.rotor_radius) * wd
            r[0] = float(p.optimal_tip_speed_ratio * np.asarray(v, dtype=float)
                         / p.rotor_radius)
        else:
            r = np.zeros(5)
            r[0] = float(p.rated_rotor_speed)
        rates = wd[1:4] if st.wind_rate_terms else None
        d = disturbance if st.use_disturbance_estimate else None
        z, l3, a, us, y4 = self.nf.evaluate(xhat, v, self.u, d, self.qsmc, rates)
        lam = st.lam
        uc = float(self.u[law.index])
        e0, e1, e2 = y - r[0], z[1] - r[1], z[2] - r[2]
        S = e2 + 2.0 * lam * e1 + lam * lam * e0
        other = 1 - law.index
        model = {'a': float(a[law.index]), 'b': float(l3 + a[other] * us[other]),
                 'c': y4 if y4 is not None else 0.0}
        xh = [float(t) for t in xhat]
        inputs = {'a': np.array([y, xh[0], xh[4], xh[5], v]),
                  'b': np.array([y] + xh + [v]), 'c': np.array([y] + xh + [v] + [uc])}
        ups, phis = {}, {}
        for k in law.networks:
            if st.estimator == 'model':
                ups[k] = model[k]
                continue
            phi = ref_basis(law.networks[k], inputs[k])
            phis[k] = phi
            nn = float(self.weights[k] @ phi)
            if st.estimator == 'rbfnn':
                ups[k] = nn
            else:
                corr = law.output_scale[k] * nn
                if k == 'a':
                    lim = 0.5 * abs(model['a'])
                    corr = max(-lim, min(lim, corr))
                ups[k] = model[k] + corr
        if abs(ups['a']) < st.gain_floor:
            ups['a'] = math.copysign(st.gain_floor, ups['a']) if ups['a'] != 0.0 \
                else -st.gain_floor
        if self.qsmc:
            lam_bar, mu = st.lam_bar, law.mu
            e3 = ups['b'] + ups['a'] * uc - r[3]
            s_dot = e3 + 2.0 * lam * e2 + lam * lam * e1
            surface = s_dot + lam_bar * S
            u_r = -st.switching_gain * self.switch(surface) - st.reaching_gain * surface
            u_bar = (-ups['c'] + r[4] - mu * e3 - (lam * lam + 2.0 * lam_bar * lam) * e2
                     - lam_bar * lam * lam * e1 + u_r) / ups['a']
            raw = uc + law.period * u_bar
        else:
            surface = S
            u_r = -st.switching_gain * self.switch(S) - st.reaching_gain * S
            raw = (-ups['b'] + r[3] - 2.0 * lam * e2 - lam * lam * e1 + u_r) / ups['a']
        u = self.u.copy()
        u[law.index] = raw
        self.u = np.clip(u, law.lower, law.upper)
        for k, phi in phis.items():
            net = law.networks[k]
            self.weights[k] = ref_adapt(self.weights[k], phi, float(surface), law.period,
                                        net.eta, net.rho)
        diag = {'S': S, 'e': e0, 'u_c_unclipped': raw, 'upsilon_a': ups['a'],
                'upsilon_b': ups['b']}
        if self.qsmc:
            diag.update(S_bar=surface, u_bar=u_bar, upsilon_c=ups['c'])
        diag['saturated'] = bool(self.u[law.index] != raw)
        return (float(self.u[0]), float(self.u[1])), diag


class RefLti:
    """``LtiFilter.step`` as it was."""

    def __init__(self, f):
        self.f = f
        self.state = np.zeros_like(f.state)

    def step(self, e):
        f = self.f
        Ad, Bd, Cd, Dd = f.discrete
        u = float(Cd @ self.state + Dd * e)
        u_sat = min(max(u, f.lower), f.upper)
        new = Ad @ self.state + Bd * e
        mask = f.integrator_modes
        if f.anti_windup == 'clamp' and u_sat != u and np.any(mask):
            push = float(Cd[mask] @ (new[mask] - self.state[mask]))
            if push * (u - u_sat) > 0.0:
                new[mask] = self.state[mask]
        self.state = new
        return u_sat, u


# ======================================================================================
# Normal form (53)-(58), incl. the C_p partials (54)-(57)
# ======================================================================================
def random_states(rng, n):
    lo = np.array([0.05, 0.0, -0.01, -0.2, -0.2, 0.0, -10.0, 0.0])
    hi = np.array([2.5, 250.0, 0.01, 0.2, 0.2, 25.0, 10.0, 7.2e4])
    return rng.uniform(lo, hi, size=(n, 8))


@pytest.fixture(scope='module')
def ref_nf():
    return RefNormalForm(PARAMS)


def test_normal_form_kernels_match_the_lambdified_functions(ref_nf):
    nf = nfm.NormalForm(PARAMS)
    rng = np.random.default_rng(11)
    xs = random_states(rng, 3000)
    compared = 0
    for x in xs:
        v = rng.uniform(3.0, 25.0)
        u = (rng.uniform(0.0, 25.0), rng.uniform(0.0, 7.2e4))
        d = rng.standard_normal(8) * [1, 10, 1e-3, 1e-2, 1e-2, 1, 1, 1e3]
        w = rng.standard_normal(3)
        for dd, ww in ((None, None), (d, w)):
            t = nf.evaluate(x, v, u, dd, True, ww)
            z, l3, a, us, y4 = ref_nf.evaluate(x, v, u, dd, True, ww)
            assert same([*t.z, t.lf3h, *t.a, t.upsilon_c], [*z, l3, *a, y4])
            assert same(t.u, us)
            compared += 8
        assert same(nf.aero_partials(x, v), ref_nf.partials(x, v))
        compared += len(nfm.PARTIAL_ORDERS)
    # no relative wind (v <= x5) and a rotor below the guard
    x = xs[0].copy()
    x[0], x[4] = 0.0, 30.0
    assert same(nf.aero_partials(x, 25.0), ref_nf.partials(x, 25.0))
    assert compared > 100_000


def test_generated_kernels_py_func_equal_compiled():
    from vswt_controller import normal_form_generated as gen
    rng = np.random.default_rng(12)
    pw = np.array(POWERS)
    prm = np.array([float(getattr(PARAMS, n)) for n in nfm.PARAMETER_NAMES])
    for x in random_states(rng, 300):
        v = rng.uniform(3.0, 25.0)
        a, b = np.zeros(20), np.zeros(20)
        gen.aero_partials(x[0], x[4], x[5], v, prm[0], prm[1], pw, a)
        python_function(gen.aero_partials)(x[0], x[4], x[5], v, prm[0], prm[1], pw, b)
        assert same(a, b)
        w, u, d = rng.standard_normal(3), rng.uniform(0, 1e4, 2), rng.standard_normal(8)
        o1, o2 = np.zeros(5), np.zeros(5)
        gen.lie_terms(x, w, u, d, prm, a, pw, o1)
        python_function(gen.lie_terms)(x, w, u, d, prm, a, pw, o2)
        assert same(o1, o2)
        assert same(gen.upsilon_c(x, w, u, d, prm, a, pw),
                    python_function(gen.upsilon_c)(x, w, u, d, prm, a, pw))


@pytest.mark.slow
def test_the_committed_kernels_are_the_derivation():
    """``normal_form_generated.py`` is what :func:`kernel_source` writes today."""
    import inspect

    from vswt_controller import normal_form_generated as gen
    assert nfm.kernel_source() == inspect.getsource(gen)


# ======================================================================================
# RBFNN (20)-(21), (72) and the polynomial fit of the wind
# ======================================================================================
@pytest.mark.parametrize('dim,neurons,layout', [(5, 5, 'diagonal'), (10, 10, 'diagonal'),
                                                (11, 11, 'diagonal'), (11, 11, 'random'),
                                                (3, 7, 'random'), (17, 4, 'diagonal')])
def test_rbf_basis_output_and_adaptation(dim, neurons, layout):
    rng = np.random.default_rng(dim * 100 + neurons)
    settings = rbfnn.RbfSettings(layout=layout, width=0.7, seed=3)
    lo = rng.uniform(-5, 0, dim)
    net = rbfnn.RbfNetwork(lo, lo + rng.uniform(0.1, 10, dim), neurons, 0.001, settings)
    w = net.weights.copy()
    for _ in range(1000):
        z = lo + rng.uniform(-1, 12, dim)
        phi = net.basis(z)
        assert same(phi, ref_basis(net, z))
        assert same(net.output(phi=phi), float(net.weights @ phi))
        s_bar = float(rng.choice([0.0, 1.0, -1.0])) * 10 ** rng.uniform(-3, 4)
        for rho in (0.1, 0.0):
            net.rho = rho
            ref = ref_adapt(net.weights.copy(), phi, s_bar, 0.01, net.eta, rho)
            net.adapt(phi, s_bar, 0.01)
            assert same(net.weights, ref)
        out = np.empty(neurons)
        python_function(rbfnn.rbf_basis)(z, net._lower, net._inv_span, net.centres,
                                net._inv_two_psi2, out)
        assert same(out, phi)
        w1, w2 = w.copy(), w.copy()
        rbfnn.rbf_adapt(w1, phi, s_bar, 0.01, 0.001, 0.1)
        python_function(rbfnn.rbf_adapt)(w2, phi, s_bar, 0.01, 0.001, 0.1)
        assert same(w1, w2)


@pytest.mark.parametrize('period,window,degree', [(0.01, 0.5, 4), (0.01, 0.2, 2),
                                                  (0.02, 1.0, 6), (0.05, 0.05, 1)])
def test_polynomial_fit_of_the_wind(period, window, degree):
    rng = np.random.default_rng(int(degree * 10 + window * 100))
    new = smc.PolynomialDifferentiator(period, window, degree)
    ref = RefDifferentiator(period, window, degree)
    for k in range(600):
        v = 7.0 + 4.0 * math.sin(0.1 * k * period) + 0.3 * rng.standard_normal()
        assert same(new.update(v), ref.update(v))
    new.reset()
    ref._samples.clear()
    assert same(new.update(9.0), ref.update(9.0))


# ======================================================================================
# SMC (63) and QSMC (68): trajectories of the paper's cases
# ======================================================================================
def trajectory_case(kind, region, variant, uncertainty, steps=2000):
    """Run the kernel law and the reference side by side in closed loop; count values."""
    from vswt_plant.model import TurbineModel, Uncertainty
    files = variant_files(kind, variant, region)
    settings = settings_from_files(kind, files)
    law = (QsmcController if kind == 'qsmc' else smc.SmcController)(PARAMS, region, settings,
                                                                      0.01)
    ref = RefSliding((QsmcController if kind == 'qsmc' else smc.SmcController)(
        PARAMS, region, settings, 0.01))
    model = TurbineModel(PARAMS)
    unc = Uncertainty() if uncertainty else None
    mean, amp, freq = {2: (7.0, 4.0, 0.1), 3: (18.0, 7.0, 0.1)}[region]
    x = (np.array([1.26, 0, 0, 0, 0, 0, 0, 0.0]) if region == 2
         else np.array([1.26, 123.4, 0.001, 0, 0, 10.0, 0, 40680.0]))
    xhat0 = np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    compared = 0
    for k in range(steps):
        t = 0.01 * k
        v = mean + amp * math.sin(freq * t)
        xhat = x + (xhat0 - x) * math.exp(-t)
        d = model.uncertainty_term(x, t, unc) if unc is not None else None
        u = law.step(t, float(x[0]), xhat, v, d)
        u_ref, diag = ref.step(float(x[0]), xhat, v, d)
        assert same(u, u_ref), k
        assert law.diagnostics.keys() == diag.keys()
        keys = [n for n in diag if n != 'saturated']
        assert same([law.diagnostics[n] for n in keys], [diag[n] for n in keys]), k
        assert law.diagnostics['saturated'] == diag['saturated']
        for which, net in law.networks.items():
            assert same(net.weights, ref.weights[which]), (k, which)
            compared += net.weights.size
        compared += 2 + len(keys)
        for _ in range(4):          # the plant, explicit Euler sub-steps (any trajectory)
            x = x + 0.0025 * model.derivatives(t, x, np.array(u), v, unc)
    return compared


@pytest.mark.parametrize('kind', ['qsmc', 'smc'])
@pytest.mark.parametrize('region', [2, 3])
@pytest.mark.parametrize('uncertainty', [False, True])
def test_sliding_laws_on_the_paper_cases(kind, region, uncertainty):
    assert trajectory_case(kind, region, 'corrected', uncertainty) > 2000 * 20


@pytest.mark.parametrize('kind', ['qsmc', 'smc'])
@pytest.mark.parametrize('changes', [dict(estimator='model'), dict(estimator='rbfnn'),
                                     dict(switching='saturation', reaching_gain=2.0),
                                     dict(wind_rate_terms=False,
                                          use_disturbance_estimate=False)])
def test_sliding_laws_with_other_settings(kind, changes, monkeypatch):
    original = settings_from_files

    def patched(controller, files, overrides=None):
        return replace(original(controller, files, overrides), **changes)
    monkeypatch.setattr(sys.modules[__name__], 'settings_from_files', patched)
    law = QsmcController(PARAMS, 3, patched('qsmc', variant_files('qsmc', 'literal', 3)))
    assert all(getattr(law.settings, k) == v for k, v in changes.items())
    assert trajectory_case(kind, 3, 'literal', True, steps=400) > 0


def test_sliding_step_py_func_equals_compiled():
    law = QsmcController(PARAMS, 2)
    twin = QsmcController(PARAMS, 2)
    xhat = np.array([1.1, 110.0, 0.001, 0.01, 0.01, 2.0, 0.1, 2e4])
    law.start(xhat)
    twin.start(xhat)
    for k in range(50):
        v = 8.0 + math.sin(0.1 * k)
        args = []
        for c in (law, twin):
            nets = c.networks
            wd = c.wind_derivatives
            args.append((1.2, v, xhat, c._zeros, c.u, c.lower, c.upper, c._cfg, c.nf.prm,
                         c.nf.powers, wd.samples, wd.count, wd.offsets, wd.matrices,
                         nets['a'].packed, nets['a'].weights, nets['b'].packed,
                         nets['b'].weights, nets['c'].packed, nets['c'].weights,
                         c._scratch, c._out))
        smc.sliding_step(*args[0])
        python_function(smc.sliding_step)(*args[1])
        for a, b in zip(args[0], args[1], strict=False):
            if isinstance(a, np.ndarray):
                assert same(a, b)


# ======================================================================================
# QFT (86), PI (85), SWTC (84), open loop
# ======================================================================================
@pytest.mark.parametrize('region', [2, 3])
@pytest.mark.parametrize('anti_windup', ['clamp', 'none'])
@pytest.mark.parametrize('error', list(qft.ERROR_CONVENTIONS))
def test_qft_filter(region, anti_windup, error):
    law = qft.QftController(PARAMS, region, 0.01,
                            qft.QftParameters(anti_windup=anti_windup, error=error))
    ref = RefLti(law.filter)
    rng = np.random.default_rng(region)
    for k in range(3000):
        w = 1.26 + 0.2 * math.sin(0.004 * k) + 0.01 * rng.standard_normal()
        e = law.error(w, 8.0 + 3.0 * math.sin(0.002 * k))
        u_sat = law.filter.step(e)
        r_sat, r_u = ref.step(e)
        assert same([u_sat, law.filter.last_unsaturated], [r_sat, r_u])
        assert same(law.filter.state, ref.state)
    f = law.filter
    s1, s2 = f.state.copy(), f.state.copy()
    o1, o2 = np.zeros(2), np.zeros(2)
    Ad, Bd, Cd, Dd = f.discrete
    for fn, s, o in ((qft.lti_step, s1, o1), (python_function(qft.lti_step), s2, o2)):
        fn(0.3, Ad, Bd, Cd, Dd, f.lower, f.upper, True, f._modes, s, np.zeros(s.size),
           np.zeros(2 * f._modes.size), o)
    assert same(s1, s2) and same(o1, o2)


@pytest.mark.parametrize('anti_windup', ['clamp', 'none'])
@pytest.mark.parametrize('units', ['deg', 'rad'])
def test_pi_law(anti_windup, units):
    prm = pi.PiParameters(anti_windup=anti_windup, output_units=units,
                          error='reference_minus_measured')
    law = pi.PiController(PARAMS, 0.01, prm)
    integral = prm.initial_integral
    p = PARAMS
    rng = np.random.default_rng(1)
    for k in range(5000):
        w = 1.26 + 0.3 * math.sin(0.003 * k) + 0.01 * rng.standard_normal()
        e = law.error(w)
        u = law.scale * (prm.kp * e + prm.ki * integral)          # the replaced lines
        u_sat = min(max(u, p.min_pitch_deg), p.max_pitch_deg)
        step = law.period * e
        hold = (prm.anti_windup == 'clamp' and u_sat != u
                and (law.scale * prm.ki * step) * (u - u_sat) > 0.0)
        if not hold:
            integral += step
        assert same(law.pitch_demand(w), u_sat)
        assert same([law.integral, law.last_unsaturated_deg], [integral, u])
        args = (e, integral, law.scale, prm.kp, prm.ki, 0.0, 25.0, 0.01, True)
        assert same(pi.pi_law(*args), python_function(pi.pi_law)(*args))


@pytest.mark.parametrize('side', ['generator', 'rotor'])
def test_swtc_law(side):
    s = swtc.SwtcParameters(torque_side=side, drivetrain_damping=10.0, efficiency=0.95)
    rng = np.random.default_rng(4)
    for w in rng.uniform(-0.5, 3.0, 5000):
        for sat in (True, False):
            ww = np.asarray(w, dtype=float)                        # the replaced lines
            t = (swtc.optimal_gain(PARAMS, s) * ww * ww - s.drivetrain_damping * ww) \
                / s.efficiency
            if side == 'generator':
                t = t / PARAMS.gear_ratio
            if sat:
                t = np.clip(t, -PARAMS.max_generator_torque, PARAMS.max_generator_torque)
            assert same(swtc.swtc_torque(float(w), PARAMS, s, sat), float(t))
            args = (float(w), 2.0e6, 10.0, 0.95, 97.0, sat, 7e4)
            assert same(swtc.swtc_law(*args), python_function(swtc.swtc_law)(*args))


def test_open_loop_sinusoid():
    s = openloop.Sinusoid(0.3, 0.5, 0.5, 0.1)
    for t in np.random.default_rng(2).uniform(0, 600, 5000):
        want = s.offset + s.amplitude * math.sin(s.frequency * t + s.phase)
        assert same(s(t), want)
        assert same(openloop.sinusoid(t, 0.3, 0.5, 0.5, 0.1),
                    python_function(openloop.sinusoid)(t, 0.3, 0.5, 0.5, 0.1))

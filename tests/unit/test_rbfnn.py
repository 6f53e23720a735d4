"""RBF network of eqs (20)-(21) and its adaptation law (72)."""

import math

import numpy as np
import pytest

from vswt_controller.rbfnn import RbfNetwork, RbfSettings


def network(n=10, d=10, eta=0.001, **settings):
    return RbfNetwork(np.zeros(d), np.ones(d) * 2.0, n, eta, RbfSettings(**settings))


def test_gaussian_basis_of_eq_21():
    net = network(n=5, d=3, width=0.7)
    z = np.array([0.3, 1.1, 1.9])
    zs = z / 2.0
    psi = 0.7 * math.sqrt(3)
    expected = [math.exp(-np.sum((zs - c) ** 2) / (2 * psi ** 2)) for c in net.centres]
    assert net.basis(z) == pytest.approx(expected, rel=1e-14)
    # diagonal layout: centre i at i/(n-1) of every scaled range; phi_i = 1 there
    assert net.centres[:, 0] == pytest.approx([0, 0.25, 0.5, 0.75, 1.0])
    assert net.basis(np.full(3, 1.0))[2] == pytest.approx(1.0)
    assert net.output(z) == pytest.approx(float(net.weights @ net.basis(z)))


def test_initial_weights_are_seeded_choices_of_0_1_and_0_2():
    a, b, c = network(seed=4), network(seed=4), network(seed=5)
    assert set(np.unique(a.weights)) <= {0.1, 0.2}
    assert np.array_equal(a.weights, b.weights)
    assert not np.array_equal(a.weights, c.weights)
    r1, r2 = network(layout='random', seed=1), network(layout='random', seed=1)
    assert np.array_equal(r1.centres, r2.centres)
    assert np.all((r1.centres >= 0) & (r1.centres <= 1))


def test_exact_step_matches_the_continuous_law():
    """One held step of (72) = the ODE integrated finely with phi and S̄ held."""
    net = network(eta=0.05, rho=0.1)
    phi = net.basis(np.linspace(0.1, 1.9, 10))
    w0 = net.weights.copy()
    s_bar, dt = 37.0, 0.3
    net.adapt(phi, s_bar, dt)
    w = w0.copy()
    n = 20000
    for _ in range(n):
        w = w + (dt / n) * (0.05 * phi * s_bar - 0.1 * 0.05 * abs(s_bar) * w)
    assert net.weights == pytest.approx(w, rel=1e-4)
    net.adapt(phi, 0.0, dt)            # S̄ = 0: no change
    assert net.weights == pytest.approx(w, rel=1e-4)


@pytest.mark.slow
def test_weights_stay_bounded_under_persistent_excitation():
    """3e4 steps of random, persistent S̄ (up to 1e6) and inputs: ||Ŵ|| <= max(||Ŵ0||, √n/ρ)."""
    rng = np.random.default_rng(0)
    for rho, eta in ((0.1, 0.001), (0.1, 1.0), (0.5, 10.0)):
        net = network(eta=eta, rho=rho)
        bound = net.weight_bound()
        assert bound == pytest.approx(max(np.linalg.norm(net.initial_weights),
                                          math.sqrt(10) / rho))
        peak = 0.0
        z = rng.uniform(-1, 3, size=(2000, 10))
        s = rng.choice([-1.0, 1.0], 2000) * 10 ** rng.uniform(-3, 6, 2000)
        for k in range(30_000):
            i = k % 2000
            net.adapt(net.basis(z[i]), s[i] + 1.0, 0.01)   # biased: persistent sign
            if k % 100 == 0:
                peak = max(peak, float(np.linalg.norm(net.weights)))
        peak = max(peak, float(np.linalg.norm(net.weights)))
        assert peak <= bound * (1 + 1e-12)
        assert peak > 2 * np.linalg.norm(net.initial_weights)   # the law did move them


def test_constant_surface_drives_weights_to_phi_over_rho():
    net = network(eta=1.0, rho=0.1)
    phi = net.basis(np.full(10, 1.0))
    for _ in range(20000):
        net.adapt(phi, 50.0, 0.01)
    assert net.weights == pytest.approx(phi / 0.1, rel=1e-9)
    for _ in range(20000):
        net.adapt(phi, -50.0, 0.01)
    assert net.weights == pytest.approx(-phi / 0.1, rel=1e-9)


def test_without_damping_the_weights_drift():
    """rho = 0 (no sigma-like term): plain gradient, the same excitation grows Ŵ unboundedly."""
    net = network(eta=1.0, rho=0.0)
    phi = net.basis(np.full(10, 1.0))
    assert math.isinf(net.weight_bound())
    for _ in range(10000):
        net.adapt(phi, 50.0, 0.01)
    assert np.linalg.norm(net.weights) > 10 * math.sqrt(10) / 0.1


@pytest.mark.parametrize('kwargs', [dict(width=0.0), dict(layout='grid'), dict(rho=-1.0),
                                    dict(initial_weights=())])
def test_bad_settings_are_rejected(kwargs):
    with pytest.raises(ValueError):
        RbfSettings(**kwargs)


def test_bad_network_arguments_are_rejected():
    with pytest.raises(ValueError):
        RbfNetwork([0, 0], [1, 0], 3, 0.1)
    with pytest.raises(ValueError):
        RbfNetwork([0], [1], 0, 0.1)
    net = RbfNetwork([0], [1], 2, 0.1)
    with pytest.raises(ValueError):
        net.basis([1.0, 2.0])
    with pytest.raises(ValueError):
        net.adapt(net.basis([0.5]), float('nan'), 0.01)

r"""Gaussian radial basis function network, eqs (20)-(21), with the adaptation law (72).

.. math::

    F(z) = \hat W^T \phi(z), \qquad
    \phi_i(z) = \exp\left(-\frac{\|\tilde z - c_i\|^2}{2 \psi_i^2}\right), \qquad
    \dot{\hat W} = \eta\, \phi\, \bar S - \rho\, \eta\, \|\bar S\|\, \hat W ,

where ``z̃`` is the input scaled to the unit box by the nominal input ranges
(the inputs of the controllers mix rad/s, m/s, deg and N m, so a Euclidean
distance in raw units would be meaningless).

Where the centres and widths sit (the paper does not say)
---------------------------------------------------------
* ``layout='diagonal'`` (default): centre i of n sits at ``i / (n - 1)`` in every
  scaled input, i.e. evenly along the diagonal of the unit box, from the low to
  the high end of every range at once; deterministic.
* ``layout='random'``: centres uniform in the unit box, from ``seed``.
* every width is ``psi = width * sqrt(d)`` for d inputs, so ``width`` is the
  RMS per-input distance (in range units) at which a basis function has
  fallen to ``exp(-1/2)``; the default 1 makes every basis function cover the
  whole range (the networks are small: 5, 10 and 11 neurons).

Initial weights ("selected randomly 0.1 or 0.2")
------------------------------------------------
Each weight is drawn with equal probability from ``initial_weights`` (default
``(0.1, 0.2)``) by ``numpy.random.default_rng(seed)``: reproducible.

Discretisation of (72)
----------------------
Over one control period the law is integrated exactly with phi and S̄ held:
with ``a = rho eta |S̄|`` it is ``Ŵ <- W∞ + (Ŵ - W∞) exp(-a T)``,
``W∞ = phi sgn(S̄) / rho``, a convex combination of Ŵ and W∞.  Since
``0 < phi_i <= 1``, ``||W∞|| <= sqrt(n) / rho``, hence for every input
sequence and every S̄ (however large)

.. math::

    \|\hat W(t)\| \le \max(\|\hat W(0)\|,\ \sqrt{n} / \rho)

(the continuous-time bound of (72), kept exactly by the discretisation; an
explicit Euler step would overshoot once ``a T > 1``).  With ``rho = 0`` the
law is the plain gradient ``Ŵ <- Ŵ + eta phi S̄ T`` and the weights are not
bounded.

"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vswt_common.config import ConfigError
from vswt_common.jit import kernel
from vswt_common.parameters import check_fields, param

from ._blas import dot

__all__ = ['RbfNetwork', 'RbfSettings', 'LAYOUTS', 'rbf_basis', 'rbf_adapt']


@kernel
def _square(i, j, z, lower, inv_span, centres):
    """``(z̃_j - c_ij)^2``, ``z̃_j = (z_j - lower_j) * inv_span_j``."""
    t = (z[j] - lower[j]) * inv_span[j] - centres[i, j]
    return t * t


@kernel
def _sum_of_squares(i, z, lower, inv_span, centres):
    """``sum_j (z̃_j - c_ij)^2`` in numpy's einsum order (two lanes, blocks of eight).

    numpy's ``einsum('ij,ij->i')`` sums a contiguous row in two SIMD lanes (lane l takes
    the elements j = l mod 2), four pairs per block of eight added newest-last, then the
    rest pair by pair, then lane 0 + lane 1 (products and sums rounded separately, no
    fused multiply-add).
    """
    dim = centres.shape[1]
    acc0 = 0.0
    acc1 = 0.0
    j = 0
    while dim - j >= 8:
        acc0 = _square(i, j, z, lower, inv_span, centres) + (
            _square(i, j + 2, z, lower, inv_span, centres) + (
                _square(i, j + 4, z, lower, inv_span, centres) + (
                    _square(i, j + 6, z, lower, inv_span, centres) + acc0)))
        acc1 = _square(i, j + 1, z, lower, inv_span, centres) + (
            _square(i, j + 3, z, lower, inv_span, centres) + (
                _square(i, j + 5, z, lower, inv_span, centres) + (
                    _square(i, j + 7, z, lower, inv_span, centres) + acc1)))
        j += 8
    while j < dim:
        acc0 = _square(i, j, z, lower, inv_span, centres) + acc0
        if j + 1 < dim:
            acc1 = _square(i, j + 1, z, lower, inv_span, centres) + acc1
        j += 2
    return 0.0 + (acc0 + acc1)


@kernel
def rbf_basis(z, lower, inv_span, centres, inv_two_psi2, phi):
    """Gaussian basis of eq. (21) into ``phi``: ``exp(-||z̃ - c_i||^2 / (2 psi_i^2))``.

    ``z̃ = (z - lower) * inv_span`` (the unit box of the nominal ranges).
    """
    for i in range(centres.shape[0]):
        phi[i] = math.exp(-_sum_of_squares(i, z, lower, inv_span, centres)
                          * inv_two_psi2[i])


@kernel
def rbf_adapt(weights, phi, s_bar, dt, eta, rho):
    """Advance ``weights`` in place over ``dt`` by eq. (72), phi and S̄ held (exact step).

    Returns False (weights untouched) if ``s_bar`` is not finite.
    """
    if not math.isfinite(s_bar):
        return False
    if s_bar == 0.0 or dt <= 0.0 or eta == 0.0:
        return True
    if rho == 0.0:
        gain = eta * dt * s_bar
        for i in range(weights.shape[0]):
            weights[i] = weights[i] + gain * phi[i]
        return True
    sign = math.copysign(1.0, s_bar) / rho
    decay = math.exp(-rho * eta * abs(s_bar) * dt)
    for i in range(weights.shape[0]):
        target = phi[i] * sign
        weights[i] = target + (weights[i] - target) * decay
    return True


@kernel
def rbf_output(weights, phi):
    """``Ŵ^T phi``, eq. (20) (numpy's dot: the same BLAS)."""
    return dot(weights, phi)

LAYOUTS = ('diagonal', 'random')


@dataclass(frozen=True)
class RbfSettings:
    """Shape and learning settings shared by the networks of one controller.

    Each field is a ROS parameter ``rbfnn.<field>`` of the sliding-mode nodes (nested in
    :class:`~vswt_controller.smc.SmcParameters`); its doc, unit and range are given by
    :func:`~vswt_common.parameters.param` (the one definition). Widths are in scaled
    units, the inputs scaled to their nominal ranges (module notes).
    """

    rho: float = param(0.1, 'damping coefficient rho of the adaptation law (72)', minimum=0.0)
    width: float = param(
        1.0, 'RBF width factor: psi = width sqrt(number of inputs), inputs scaled to their '
        'nominal ranges (eq. 21)', minimum=0.0, exclusive_minimum=True)
    layout: str = param(
        'diagonal', 'where the RBF centres sit: "diagonal" = evenly along the diagonal of the '
        'scaled input box, "random" = uniform in it', choices=LAYOUTS)
    seed: int = param(0, 'seed of the initial weights (and random centres)', minimum=0)
    initial_weights: tuple = param(
        (0.1, 0.2), 'each initial weight is drawn from these values with equal probability '
        '(paper: "randomly 0.1 or 0.2")')

    def __post_init__(self):
        check_fields(self, 'sliding-mode law', prefix='rbfnn.')
        if not self.initial_weights:
            raise ConfigError('sliding-mode law: rbfnn.initial_weights = () is invalid: give '
                              'one or more values, e.g. [0.1, 0.2]')


class RbfNetwork:
    """One Gaussian RBF network ``Ŵ^T phi(z)`` (eqs 20-21) adapted by eq. (72).

    Parameters
    ----------
    lower, upper : array_like, shape (d,)
        Nominal range of each input; inputs are scaled to ``(z - lower) /
        (upper - lower)`` (values outside the range are allowed).
    n_neurons : int
        Number of radial centres h of eq. (20) (>= 1).
    eta : float
        Learning rate eta of eq. (72) (>= 0).
    settings : RbfSettings, optional
        Widths, layout, seed, initial weights and rho.
    name : str, optional
        Label used in messages.

    Attributes
    ----------
    centres : ndarray, shape (n, d)
        Centres c_i in scaled units.
    psi : ndarray, shape (n,)
        Widths psi_i in scaled units.
    weights : ndarray, shape (n,)
        Current weight estimate Ŵ.
    initial_weights : ndarray, shape (n,)
        Ŵ(0).
    """

    def __init__(self, lower, upper, n_neurons, eta, settings=None, name='rbfnn'):
        self.settings = s = RbfSettings() if settings is None else settings
        self.name = name
        lower = np.asarray(lower, dtype=float).reshape(-1)
        upper = np.asarray(upper, dtype=float).reshape(-1)
        if lower.shape != upper.shape or not np.all(upper > lower):
            raise ValueError(f'{name}: every input range must have upper > lower')
        if int(n_neurons) != n_neurons or n_neurons < 1:
            raise ValueError(f'{name}: n_neurons = {n_neurons!r} must be a positive integer')
        if not (math.isfinite(eta) and eta >= 0.0):
            raise ValueError(f'{name}: eta = {eta!r} must be >= 0')
        n, dim = int(n_neurons), lower.size
        self.n_inputs = dim
        self.eta = float(eta)
        self.rho = float(s.rho)
        self._lower = lower
        self._inv_span = 1.0 / (upper - lower)
        rng = np.random.default_rng(s.seed)
        if s.layout == 'diagonal':
            pos = np.linspace(0.0, 1.0, n) if n > 1 else np.array([0.5])
            self.centres = np.repeat(pos[:, None], dim, axis=1)
        else:
            self.centres = rng.uniform(0.0, 1.0, size=(n, dim))
        self.psi = np.full(n, s.width * math.sqrt(dim))
        self._inv_two_psi2 = 1.0 / (2.0 * self.psi ** 2)
        self.initial_weights = rng.choice(np.array(s.initial_weights), size=n)
        self.weights = self.initial_weights.copy()
        self.centres = np.ascontiguousarray(self.centres)
        #: The network as one array for the controllers' kernels (see :meth:`packed`).
        self.packed = np.concatenate([self._lower, self._inv_span, self._inv_two_psi2,
                                      self.centres.reshape(-1)])

    @property
    def n_neurons(self) -> int:
        """Number of neurons (centres)."""
        return self.centres.shape[0]

    def weight_bound(self) -> float:
        """Return the bound ``max(||Ŵ(0)||, sqrt(n)/rho)`` law (72) keeps (inf if rho = 0)."""
        if self.rho == 0.0:
            return math.inf
        return max(float(np.linalg.norm(self.initial_weights)),
                   math.sqrt(self.n_neurons) / self.rho)

    def basis(self, z) -> np.ndarray:
        """Gaussian basis phi(z) of eq. (21), shape (n,), each in (0, 1]."""
        z = np.asarray(z, dtype=float).reshape(-1)
        if z.size != self.n_inputs:
            raise ValueError(f'{self.name}: expected {self.n_inputs} inputs, got {z.size}')
        phi = np.empty(self.n_neurons)
        rbf_basis(z, self._lower, self._inv_span, self.centres, self._inv_two_psi2, phi)
        return phi

    def output(self, z=None, phi=None) -> float:
        """``Ŵ^T phi(z)``, eq. (20) (give `phi` to reuse a basis already computed)."""
        if phi is None:
            phi = self.basis(z)
        return float(rbf_output(self.weights, np.ascontiguousarray(phi, dtype=float)))

    def adapt(self, phi, s_bar: float, dt: float) -> None:
        """Advance Ŵ over `dt` by eq. (72) with `phi` and `s_bar` held (exact step).

        Parameters
        ----------
        phi : ndarray, shape (n,)
            Basis at the current input.
        s_bar : float
            The sliding variable driving the adaptation (S̄ of eq. 65 for
            QSMC, S of eq. 59 for SMC).
        dt : float
            Time step [s] (>= 0).
        """
        s_bar = float(s_bar)
        if not math.isfinite(s_bar):
            raise ValueError(f'{self.name}: sliding variable is not finite ({s_bar})')
        rbf_adapt(self.weights, np.ascontiguousarray(phi, dtype=float), s_bar, float(dt),
                  self.eta, self.rho)

    def reset(self) -> None:
        """Back to the initial weights (in place: the controllers' kernels hold them)."""
        self.weights[:] = self.initial_weights

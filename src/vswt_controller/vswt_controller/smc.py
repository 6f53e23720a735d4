r"""Sliding mode controller (SMC) of eqs (59)-(64), and what it shares with QSMC.

With the tracking error ``e = Z1 - Z1d`` of the rotor speed and the sliding surface

.. math::

    S = \ddot e + 2\lambda \dot e + \lambda^2 e                       \quad (59)

the law (63) is

.. math::

    u_c = \hat\Upsilon_a^{-1}\left[-\hat\Upsilon_b + \dddot Z_{1d}
          - 2\lambda(\hat Z_3 - \ddot Z_{1d}) - \lambda^2(\hat Z_2 - \dot Z_{1d})
          + u_r\right], \qquad u_r = -K_r\,\mathrm{sgn}(S),

so that ``Ṡ = Υ̃_b + Υ̃_a u_c + u_r`` (64).  (Eqs 61-62 print ``Ż̂3``, ``Ż̂2``
where the derivation gives ``Ẑ3``, ``Ẑ2``, and eq. 60 prints ``ë`` for the
third derivative; the law here follows the derivation.)  Region II controls
``u_c = T_g,ref`` with ``θ_ref = 0``; Region III controls ``u_c = θ_ref`` with
``T_g,ref = P_e,nom/ω_g,nom = 40680.17 N m``.

Choices the paper leaves open (each a parameter, see ``docs/controllers_sliding.md``)
-----------------------------------------------------------------------------------
* **Errors.** ``e`` uses the measured rotor speed; ``ė = Ẑ2 - Ż1d`` and
  ``ë = Ẑ3 - Z̈1d`` use the normal form (:mod:`.normal_form`) of the state
  estimate, with the disturbance estimate added to the vector field.
* **Υ estimates.** ``estimator='model_rbfnn'`` (default): the model value from
  the estimate plus an RBFNN correction, ``Υ̂ = Υ(x̂) + s Ŵ^T φ``, with the
  output scales ``s`` set so that the largest correction the bounded weights
  of (72) allow, summed over the networks and seen through the factor each
  estimate has in the sliding dynamics, is ``authority`` times the switching
  gain (the correction of Υ̂_a is also held within ±|Υ_a|/2, so it can never
  flip its sign); ``'model'``: no network; ``'rbfnn'``: eq. (71) literally,
  ``Υ̂ = Ŵ^T φ`` (no model).  The networks adapt by (72) driven by S (SMC) or
  S̄ (QSMC), as printed (no u_c in the law of Ŵ_a).
* **sgn.** ``switching='sign'`` samples sgn(S) at the control instants and
  holds it over the period; ``'saturation'`` uses sat(S / boundary_layer).
* **Reaching.** ``reaching_gain`` k adds ``-k S`` to the switching term
  (0 in the paper: S reaches 0 at the constant rate K_r only).
* **Actuator limits.** The command is clipped to ``0 <= θ_ref <= 25 deg``,
  ``|T_g,ref| <= 7.12656e4 N m``.
* **Reference and wind derivatives.** The node sees the wind only as samples;
  the derivatives of the wind, and so of ``Z1d = λ_opt v / R``, are those of a
  least-squares polynomial fit over the last ``reference_window`` seconds
  (:class:`PolynomialDifferentiator`).  With ``wind_rate_terms`` the wind's
  derivatives also enter Z3, b̄ and Υ_c (the paper's Lie derivatives hold the
  wind constant).
* **SMC gains.** The paper gives none for SMC; the defaults are the QSMC's
  ``λ`` and ``K̄_r`` of each region (λ = 50, K_r = 15 in Region II; 80, 81 in III).

"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from vswt_common.jit import kernel
from vswt_common.parameters import check_fields, nested, param
from vswt_common.reference import rated_rotor_speed

from ._blas import gemv
from .normal_form import NormalForm, normal_form_kernel, region_input_index
from .rbfnn import RbfNetwork, RbfSettings, rbf_adapt, rbf_basis, rbf_output

__all__ = ['PolynomialDifferentiator', 'SlidingParameters', 'SmcParameters', 'SmcController',
           'SlidingBase', 'ESTIMATORS', 'SWITCHINGS', 'rbf_input_ranges', 'rbf_inputs']

ESTIMATORS = ('model_rbfnn', 'model', 'rbfnn')
SWITCHINGS = ('sign', 'saturation')


class PolynomialDifferentiator:
    """Derivatives of a sampled signal from a causal least-squares polynomial fit.

    At each sample the last ``window`` seconds of samples are fitted with a
    polynomial of degree ``degree`` in time and the fit's derivatives at the
    newest sample are returned.  Exact for polynomials up to that degree; for
    the paper's wind ``4 sin(0.1 t) + 7`` (window 0.5 s, degree 4) the first
    derivative is accurate to about 1e-11 relative.  Until the window has
    filled, fewer samples (and a lower degree) are used; a single sample gives
    zero derivatives.

    Parameters
    ----------
    period : float
        Sample period [s].
    window : float
        Fit window [s] (at least one period).
    degree : int
        Polynomial degree (1..6).
    order : int, optional
        Highest derivative returned (default 4).
    """

    def __init__(self, period: float, window: float = 0.5, degree: int = 4, order: int = 4):
        if not period > 0.0:
            raise ValueError(f'period = {period!r} must be > 0')
        if not 1 <= int(degree) <= 6:
            raise ValueError(f'reference degree = {degree!r} must be in 1..6')
        self.period = float(period)
        self.n = max(2, int(round(window / period)) + 1)
        self.degree = int(degree)
        self.order = int(order)
        # the fit of k samples (k = 2..n) as one (order+1, k) matrix each, flat, from
        # offsets[k]; the samples newest last, count = how many are held
        sizes = [0, 0] + [(self.order + 1) * k for k in range(2, self.n + 1)]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        self.matrices = np.concatenate([self._matrix(k).reshape(-1)
                                        for k in range(2, self.n + 1)])
        self.samples = np.zeros(self.n)
        self.count = np.zeros(1, dtype=np.int64)

    def _matrix(self, n: int) -> np.ndarray:
        deg = min(self.degree, n - 1)
        span = (n - 1) * self.period
        tau = (np.arange(n) - (n - 1)) / (n - 1)          # in [-1, 0], newest last
        vander = np.vander(tau, deg + 1, increasing=True)
        coef = np.linalg.pinv(vander)                     # (deg+1, n)
        m = np.zeros((self.order + 1, n))
        for j in range(min(deg, self.order) + 1):
            m[j] = coef[j] * math.factorial(j) / span ** j
        return m

    def update(self, value: float) -> np.ndarray:
        """Add the newest sample; return ``[y, y', y'', ...]`` up to ``order``."""
        out = np.empty(self.order + 1)
        differentiate(float(value), self.samples, self.count, self.offsets, self.matrices,
                      out)
        return out

    def reset(self) -> None:
        """Forget the stored samples."""
        self.count[0] = 0


@kernel
def differentiate(value, samples, count, offsets, matrices, out):
    """Add a sample to the window and put the fit's ``[y, y', ...]`` into ``out``.

    ``samples`` holds ``count[0]`` samples, newest last (the oldest dropped once the
    window of ``samples.size`` is full); the fit of k samples is the (order+1, k) matrix
    at ``matrices[offsets[k]:]`` times them (numpy's ``@``: the same BLAS).
    """
    n = samples.shape[0]
    k = count[0]
    if k < n:
        samples[k] = value
        k += 1
        count[0] = k
    else:
        for i in range(n - 1):
            samples[i] = samples[i + 1]
        samples[n - 1] = value
    if k == 1:
        out[:] = 0.0
        out[0] = samples[0]
        return
    rows = out.shape[0]
    gemv(matrices[offsets[k]:offsets[k] + rows * k].reshape((rows, k)), samples[:k], out)
    out[0] = samples[k - 1]       # the value itself is not smoothed


def rbf_input_ranges(params, region: int) -> dict:
    """Nominal ranges that scale the RBFNN inputs (see :func:`rbf_inputs`)."""
    uc = (0.0, params.max_generator_torque) if region == 2 else (params.min_pitch_deg,
                                                                 params.max_pitch_deg)
    return {
        'x1': (0.0, 2.0), 'xh1': (0.0, 2.0), 'xh2': (0.0, 2.0 * params.gear_ratio),
        'xh3': (0.0, 0.01), 'xh4': (0.0, 0.1), 'xh5': (-0.1, 0.1),
        'xh6': (params.min_pitch_deg, params.max_pitch_deg), 'xh7': (-10.0, 10.0),
        'xh8': (0.0, params.max_generator_torque), 'v': (3.0, 25.0), 'uc': uc,
    }


#: The paper's input sets of RBFNN-1, -2, -3 (x1 measured, xh = estimates).
RBF_INPUT_NAMES = {
    'a': ('x1', 'xh1', 'xh5', 'xh6', 'v'),
    'b': ('x1', 'xh1', 'xh2', 'xh3', 'xh4', 'xh5', 'xh6', 'xh7', 'xh8', 'v'),
    'c': ('x1', 'xh1', 'xh2', 'xh3', 'xh4', 'xh5', 'xh6', 'xh7', 'xh8', 'v', 'uc'),
}


def rbf_inputs(which: str, y: float, xhat, v: float, uc: float) -> np.ndarray:
    """Input vector of RBFNN ``which`` ('a', 'b' or 'c') in the paper's order."""
    xh = [float(s) for s in xhat]
    if which == 'a':
        return np.array([y, xh[0], xh[4], xh[5], v])
    base = [y] + xh + [v]
    if which == 'b':
        return np.array(base)
    return np.array(base + [uc])


@dataclass(frozen=True)
class SlidingParameters:
    """Settings SMC (63) and QSMC (68) share (names as the ROS parameters of the nodes).

    Each field is a ROS parameter of the ``smc`` and ``qsmc`` nodes (``lam`` is
    ``lambda``, ``eta_a`` is ``rbfnn.eta_a``, ``rbf`` holds ``rbfnn.width`` ...); its doc,
    unit and range are given by :func:`~vswt_common.parameters.param` (the one
    definition). ``PARAM_TEXT`` of the subclass names the switched variable in the docs.
    Use :class:`SmcParameters` or :class:`~vswt_controller.qsmc.QsmcParameters`; this
    base has no ``switching_gain``.
    """

    lam: float = param(
        50.0, 'lambda of the sliding surface S = e\'\' + 2 lambda e\' + lambda^2 e, eq. (59) '
        '(paper: 50 in Region II, 80 in Region III)', unit='1/s', minimum=0.0,
        exclusive_minimum=True, name='lambda')
    switching: str = param(
        'sign', 'realisation of sgn({surface}): "sign" sampled at the control instants and '
        'held over the period, "saturation" = sat({surface} / boundary_layer)',
        choices=SWITCHINGS)
    boundary_layer: float = param(
        1.0, 'width of sat({surface} / boundary_layer) when switching = "saturation"',
        unit='{surface_units}', minimum=0.0, exclusive_minimum=True)
    reaching_gain: float = param(
        0.0, 'k of a proportional reaching term -k {surface} added to the switching term '
        '(0 = the paper: {surface} reaches 0 only at the constant rate of the switching '
        'gain)', unit='1/s', minimum=0.0)
    estimator: str = param(
        'model_rbfnn', 'how the Upsilon estimates are formed: "model_rbfnn" = normal form of '
        'the state estimate + RBFNN correction, "model" = normal form only, "rbfnn" = RBFNN '
        'only, eq. (71) literally', choices=ESTIMATORS)
    use_disturbance_estimate: bool = param(
        True, 'add the NFDO estimate of T_Fd (eq. 41) to the vector field the normal form '
        'is computed from')
    wind_rate_terms: bool = param(
        True, 'include the time derivatives of the wind (from its samples) in Z3, b_bar and '
        'Upsilon_c; false = the Lie derivatives of eq. (53), with v_w held constant as the '
        'paper derives them')
    rbf: RbfSettings = nested(RbfSettings, 'rbfnn')
    authority: float = param(
        0.5, 'largest total RBFNN correction of the sliding dynamics (weights at the bound '
        'of (72)) as a fraction of the switching gain, shared equally by the {networks} '
        'networks; sets their output scales (not used by estimator = "rbfnn")',
        minimum=0.0, name='rbfnn.authority')
    reference_window: float = param(
        0.5, 'window of the least-squares polynomial fit that gives the derivatives of the '
        'sampled reference', unit='s', minimum=0.0, exclusive_minimum=True,
        name='reference.window')
    reference_degree: int = param(4, 'degree of that polynomial fit', minimum=1, maximum=6,
                                  name='reference.degree')
    gain_floor: float = param(
        1e-9, 'smallest |Upsilon_a| the law divides by (its sign kept): a numerical guard',
        minimum=0.0, exclusive_minimum=True)
    eta_a: float = param(0.001, 'learning rate of RBFNN-1 (Upsilon_a) in eq. (72) (paper: '
                         '0.001)', minimum=0.0, name='rbfnn.eta_a')
    neurons_a: int = param(5, 'neurons of RBFNN-1 (Upsilon_a) (paper: 5)', minimum=1,
                           maximum=1000, name='rbfnn.neurons_a')
    eta_b: float = param(0.001, 'learning rate of RBFNN-2 (Upsilon_b) in eq. (72) (paper: '
                         '0.001)', minimum=0.0, name='rbfnn.eta_b')
    neurons_b: int = param(10, 'neurons of RBFNN-2 (Upsilon_b) (paper: 10)', minimum=1,
                           maximum=1000, name='rbfnn.neurons_b')

    #: Start of the error messages: the node's name (set by the subclasses).
    NODE = 'sliding-mode law'

    def __post_init__(self):
        check_fields(self, self.NODE)


@dataclass(frozen=True)
class SmcParameters(SlidingParameters):
    """Settings of the SMC law (63): :class:`SlidingParameters` plus K_r."""

    PARAM_TEXT = {'surface': 'S', 'surface_units': 'rad/s^3', 'networks': 2}
    NODE = 'smc'

    switching_gain: float = param(
        15.0, 'K_r of u_r = -K_r sgn(S), eq. (63); the paper gives none for SMC: the QSMC '
        'value of the region (15 in Region II, 81 in III)', unit='rad/s^4', minimum=0.0,
        exclusive_minimum=True)

# --------------------------------------------------------------------------------------
# The per-step law of SMC (63) and QSMC (68) as one kernel
# --------------------------------------------------------------------------------------
#: Slots of the settings array ``cfg`` of :func:`sliding_step` (C_ETA, C_RHO, C_SCALE:
#: three each, networks a, b, c).
(C_LAW, C_LAM, C_LAM_BAR, C_MU, C_GAIN, C_REACH, C_SWITCH, C_LAYER, C_ESTIMATOR, C_FLOOR,
 C_RATES, C_PERIOD, C_INDEX, C_REGION, C_RATIO_OVER_R, C_TSR, C_RADIUS, C_RATED,
 C_GUARD) = range(19)
C_ETA, C_RHO, C_SCALE = 19, 22, 25
CFG_SIZE = 28
#: Slots of the output of :func:`sliding_step`.
(D_S, D_S_BAR, D_E, D_U_BAR, D_RAW, D_UPS_A, D_UPS_B, D_UPS_C, D_OK) = range(9)
DIAG_SIZE = 9
#: Scratch of :func:`sliding_step`: x with x1 clamped, T_r partials, normal-form terms,
#: the fit [v, v', ...], r, the inputs of RBFNN-2/3 and of RBFNN-1, three zeros.
_XS, _PARTIALS, _TERMS, _WD, _R, _Z, _ZA, _ZEROS = 0, 8, 28, 35, 40, 45, 56, 61
SCRATCH_SIZE = 64


@kernel
def _py_min(a, b):
    """Python's ``min(a, b)`` (the first unless the second is smaller)."""
    return b if b < a else a


@kernel
def _py_max(a, b):
    """Python's ``max(a, b)`` (the first unless the second is larger)."""
    return b if b > a else a


@kernel
def _clip(x, lo, hi):
    """numpy's ``clip`` of a float: ``max`` then ``min``, NaN kept, as numpy orders it."""
    if not math.isnan(x):
        x = x if x > lo else lo
    if not math.isnan(x):
        x = x if x < hi else hi
    return x


@kernel
def _switch(s, kind, layer):
    """sgn(s) sampled (kind 0) or sat(s / boundary_layer) (kind 1)."""
    if kind == 0.0:
        return 0.0 if s == 0.0 else math.copysign(1.0, s)
    return _py_max(-1.0, _py_min(1.0, s / layer))


@kernel
def _estimate(which, model, net, weights, z, phi, cfg):
    """Υ̂ of network ``which`` (0, 1, 2 = a, b, c), its basis into ``phi``.

    The model value (``estimator`` 'model'), the network alone ('rbfnn', eq. 71) or
    the model plus the scaled correction ('model_rbfnn', the correction of Υ̂_a held
    within ±|Υ_a|/2). ``net`` is :attr:`RbfNetwork.packed`.
    """
    est = cfg[C_ESTIMATOR]
    if est == 1.0:
        return model
    dim = z.shape[0]
    n = weights.shape[0]
    rbf_basis(z, net[0:dim], net[dim:2 * dim], net[2 * dim + n:].reshape((n, dim)),
              net[2 * dim:2 * dim + n], phi)
    nn = rbf_output(weights, phi)
    if est == 2.0:
        return nn
    corr = cfg[C_SCALE + which] * nn
    if which == 0:                           # never let the correction flip or cancel ā
        lim = 0.5 * abs(model)
        corr = _py_max(-lim, _py_min(lim, corr))
    return model + corr


@kernel
def sliding_step(y, v, xhat, d, u, lower, upper, cfg, prm, pw, samples, count, offsets,
                 matrices, net_a, w_a, net_b, w_b, net_c, w_c, scratch, out):
    """One step of SMC (63) (``cfg[C_LAW] = 0``) or QSMC (68) (``1``), in place.

    Samples the wind into the polynomial fit (reference and wind derivatives),
    evaluates the normal form (53) of ``xhat`` with ``d`` (zeros when not used), the
    errors and S (59) (QSMC: S_dot (62), S_bar (65)), the Υ̂ estimates with RBFNN-1..3
    (70)-(71), the law, the command ``u`` (both inputs clipped to ``lower``, ``upper``),
    and adapts the weights ``w_*`` by (72). ``out`` gets the diagnostics (slots
    ``D_*``; ``D_OK`` is 0 when the surface is not finite: no weight adapted).
    """
    index = int(cfg[C_INDEX])
    other = 1 - index
    qsmc = cfg[C_LAW] == 1.0
    wd = scratch[_WD:_WD + 5]
    r = scratch[_R:_R + 5]
    differentiate(v, samples, count, offsets, matrices, wd)
    if cfg[C_REGION] == 2.0:
        for i in range(5):
            r[i] = cfg[C_RATIO_OVER_R] * wd[i]
        r[0] = cfg[C_TSR] * v / cfg[C_RADIUS]                        # eq. (24)
    else:
        r[:] = 0.0
        r[0] = cfg[C_RATED]
    rates = wd[1:4] if cfg[C_RATES] != 0.0 else scratch[_ZEROS:_ZEROS + 3]
    terms = scratch[_TERMS:_TERMS + 7]
    normal_form_kernel(xhat, v, u, d, rates, prm, cfg[C_GUARD], pw, qsmc,
                       scratch[_XS:_XS + 8], scratch[_PARTIALS:_PARTIALS + 20], terms)
    lam = cfg[C_LAM]
    uc = u[index]
    e0 = y - r[0]
    e1 = terms[1] - r[1]
    e2 = terms[2] - r[2]
    S = e2 + 2.0 * lam * e1 + lam * lam * e0                             # (59)
    # Υ̂ (70)-(71) from the model terms of eq. (53); the inputs in the paper's order
    z = scratch[_Z:_Z + 11]
    z[0] = y
    for i in range(8):
        z[1 + i] = xhat[i]
    z[9] = v
    z[10] = uc
    za = scratch[_ZA:_ZA + 5]
    za[0] = y
    za[1] = xhat[0]
    za[2] = xhat[4]
    za[3] = xhat[5]
    za[4] = v
    phi_a = np.empty(w_a.shape[0])
    phi_b = np.empty(w_b.shape[0])
    phi_c = np.empty(w_c.shape[0])
    ups_a = _estimate(0, terms[4 + index], net_a, w_a, za, phi_a, cfg)
    ups_b = _estimate(1, terms[3] + terms[4 + other] * u[other], net_b, w_b, z[0:10],
                      phi_b, cfg)
    ups_c = _estimate(2, terms[6], net_c, w_c, z, phi_c, cfg) if qsmc else 0.0
    floor = cfg[C_FLOOR]
    if abs(ups_a) < floor:
        ups_a = math.copysign(floor, ups_a) if ups_a != 0.0 else -floor
    kind = cfg[C_SWITCH]
    layer = cfg[C_LAYER]
    if qsmc:
        lam_bar = cfg[C_LAM_BAR]
        e3 = ups_b + ups_a * uc - r[3]                                   # estimated e^(3)
        S_dot = e3 + 2.0 * lam * e2 + lam * lam * e1                     # (62)
        surface = S_dot + lam_bar * S                                    # (65)
        u_r = -cfg[C_GAIN] * _switch(surface, kind, layer) - cfg[C_REACH] * surface
        u_bar = (-ups_c + r[4] - cfg[C_MU] * e3 - (lam * lam + 2.0 * lam_bar * lam) * e2
                 - lam_bar * lam * lam * e1 + u_r) / ups_a               # (68)
        raw = uc + cfg[C_PERIOD] * u_bar
    else:
        surface = S
        u_r = -cfg[C_GAIN] * _switch(S, kind, layer) - cfg[C_REACH] * S
        u_bar = 0.0
        raw = (-ups_b + r[3] - 2.0 * lam * e2 - lam * lam * e1 + u_r) / ups_a   # (63)
    u[index] = raw
    for i in range(2):
        u[i] = _clip(u[i], lower[i], upper[i])                           # anti-windup
    ok = True
    if cfg[C_ESTIMATOR] != 1.0:                                          # (72)
        period = cfg[C_PERIOD]
        ok = rbf_adapt(w_a, phi_a, surface, period, cfg[C_ETA], cfg[C_RHO])
        if ok:
            ok = rbf_adapt(w_b, phi_b, surface, period, cfg[C_ETA + 1], cfg[C_RHO + 1])
        if ok and qsmc:
            ok = rbf_adapt(w_c, phi_c, surface, period, cfg[C_ETA + 2], cfg[C_RHO + 2])
    out[D_S] = S
    out[D_S_BAR] = surface
    out[D_E] = e0
    out[D_U_BAR] = u_bar
    out[D_RAW] = raw
    out[D_UPS_A] = ups_a
    out[D_UPS_B] = ups_b
    out[D_UPS_C] = ups_c
    out[D_OK] = 1.0 if ok else 0.0


class SlidingBase:
    """What SMC and QSMC share: region, normal form, Υ estimates, reference, limits.

    Parameters
    ----------
    params : TurbineParameters
    region : {2, 3}
    settings : SmcParameters or QsmcParameters
    period : float
        Control period [s].
    networks : str
        Which RBFNNs the law uses ('ab' for SMC, 'abc' for QSMC).
    margin_factor : float
        μ = 2λ + λ̄ for QSMC (Υ̃_a, Υ̃_b enter dS̄/dt multiplied by it), 1 for SMC.
    """

    def __init__(self, params, region, settings, period, networks, margin_factor):
        self.params = params
        self.region = int(region)
        self.index = region_input_index(self.region)
        self.settings = settings
        self.period = float(period)
        if not self.period > 0.0:
            raise ValueError(f'period = {period!r} must be > 0')
        self.nf = NormalForm(params)
        lo = (params.min_pitch_deg, -params.max_generator_torque)
        hi = (params.max_pitch_deg, params.max_generator_torque)
        self.lower = np.array(lo)
        self.upper = np.array(hi)
        # the other input, fixed: theta_ref = min pitch (Region II), rated torque (Region III)
        self.fixed_input = (params.min_pitch_deg if self.region == 2
                            else params.rated_generator_torque)
        # the wind's samples give its derivatives, and those of the Region II reference
        self.wind_derivatives = PolynomialDifferentiator(
            self.period, settings.reference_window, settings.reference_degree)
        ranges = rbf_input_ranges(params, self.region)
        s = settings
        self.networks = {}
        gains = {'a': s.eta_a, 'b': s.eta_b, 'c': getattr(s, 'eta_c', 0.0)}
        sizes = {'a': s.neurons_a, 'b': s.neurons_b, 'c': getattr(s, 'neurons_c', 0)}
        for k, which in enumerate(networks):
            names = RBF_INPUT_NAMES[which]
            rbf = replace(s.rbf, seed=s.rbf.seed + k)   # independent draws per network
            self.networks[which] = RbfNetwork([ranges[n][0] for n in names],
                                              [ranges[n][1] for n in names],
                                              sizes[which], gains[which], rbf,
                                              name=f'RBFNN-{which}')
        # output scales: the largest correction |s W^T phi| <= s n / rho (|W| at the bound
        # of (72), phi <= 1), seen through the factor with which each error enters the
        # sliding dynamics, is authority / (number of networks) times the switching gain.
        k_r = s.switching_gain / len(networks)
        u_span = float(self.upper[self.index])
        rho = s.rbf.rho if s.rbf.rho > 0.0 else 1.0
        self.output_scale = {}
        for which, net in self.networks.items():
            worst = net.n_neurons / rho
            factor = {'a': margin_factor * u_span, 'b': margin_factor, 'c': 1.0}[which]
            self.output_scale[which] = s.authority * k_r / (factor * worst)
        self.u = np.zeros(2)
        self.diagnostics: dict = {}
        self._started = False
        # what the step kernel takes: settings, parameters and scratch as float64 arrays
        p = params
        cfg = np.zeros(CFG_SIZE)
        cfg[C_LAW] = 1.0 if 'c' in networks else 0.0
        cfg[C_LAM] = s.lam
        cfg[C_LAM_BAR] = getattr(s, 'lam_bar', 0.0)
        cfg[C_MU] = margin_factor
        cfg[C_GAIN] = s.switching_gain
        cfg[C_REACH] = s.reaching_gain
        cfg[C_SWITCH] = SWITCHINGS.index(s.switching)
        cfg[C_LAYER] = s.boundary_layer
        cfg[C_ESTIMATOR] = ESTIMATORS.index(s.estimator)
        cfg[C_FLOOR] = s.gain_floor
        cfg[C_RATES] = 1.0 if s.wind_rate_terms else 0.0
        cfg[C_PERIOD] = self.period
        cfg[C_INDEX] = self.index
        cfg[C_REGION] = self.region
        cfg[C_RATIO_OVER_R] = p.optimal_tip_speed_ratio / p.rotor_radius
        cfg[C_TSR] = p.optimal_tip_speed_ratio
        cfg[C_RADIUS] = p.rotor_radius
        cfg[C_RATED] = rated_rotor_speed(p)
        cfg[C_GUARD] = self.nf._guard
        for k, which in enumerate('abc'):
            if which in self.networks:
                cfg[C_ETA + k] = self.networks[which].eta
                cfg[C_RHO + k] = self.networks[which].rho
                cfg[C_SCALE + k] = self.output_scale[which]
        self._cfg = cfg
        self._scratch = np.zeros(SCRATCH_SIZE)
        self._out = np.zeros(DIAG_SIZE)
        self._zeros = np.zeros(8)
        self._use_disturbance = bool(s.use_disturbance_estimate)
        nets = self.networks           # RBFNN-3 absent (SMC): RBFNN-2 fills its place
        self._weights = (nets['a'], nets['b'], nets.get('c', nets['b']))
        self._args: tuple | None = None

    # ----------------------------------------------------------------------------
    def sample_wind(self, wind_speed: float):
        """Add a wind sample; return ``(r, wind_rates)``.

        ``r = [Z1d, Ż1d, Z̈1d, Z⃛1d, Z1d⁽⁴⁾]``: ``λ_opt v / R`` (eq. 24) and its
        derivatives in Region II, the rated speed in Region III.  ``wind_rates`` is
        ``[v̇, v̈, v⃛]`` for the normal form, or None when ``wind_rate_terms`` is off.
        """
        wd = self.wind_derivatives.update(wind_speed)
        if self.region == 2:
            r = (self.params.optimal_tip_speed_ratio / self.params.rotor_radius) * wd
            r[0] = self._cfg[C_TSR] * float(wind_speed) / self._cfg[C_RADIUS]   # eq. (24)
        else:
            r = np.zeros(5)
            r[0] = rated_rotor_speed(self.params)
        rates = wd[1:4] if self.settings.wind_rate_terms else None
        return r, rates

    def start(self, xhat) -> None:
        """Set the commands before the first step (the held input fixed, u_c from x̂)."""
        u = np.zeros(2)
        other = 1 - self.index
        u[other] = self.fixed_input
        u[self.index] = xhat[7] if self.region == 2 else xhat[5]
        self.u = np.clip(u, self.lower, self.upper)
        self._started = True

    def switch(self, s: float) -> float:
        """sgn(s) (sampled) or sat(s / boundary_layer)."""
        if self.settings.switching == 'sign':
            return 0.0 if s == 0.0 else math.copysign(1.0, s)
        return max(-1.0, min(1.0, s / self.settings.boundary_layer))

    def estimates(self, y, xhat, v, terms, uc, which='ab'):
        """Υ̂_a, Υ̂_b (and Υ̂_c) with the bases of the networks used, per ``estimator``."""
        est = self.settings.estimator
        model = {'a': terms.a_bar(self.region), 'b': terms.b_bar(self.region),
                 'c': terms.upsilon_c if terms.upsilon_c is not None else 0.0}
        out, phis = {}, {}
        for k in which:
            net = self.networks.get(k)
            if est == 'model' or net is None:
                out[k] = model[k]
                continue
            phi = net.basis(rbf_inputs(k, y, xhat, v, uc))
            phis[k] = phi
            nn = net.output(phi=phi)
            if est == 'rbfnn':
                out[k] = nn                                  # eq. (71) literally
            else:
                corr = self.output_scale[k] * nn
                if k == 'a':   # never let the correction flip or cancel ā
                    lim = 0.5 * abs(model['a'])
                    corr = max(-lim, min(lim, corr))
                out[k] = model[k] + corr
        a = out['a']
        floor = self.settings.gain_floor
        if abs(a) < floor:
            out['a'] = math.copysign(floor, a) if a != 0.0 else -floor
        return out, phis

    def adapt(self, phis, s_value):
        """Adapt the weights of every network to the surface value ``s_value``."""
        for k, phi in phis.items():
            self.networks[k].adapt(phi, s_value, self.period)

    def errors(self, y, terms, r):
        """``e, ė, ë`` with e measured and ė, ë from the normal form of the estimate."""
        return y - r[0], terms.z[1] - r[1], terms.z[2] - r[2]

    def kernel_arguments(self) -> tuple:
        """Return the law's arrays :func:`sliding_step` takes after ``(y, v, xhat, d)``."""
        return self._kernel_arguments()

    @property
    def disturbance_input(self) -> np.ndarray | None:
        """Zeros :meth:`law_step` passes as T_hat_Fd when the NFDO's estimate is not used.

        None when the law uses it (``use_disturbance_estimate: true``).
        """
        return None if self._use_disturbance else self._zeros

    def _kernel_arguments(self) -> tuple:
        """Return the arrays :func:`sliding_step` takes after ``(y, v, xhat, d)``."""
        a, b, c = self._weights
        wd = self.wind_derivatives
        return (self.u, self.lower, self.upper, self._cfg, self.nf.prm, self.nf.powers,
                wd.samples, wd.count, wd.offsets, wd.matrices, a.packed, a.weights,
                b.packed, b.weights, c.packed, c.weights, self._scratch, self._out)

    def law_step(self, y, xhat, wind_speed, disturbance) -> np.ndarray:
        """Run :func:`sliding_step` once (this law, its state in place); return ``out``."""
        if not self._started:
            self.start(xhat)
        x = np.asarray(xhat, dtype=float)
        if disturbance is None or not self._use_disturbance:
            d = self._zeros
        else:
            d = np.asarray(disturbance, dtype=float)
        args = self._args
        if (args is None or args[0] is not self.u or args[11] is not self._weights[0].weights
                or args[13] is not self._weights[1].weights
                or args[15] is not self._weights[2].weights):
            args = self._args = self._kernel_arguments()
        out = self._out
        sliding_step(float(y), float(wind_speed), x, d, *args)
        if out[D_OK] == 0.0:
            name = self.networks['a'].name
            raise ValueError(f'{name}: sliding variable is not finite ({out[D_S_BAR]})')
        return out

    def command(self) -> tuple[float, float]:
        """Return the current command ``(θ_ref [deg], T_g,ref [N m])`` within the limits."""
        return float(self.u[0]), float(self.u[1])


class SmcController(SlidingBase):
    """SMC law (63) on one region, ROS-free.

    Parameters
    ----------
    params : TurbineParameters
    region : {2, 3}
    settings : SmcParameters, optional
    period : float, optional
        Control period [s].

    Call :meth:`step` once per control period.
    """

    def __init__(self, params, region=2, settings=None, period=0.01):
        settings = SmcParameters() if settings is None else settings
        super().__init__(params, region, settings, period, 'ab', 1.0)

    def step(self, t, y, xhat, wind_speed, disturbance=None) -> tuple[float, float]:
        """One control step.

        Parameters
        ----------
        t : float
            Time [s] (informational: the law is time-invariant).
        y : float
            Measured rotor speed omega_r [rad/s].
        xhat : array_like, shape (8,)
            State estimate (SMO, eq. 25).
        wind_speed : float
            Measured wind v_w [m/s].
        disturbance : array_like, shape (8,), optional
            NFDO estimate of T_Fd (eq. 41), used if ``use_disturbance_estimate``.

        Returns
        -------
        (float, float)
            ``(θ_ref [deg], T_g,ref [N m])``, within the actuator limits.
        """
        out = self.law_step(y, xhat, wind_speed, disturbance)
        S, _, e, _, raw, ups_a, ups_b, _, _ = out.tolist()
        u0, u1 = self.u.tolist()
        self.diagnostics = {'S': S, 'e': e, 'u_c_unclipped': raw, 'upsilon_a': ups_a,
                            'upsilon_b': ups_b,
                            'saturated': (u1 if self.index else u0) != raw}
        return u0, u1

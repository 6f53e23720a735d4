r"""Normal form of the turbine model for output y = omega_r, eqs (53)-(58).

The output ``h(x) = x1`` has relative degree 3 with respect to both inputs
(theta_ref in Region III, T_g,ref in Region II): with the vector field

.. math::

    F(x) = f(x, v_w^r) + d, \qquad \dot x = F(x) + g_1 u_1 + g_2 u_2,

where ``f`` is eq. (22) and ``d`` a disturbance held constant over one
evaluation (the NFDO estimate of T_Fd, eq. 41, or zero),

.. math::

    Z_1 = h, \quad Z_2 = L_F h, \quad Z_3 = L_F^2 h, \quad
    \dot Z_3 = L_F^3 h + (L_{g_1} L_F^2 h)\, u_1 + (L_{g_2} L_F^2 h)\, u_2 ,

and ``L_g L_F h = 0`` for both inputs.  In the notation of eq. (53), with the
control input ``u_c`` of the region and the other input ``u_o`` held at its
fixed value (theta_ref = 0 in Region II, T_g,ref = 40680.17 N m in Region III),

.. math::

    \bar a(Z) = L_{g_c} L_F^2 h, \qquad
    \bar b(Z) = L_F^3 h + (L_{g_o} L_F^2 h)\, u_o ,

and the term QSMC needs (eq. 67) is

.. math::

    \Upsilon_c = \dot\Upsilon_b + \dot\Upsilon_a u_c
               = \nabla(\bar b + \bar a u_c) \cdot (F + g u)\big|_{u\ \mathrm{frozen}},

the fourth time derivative of the output with the inputs held (region
independent, since ``b̄ + ā u_c`` is ``Ż3`` in both regions).

How it is derived
-----------------
Everything is derived with sympy from the model of :mod:`vswt_plant.model`:
the aerodynamic torque T_r(x1, x5, x6; v) = 0.5 rho pi R^2 (v_w^r)^3
C_p(lambda, theta) / omega_r with C_p of eq. (3) (theta in **degrees**), the
relative wind v_w^r = v - x5 of eq. (14) and lambda = x1 R / v_w^r of eq. (4);
fbar_1 = T_r / J_r and fbar_5 = F_t / M_t = T_r / (R M_t) (eqs 5-6 make
F_t = T_r / R).  The Lie derivatives are first built with T_r and its partials
in (x1, x5, x6) as plain symbols, which keeps them short; those partials (up to
third order, 20 of them) are then differentiated from the explicit formula.
Both are lambdified (a few seconds) into plain-float functions taking the
turbine parameters as arguments. The generated source is kept in a cache file
(``$VSWT_CACHE_DIR``, else ``$XDG_CACHE_HOME/vswt`` or ``~/.cache/vswt``) named
by a hash of this module's source and the sympy version, so that a later
process (a QSMC or SMC node starting) loads it in milliseconds instead of
deriving it again; a cache that cannot be read or written is derived anew.

Differences from the printed formulas (see ``docs/controllers_sliding.md``)
--------------------------------------------------------------------------
* the relative wind adds ``(∂fbar_1/∂x5) f_5`` to ``L_f^2 h`` and x5 partials
  everywhere below it (the paper differentiates with the free wind v_w);
* the paper's Lie derivatives hold v_w constant; with ``wind_rates`` the
  wind's derivatives enter Z3, b̄ and Υ_c (``∂/∂v = -∂/∂x5`` on T_r);
* b̄ of eq. (53) multiplies ``∂²fbar_1/∂x1²`` by ``fbar_1 + A11 x1`` instead of
  the whole ``f_1``, and omits every mixed partial ``∂²fbar_1/∂x1∂x6`` (in the
  terms ``2 (∂²fbar_1/∂x1∂x6) f_1 x7``) and ``(A11 + ∂fbar_1/∂x1) (∂fbar_1/∂x6) x7``;
* in Region III b̄ omits ``A12 A28 g8 T_g,ref``, the fixed torque's share of
  ``Ż3`` (-11.8 rad/s^3 at the rated torque, the same size as ``A12 A28 A88 x8``
  it should cancel);
* eq. (55) should read ``∂²(C_p/x1)/∂x1² = C_p''/x1 - 2 C_p'/x1^2 + 2 C_p/x1^3``
  (printed: ``C_p''/x1 + C_p/x1^3``);
* eq. (57): ``∂²C_p/∂θ²`` has ``0.18 π (λ+0.1)/b^3`` where ``0.09`` is printed
  and ``-2 (0.0167) (0.3 π (λ+0.1)/b^2) cos ψ`` where two terms that nearly
  cancel are printed.

Eqs (54) and (56) and the two ā of eq. (53) agree with the derivation (with
v_w^r for v_w).  The normal form is valid where the model's aerodynamics are
smooth: v_w^r > 0 and omega_r above ``min_rotor_speed_for_aero``; below the
guard the rotor speed is clamped to it, at v_w^r <= 0 the aerodynamic terms
are zero, as in the model.

"""

from __future__ import annotations

import hashlib
import math
import os
import tempfile
import threading
from dataclasses import dataclass
from functools import lru_cache
from importlib import metadata

import numpy as np

from vswt_common.jit import kernel

from .normal_form_generated import POWERS, aero_partials, lie_terms, upsilon_c

__all__ = ['NormalForm', 'NormalFormTerms', 'PARAMETER_NAMES', 'region_input_index']

#: Turbine parameters the symbolic model takes, in argument order.
PARAMETER_NAMES = ('air_density', 'rotor_radius', 'rotor_inertia', 'generator_inertia',
                   'gear_ratio', 'shaft_damping', 'shaft_stiffness', 'tower_mass',
                   'tower_stiffness', 'tower_damping', 'pitch_natural_frequency',
                   'pitch_damping_ratio', 'generator_time_constant')

_LOCK = threading.Lock()


def region_input_index(region: int) -> int:
    """Index in ``u = [theta_ref, T_g,ref]`` of the control input of a region.

    Region II (torque control) controls ``u2 = T_g,ref`` (index 1); Region III
    (pitch control) controls ``u1 = theta_ref`` (index 0).
    """
    if region == 2:
        return 1
    if region == 3:
        return 0
    raise ValueError(f'region = {region!r} is invalid: must be 2 or 3')


#: Multi-indices (i, j, k) of the partials of T_r in (x1, x5, x6) the normal form uses.
PARTIAL_ORDERS = tuple(sorted(((i, j, k) for i in range(4) for j in range(4) for k in range(4)
                               if i + j + k <= 3), key=lambda o: (sum(o), o)))


#: Names of the generated functions in the cache file, in :func:`_build`'s order.
_GENERATED = ('aero', 'lie_fn', 'y4_fn')


def cache_file() -> str:
    """Return the cache file of the generated normal form (see "How it is derived")."""
    base = os.environ.get('VSWT_CACHE_DIR') or os.path.join(
        os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache'),
        'vswt')
    with open(__file__, 'rb') as f:
        key = hashlib.sha256(f.read())
    try:
        key.update(metadata.version('sympy').encode())
    except metadata.PackageNotFoundError:
        pass
    return os.path.join(base, f'normal_form-{key.hexdigest()[:16]}.py')


def _load_cached(path: str):
    """Return the generated functions of a cache file, or None if there is none usable."""
    try:
        with open(path, encoding='utf-8') as f:
            source = f.read()
        namespace = dict(vars(math))            # what lambdify(modules='math') sees
        exec(compile(source, path, 'exec'), namespace)
        return tuple(namespace[name] for name in _GENERATED)
    except Exception:  # missing, truncated or foreign: derive it again
        return None


def _store(path: str, functions) -> None:
    """Write the generated functions' source to ``path`` atomically (best effort)."""
    import inspect
    parts = ['# Generated by vswt_controller.normal_form (sympy lambdify); a cache, safe to '
             'delete.\n']
    for name, fn in zip(_GENERATED, functions, strict=False):
        parts.append(inspect.getsource(fn).replace('def _lambdifygenerated(',
                                                   f'def {name}(', 1))
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path), suffix='.tmp')
        with os.fdopen(fd, 'w', encoding='utf-8') as f:
            f.write('\n\n'.join(parts))
        os.replace(tmp, path)
    except OSError:
        pass


@lru_cache(maxsize=1)
def _build():
    """Return the generated normal form: from the cache file, else derived and stored."""
    path = cache_file()
    functions = _load_cached(path)
    if functions is None:
        functions = _derive()
        _store(path, functions)
    return (*functions, PARTIAL_ORDERS)


def _derive():
    """Derive and lambdify the normal form.

    T_r(x1, x5, x6; v) and its partials are plain symbols ``T_ijk`` (i-th derivative in
    x1, j-th in x5, k-th in x6); a total time derivative is then explicit:
    ``d/dt T_ijk = T_(i+1)jk ẋ1 + T_i(j+1)k (ẋ5 - v̇) + T_ij(k+1) ẋ6``, since T_r
    depends on x5 and v only through the relative wind v - x5 (so ∂/∂v = -∂/∂x5).  The
    wind's own derivatives v̇, v̈, v⃛ are symbols too (zero for the paper's constant-wind
    Lie derivatives).
    """
    import sympy as sp

    x = sp.symbols('x1:9')
    v = sp.Symbol('v')
    w = sp.symbols('w1:4')                 # first, second, third derivative of the wind
    u = sp.symbols('u1:3')
    d = sp.symbols('d1:9')
    rho, R, Jr, Jg, Ng, Ds, Ks, Mt, Kt, Dt, wn, zeta, tau = prm = sp.symbols(
        'rho R Jr Jg Ng Ds Ks Mt Kt Dt wn zeta tau')
    x1, x2, x3, x4, x5, x6, x7, x8 = x
    Tsym = {o: sp.Symbol(f'T_{o[0]}{o[1]}{o[2]}') for o in PARTIAL_ORDERS}
    T = Tsym[(0, 0, 0)]

    # --- model of eq. (22) with T = T_r --------------------------------------------
    A11, A12, A13 = -Ds / Jr, Ds / (Jr * Ng), -Ks / Jr
    A21, A22, A23, A28 = Ds / (Jg * Ng), -Ds / (Jg * Ng ** 2), Ks / (Jg * Ng), -1 / Jg
    A32, A54, A55 = -1 / Ng, -Kt / Mt, -Dt / Mt
    A76, A77, A88 = -wn ** 2, -2 * zeta * wn, -1 / tau
    f = [T / Jr + A11 * x1 + A12 * x2 + A13 * x3,
         A21 * x1 + A22 * x2 + A23 * x3 + A28 * x8,
         x1 + A32 * x2,
         x5,
         A54 * x4 + A55 * x5 + T / (R * Mt),
         x7,
         A76 * x6 + A77 * x7,
         A88 * x8]
    F = [fi + di for fi, di in zip(f, d, strict=False)]
    g1 = [0] * 6 + [wn ** 2, 0]
    g2 = [0] * 7 + [1 / tau]
    Fu = [Fi + u[0] * a + u[1] * b for Fi, a, b in zip(F, g1, g2, strict=False)]

    def ddt(expr, field):
        """Total time derivative of ``expr`` along ``field`` and the wind's derivatives."""
        out = sum(sp.diff(expr, xi) * fi for xi, fi in zip(x, field, strict=False))
        for (i, j, k), sym in Tsym.items():
            c = sp.diff(expr, sym)
            if c == 0:
                continue
            if i + j + k >= 3:
                raise AssertionError('normal form needs partials of T_r beyond third order')
            out += c * (Tsym[(i + 1, j, k)] * field[0]
                        + Tsym[(i, j + 1, k)] * (field[4] - w[0])
                        + Tsym[(i, j, k + 1)] * field[5])
        return out + sp.diff(expr, w[0]) * w[1] + sp.diff(expr, w[1]) * w[2]

    Z2 = F[0]
    # relative degree 3: L_g h = L_g L_F h = 0 (Z1 = x1 and Z2 do not contain x7, x8)
    assert sp.diff(Z2, x7) == 0 and sp.diff(Z2, x8) == 0
    Z3 = ddt(Z2, F)                     # the inputs do not enter: L_g L_F h = 0
    L3 = ddt(Z3, F)
    a1 = sp.diff(Z3, x7) * g1[6]        # L_g1 L_F^2 h (pitch, per deg)
    a2 = sp.diff(Z3, x8) * g2[7]        # L_g2 L_F^2 h (torque, per N m)
    E3 = L3 + a1 * u[0] + a2 * u[1]     # Z3-dot with the inputs held
    Y4 = ddt(E3, Fu)

    # --- the explicit aerodynamic torque and its partials -------------------------
    vr = v - x5
    lam = x1 * R / vr
    dth = x6 - 2
    cp = ((sp.Rational(1, 2) - sp.Float('0.0167') * dth)
          * sp.sin(sp.pi * (lam + sp.Float('0.1')) / (18 - sp.Float('0.3') * dth))
          - sp.Float('0.00184') * (lam - 3) * dth)
    torque = sp.Rational(1, 2) * rho * sp.pi * R ** 2 * vr ** 3 * cp / x1
    table = {(0, 0, 0): torque}

    def partial(o):  # one variable at a time, memoised (sympy's n-th derivative is slow)
        if o not in table:
            k = next(i for i in (2, 1, 0) if o[i])
            lower = tuple(n - (i == k) for i, n in enumerate(o))
            table[o] = sp.diff(partial(lower), (x1, x5, x6)[k])
        return table[o]

    partials = [partial(o) for o in PARTIAL_ORDERS]
    aero = sp.lambdify((x1, x5, x6, v, rho, R), partials, modules='math', cse=True)
    args = (list(x) + list(w) + list(u) + list(d) + list(prm)
            + [Tsym[o] for o in PARTIAL_ORDERS])
    lie_fn = sp.lambdify(args, [Z2, Z3, L3, a1, a2], modules='math', cse=True)
    y4_fn = sp.lambdify(args, Y4, modules='math', cse=True)
    return aero, lie_fn, y4_fn



#: The generated kernels (module ``normal_form_generated``), in :data:`_GENERATED`'s order.
KERNEL_NAMES = ('aero_partials', 'lie_terms', 'upsilon_c')
#: Arrays the Lie-derivative kernels take instead of the 54 scalars of ``lie_fn``/``y4_fn``.
_ARRAY_ARGS = (('x', 8), ('w', 3), ('u', 2), ('d', 8), ('prm', len(PARAMETER_NAMES)),
               ('T', len(PARTIAL_ORDERS)))


def kernel_source(functions=None) -> str:
    """Return the source of ``normal_form_generated.py``: the lambdified functions as kernels.

    The arithmetic of the lambdified source is kept expression by expression (the same
    parse tree, so the same operations in the same order); only three things change:

    * ``base ** n`` with a constant exponent becomes ``base ** pw[k]``, ``pw`` a float64
      array of the exponents passed in at run time (``np.array(POWERS)``): CPython calls
      libm ``pow`` for a float power, while compiled code would turn a constant small
      exponent into multiplications (other bits);
    * ``lie_fn`` and ``y4_fn`` take arrays (x, w, u, d, prm, T) unpacked into the same
      scalar names on entry;
    * a list returned becomes an ``out`` array filled in order.

    Parameters
    ----------
    functions : tuple of callables, optional
        ``(aero, lie_fn, y4_fn)`` as derived (default: the cached derivation).
    """
    import ast
    import inspect
    if functions is None:
        functions = _build()[:3]
    powers: list[float] = []

    class _Powers(ast.NodeTransformer):
        def visit_BinOp(self, node):
            self.generic_visit(node)
            if not isinstance(node.op, ast.Pow):
                return node
            value = ast.literal_eval(node.right)
            if not isinstance(value, int):
                raise AssertionError(f'non-integer exponent {value!r} in the normal form')
            if float(value) not in powers:
                powers.append(float(value))
            index = powers.index(float(value))
            node.right = ast.Subscript(ast.Name('pw', ast.Load()), ast.Constant(index),
                                       ast.Load())
            return node

    out_defs = []
    for name, fn in zip(KERNEL_NAMES, functions, strict=False):
        fdef = ast.parse(inspect.getsource(fn)).body[0]
        assert isinstance(fdef, ast.FunctionDef)
        names = [a.arg for a in fdef.args.args]
        body = [_Powers().visit(stmt) for stmt in fdef.body]
        head: list[ast.stmt] = []
        ret = body.pop()
        if name == 'aero_partials':
            # the six scalars as they are
            fdef.args.args = fdef.args.args + [ast.arg('pw'), ast.arg('out')]
        else:
            k = 0
            for arr, size in _ARRAY_ARGS:
                for i in range(size):
                    head.append(ast.parse(f'{names[k]} = {arr}[{i}]').body[0])
                    k += 1
            assert k == len(names), (name, k, len(names))
            extra = ['pw', 'out'] if name == 'lie_terms' else ['pw']
            fdef.args.args = [ast.arg(a) for a, _ in _ARRAY_ARGS] + [ast.arg(a) for a in extra]
        assert isinstance(ret, ast.Return)
        tail: list[ast.stmt]
        if isinstance(ret.value, ast.List):
            tail = [ast.Assign([ast.Subscript(ast.Name('out', ast.Load()), ast.Constant(i),
                                              ast.Store())], elt)
                    for i, elt in enumerate(ret.value.elts)]
            tail.append(ast.Return(None))
        else:
            tail = [ret]
        fdef.name = name
        fdef.body = head + body + tail
        fdef.decorator_list = [ast.Name('kernel', ast.Load())]
        out_defs.append(ast.fix_missing_locations(fdef))
    local = {a.arg for d in out_defs for a in d.args.args} | {
        n.id for d in out_defs for n in ast.walk(d)
        if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)}
    names_used = {n.id for d in out_defs for n in ast.walk(d) if isinstance(n, ast.Name)}
    used = sorted(names_used & set(dir(math)) - local)
    lines = ['# ruff: noqa',
             '"""Kernels of the normal form, eqs (53)-(58): generated, do not edit.',
             '',
             'Written by :func:`vswt_controller.normal_form.kernel_source` from the sympy',
             'derivation (``normal_form._derive``), the arithmetic of the lambdified source kept',
             'operation by operation; a unit test checks that a new derivation gives this file.',
             '"""', '',
             f'from math import {", ".join(used)}', '',
             'from vswt_common.jit import kernel', '',
             '#: Exponents of the powers, passed to the kernels as ``pw = np.array(POWERS)``.',
             f'POWERS = {tuple(powers)!r}', '']
    for d in out_defs:
        lines += ['', ast.unparse(d), '']
    return '\n'.join(lines)


@dataclass(frozen=True)
class NormalFormTerms:
    """The normal-form quantities of one state, eq. (53).

    Attributes
    ----------
    z : ndarray, shape (3,)
        ``[Z1, Z2, Z3] = [h, L_F h, L_F^2 h]``: omega_r [rad/s], its first and
        second time derivatives along F [rad/s^2, rad/s^3].
    lf3h : float
        ``L_F^3 h`` [rad/s^4], the third derivative with both inputs zero.
    a : ndarray, shape (2,)
        ``[L_g1 L_F^2 h, L_g2 L_F^2 h]``: ā of Region III [rad/s^4 per deg] and
        of Region II [rad/s^4 per N m] (the constant A12 A28 g8).
    u : ndarray, shape (2,)
        The input ``[theta_ref, T_g,ref]`` the terms were evaluated with.
    upsilon_c : float or None
        ``Υ_c = d/dt (b̄ + ā u_c)`` with u frozen [rad/s^5] (None unless asked).
    """

    z: np.ndarray
    lf3h: float
    a: np.ndarray
    u: np.ndarray
    upsilon_c: float | None = None

    def a_bar(self, region: int) -> float:
        """ā(Z) of eq. (53) for `region`: L_g L_F^2 h of its control input."""
        return float(self.a[region_input_index(region)])

    def b_bar(self, region: int) -> float:
        """b̄(Z) of eq. (53) for `region`, the other input held at its value in ``u``."""
        other = 1 - region_input_index(region)
        return float(self.lf3h + self.a[other] * self.u[other])

    def z3_dot(self) -> float:
        """``Ż3 = b̄ + ā u_c`` (the same in both regions)."""
        return float(self.lf3h + self.a[0] * self.u[0] + self.a[1] * self.u[1])


#: Layout of the output of :func:`normal_form_kernel`.
TERMS = ('z1', 'z2', 'z3', 'lf3h', 'a1', 'a2', 'upsilon_c')


@kernel
def aero_partials_kernel(x, wind_speed, rho, R, guard, pw, out):
    """T_r and its partials in (x1, x5, x6) up to third order into ``out`` (eqs 54-57).

    ``x1`` is clamped to ``guard`` (min_rotor_speed_for_aero); all zero where
    v_w^r = v_w - x5 <= 0. ``out`` has :data:`PARTIAL_ORDERS`' order.
    """
    x1 = x[0]
    if x1 < guard:
        x1 = guard
    x5 = x[4]
    if wind_speed - x5 <= 0.0:
        out[:] = 0.0
        return
    aero_partials(x1, x5, x[5], wind_speed, rho, R, pw, out)


@kernel
def normal_form_kernel(x, wind_speed, u, d, w, prm, guard, pw, with_upsilon, xs, partials,
                       out):
    """All normal-form terms of one state, eq. (53), into ``out`` (see :data:`TERMS`).

    Parameters
    ----------
    x : ndarray, shape (8,)
        State (pitch in deg).
    wind_speed : float
        v_w [m/s].
    u : ndarray, shape (2,)
        ``[theta_ref, T_g,ref]``.
    d : ndarray, shape (8,)
        Disturbance added to the vector field (zeros for none).
    w : ndarray, shape (3,)
        ``[v̇, v̈, v⃛]`` (zeros: the Lie derivatives with the wind held).
    prm : ndarray, shape (13,)
        The parameters of :data:`PARAMETER_NAMES`.
    guard : float
        Lowest rotor speed the aerodynamics are evaluated at.
    pw : ndarray
        ``np.array(POWERS)``: the exponents of the generated powers.
    with_upsilon : bool
        Also compute Υ_c (else ``out[6]`` is 0).
    xs, partials : ndarray, shape (8,), (20,)
        Scratch: the state with x1 clamped; T_r and its partials.
    out : ndarray, shape (7,)
        ``[Z1, Z2, Z3, L_F^3 h, L_g1 L_F^2 h, L_g2 L_F^2 h, Υ_c]``.
    """
    for i in range(8):
        xs[i] = x[i]
    if xs[0] < guard:
        xs[0] = guard
    aero_partials_kernel(xs, wind_speed, prm[0], prm[1], guard, pw, partials)
    out[0] = xs[0]
    lie_terms(xs, w, u, d, prm, partials, pw, out[1:6])
    out[6] = upsilon_c(xs, w, u, d, prm, partials, pw) if with_upsilon else 0.0


class NormalForm:
    """Normal-form map of the turbine model, eqs (53) and (58).

    Parameters
    ----------
    params : TurbineParameters
        Turbine numbers (Table A1); ``min_rotor_speed_for_aero`` is the lowest
        rotor speed the aerodynamic partials are evaluated at.

    Notes
    -----
    The terms are the compiled kernels of :mod:`.normal_form_generated` (generated
    from the derivation, see :func:`kernel_source`): one call of
    :func:`normal_form_kernel` per evaluation.
    """

    def __init__(self, params):
        self.partial_orders = PARTIAL_ORDERS
        self.params = params
        self._prm = tuple(float(getattr(params, n)) for n in PARAMETER_NAMES)
        self.prm = np.array(self._prm)
        self.powers = np.array(POWERS)
        self._rho = float(params.air_density)
        self._R = float(params.rotor_radius)
        self._guard = float(params.min_rotor_speed_for_aero)
        self._xs = np.zeros(8)
        self._partials = np.zeros(len(PARTIAL_ORDERS))

    def aero_partials(self, x, wind_speed):
        """T_r and its partials in (x1, x5, x6) up to third order, at a state.

        Returns
        -------
        tuple of float
            In the order of :attr:`partial_orders` (``(i, j, k)``: i-th in x1,
            j-th in x5, k-th in x6); all zero where v_w^r <= 0.
        """
        out = np.zeros(len(PARTIAL_ORDERS))
        aero_partials_kernel(np.asarray(x, dtype=float), float(wind_speed), self._rho,
                             self._R, self._guard, self.powers, out)
        return tuple(float(v) for v in out)

    def evaluate(self, x, wind_speed, u=(0.0, 0.0), disturbance=None, upsilon_c=True,
                 wind_rates=None):
        """All normal-form terms at one state.

        Parameters
        ----------
        x : array_like, shape (8,)
            State (true or estimated, units of :data:`vswt_plant.model.STATE_UNITS`:
            pitch in deg).
        wind_speed : float
            Free-stream wind v_w [m/s].
        u : array_like, shape (2,)
            ``[theta_ref (deg), T_g,ref (N m)]`` applied now (b̄ needs the fixed
            input, Υ_c both).
        disturbance : array_like, shape (8,), optional
            Additive term d of the vector field (e.g. the NFDO estimate of T_Fd,
            eq. 41) in state-derivative units; zero if omitted.
        upsilon_c : bool, optional
            Also compute Υ_c (the most expensive term).
        wind_rates : array_like, shape (3,), optional
            ``[v̇, v̈, v⃛]`` of the free wind [m/s^2, m/s^3, m/s^4]: Z3, b̄ and Υ_c
            then are the time derivatives of the output for a time-varying wind.
            Omitted (zeros): the Lie derivatives of eq. (53), with v_w held, as the
            paper derives them.

        Returns
        -------
        NormalFormTerms
        """
        us = np.array([float(u[0]), float(u[1])])
        ds = np.zeros(8) if disturbance is None else np.asarray(disturbance, dtype=float)
        ws = np.zeros(3) if wind_rates is None else np.asarray(wind_rates, dtype=float)
        out = np.zeros(7)
        normal_form_kernel(np.asarray(x, dtype=float), float(wind_speed), us, ds, ws,
                           self.prm, self._guard, self.powers, bool(upsilon_c), self._xs,
                           self._partials, out)
        return NormalFormTerms(out[0:3].copy(), float(out[3]), out[4:6].copy(), us,
                               float(out[6]) if upsilon_c else None)

    def __call__(self, *args, **kwargs):
        """Return :meth:`evaluate` of the arguments."""
        return self.evaluate(*args, **kwargs)

r"""Compiled pieces the observers share: the nominal model f_hat + g u, RK4, fma.

The SMO (eqs 25-39) and the NFDO (eqs 41-52) both integrate over one control period, with
``substeps`` classic fourth-order Runge-Kutta steps, a right-hand side built on the
*nominal* model of eq. (22) (no friction, no disturbance). Their right-hand sides differ
(the SMO adds its output injection to f_hat(x_hat); the NFDO's is -D_f [X + Gamma(x) +
f(x) + g u] along an interpolated x), so each observer keeps its own loop, and what they
have in common lives here, as kernels (:func:`vswt_common.jit.kernel`):

* :func:`nominal_rhs`: f_hat(x, v) + g u of eq. (22) with T_r, F_t of eqs (1)-(5) at the
  relative wind of eq. (14), the same operations in the same order as
  ``vswt_plant.model.TurbineModel._scalar_rhs(None)``, so the same bits;
* the RK4 tableau both observers use, written once: :func:`rk4_sizes` (h, h/2, h/6, in
  that arithmetic), :func:`rk4_stage` (the stage state x + a k) and :func:`rk4_update`
  (x + h/6 (k1 + 2 (k2 + k3) + k4)). The loop itself, ``for i in range(n): tau = i h;
  k1 = f(tau, x); k2 = f(tau + h/2, x + h/2 k1); k3 = ...; k4 = f(tau + h, x + h k3)``, is
  written out in each observer's kernel because numba cannot cache a kernel that takes
  another kernel as an argument;
* :func:`fma`: a fused multiply-add (one rounding), the arithmetic of the BLAS kernels
  numpy's small matrix products call, for kernels that must reproduce them bit for bit
  (the wind-speed estimator).

Eq. (3) is not written here: the model calls ``vswt_plant.aero.power_coefficient_scalar``,
the one definition of C_p that the plant, the observers and the anemometer share.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
from llvmlite import ir  # type: ignore[import-untyped]
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic, overload

from vswt_common.jit import kernel
from vswt_plant.aero import MIN_RELATIVE_WIND, power_coefficient_scalar

__all__ = ['NOMINAL_SIZE', 'nominal_constants', 'nominal_rhs', 'rk4_sizes', 'rk4_stage',
           'rk4_update', 'fma']

NSTATES = 8

# Layout of the constants array of nominal_rhs (nominal_constants builds it).
_A11, _A12, _A13, _A21, _A22, _A23, _A28, _A32 = range(8)
_A54, _A55, _A76, _A77, _A88, _G7, _G8 = range(8, 15)
_RADIUS, _HALF_RHO_AREA, _INV_JR, _INV_RMT, _GUARD, _MIN_WIND = range(15, 21)
#: Length of the constants array of :func:`nominal_rhs`.
NOMINAL_SIZE = 21


def nominal_constants(model) -> np.ndarray:
    """Pack the constants of eq. (22) that :func:`nominal_rhs` needs, once per observer.

    Parameters
    ----------
    model : vswt_plant.model.TurbineModel
        Supplies A11..A88, g7, g8 and the turbine parameters.

    Returns
    -------
    ndarray, shape (NOMINAL_SIZE,)
        A11, A12, A13, A21, A22, A23, A28, A32, A54, A55, A76, A77, A88, g7, g8, R [m],
        0.5 rho pi R^2 [kg/m], 1/J_r [1/(kg m^2)], 1/(R M_t) [1/(kg m)], the rotor-speed
        guard of eq. (1) [rad/s] and MIN_RELATIVE_WIND [m/s], computed with the same
        expressions as ``TurbineModel._scalar_rhs``.
    """
    p = model.params
    c = np.empty(NOMINAL_SIZE)
    c[:_RADIUS] = (model.A11, model.A12, model.A13, model.A21, model.A22, model.A23,
                   model.A28, model.A32, model.A54, model.A55, model.A76, model.A77,
                   model.A88, model.g7, model.g8)
    r = p.rotor_radius
    c[_RADIUS] = r
    c[_HALF_RHO_AREA] = 0.5 * p.air_density * math.pi * p.rotor_radius ** 2
    c[_INV_JR] = 1.0 / p.rotor_inertia
    c[_INV_RMT] = 1.0 / (r * p.tower_mass)
    c[_GUARD] = p.min_rotor_speed_for_aero
    c[_MIN_WIND] = MIN_RELATIVE_WIND
    return c


@kernel(inline='always')
def nominal_rhs(c, x, u0, u1, v, out):
    """f_hat(x, v_w^r) + g u of eq. (22), the nominal model (no T_Fd), into ``out``.

    Parameters
    ----------
    c : ndarray, shape (NOMINAL_SIZE,) or longer
        From :func:`nominal_constants` (an observer's parameter array that starts with
        them will do).
    x : ndarray, shape (8,)
        State (pitch in deg).
    u0, u1 : float
        theta_ref [deg], T_g,ref [N m].
    v : float
        Wind [m/s]; the aerodynamics see v - x5 (eq. 14).
    out : ndarray, shape (8,)
        Receives the derivative (state-derivative units).
    """
    x1, x2, x3, x4, x5, x6, x7, x8 = x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]
    vr = v - x5                                                             # eq. (14)
    if vr > c[_MIN_WIND]:
        lam = x1 * c[_RADIUS] / vr                                          # eq. (4)
        cp = power_coefficient_scalar(lam, x6)                              # eq. (3)
        guard = c[_GUARD]
        # T_r = P_r / omega_r, eqs (1)-(2), with the rotor-speed guard
        tr = c[_HALF_RHO_AREA] * vr * vr * vr * cp / (x1 if x1 > guard else guard)
    else:
        tr = 0.0
    out[0] = tr * c[_INV_JR] + c[_A11] * x1 + c[_A12] * x2 + c[_A13] * x3
    out[1] = c[_A21] * x1 + c[_A22] * x2 + c[_A23] * x3 + c[_A28] * x8
    out[2] = x1 + c[_A32] * x2
    out[3] = x5
    out[4] = c[_A54] * x4 + c[_A55] * x5 + tr * c[_INV_RMT]                # F_t = T_r / R
    out[5] = x7
    out[6] = c[_A76] * x6 + c[_A77] * x7 + c[_G7] * u0
    out[7] = c[_A88] * x8 + c[_G8] * u1


# ---------------------------------------------------------------------------------------
# Classic RK4, the tableau shared by the SMO and the NFDO
# ---------------------------------------------------------------------------------------
@kernel(inline='always')
def rk4_sizes(period: float, substeps: int):
    """Return h = period / n, h/2 and h/6 (in that arithmetic) of ``substeps`` RK4 steps."""
    h = period / substeps
    return h, 0.5 * h, h / 6.0


@kernel(inline='always')
def rk4_stage(x, k, a, out):
    """Stage state ``out = x + a k`` (a = h/2 for k2, k3; h for k4)."""
    for i in range(x.size):
        out[i] = x[i] + a * k[i]


@kernel(inline='always')
def rk4_update(x, k1, k2, k3, k4, h6):
    """RK4 step in place: ``x <- x + h/6 (k1 + 2 (k2 + k3) + k4)``."""
    for i in range(x.size):
        x[i] = x[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])


# ---------------------------------------------------------------------------------------
# Fused multiply-add
# ---------------------------------------------------------------------------------------
def fma(a: float, b: float, c: float) -> float:
    """Return a b + c rounded once (IEEE fusedMultiplyAdd).

    Compiled, it is LLVM's ``llvm.fma.f64`` (the FMA instruction); as plain Python (the
    kernels' ``py_func``, ``VSWT_JIT=0``) it is computed exactly with fractions, then
    rounded, which is the same number.
    """
    a, b, c = float(a), float(b), float(c)
    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
        return a * b + c                    # inf/nan: as the hardware
    exact = Fraction(a) * Fraction(b) + Fraction(c)
    if exact == 0:
        return a * b + c                    # the sign of an exact zero, as IEEE
    return float(exact)


@intrinsic
def _llvm_fma(typingctx, a, b, c):
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        dbl = ir.DoubleType()
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(dbl, [dbl] * 3),
                                            'llvm.fma.f64')
        return builder.call(fn, args)

    return sig, codegen


@overload(fma)
def _fma_compiled(a, b, c):
    def impl(a, b, c):
        return _llvm_fma(float(a), float(b), float(c))  # type: ignore[call-arg]
    return impl

r"""Shaft friction of the rotor and generator sides, eqs (19a) and (19b).

Both shafts use the same static friction law (Coulomb + Stribeck stiction +
viscous):

.. math::

    F(\omega) = F_c\,\mathrm{sgn}(\omega)
               + (F_s - F_c)\,e^{-(\omega / v_s)^2}\,\mathrm{sgn}(\omega)
               + F_v\,\omega

with sgn(0) = 0, so the friction torque vanishes at rest.

"""

import math
from dataclasses import dataclass, fields

import numpy as np

from vswt_common.jit import kernel

__all__ = ['FrictionParameters', 'friction_torque', 'friction_torque_scalar',
           'SQUARE_BY_PRODUCT', 'SQUARE_BY_POW']


@dataclass(frozen=True)
class FrictionParameters:
    """Coefficients of the friction law eq. (19).

    The defaults are the values of the paper's simulation section
    (F_c = F_s = F_v = v_s = 0.001).  The paper gives no units; they are
    taken as torques [N m], [N m s/rad] and a speed [rad/s], applied to
    omega_r in eq. (19a) and to omega_g in eq. (19b).

    Attributes
    ----------
    coulomb : float
        F_c, Coulomb friction torque [N m], >= 0.
    stiction : float
        F_s, static (breakaway) friction torque [N m], >= 0.
    viscous : float
        F_v, viscous friction coefficient [N m s/rad], >= 0.
    stiction_velocity : float
        v_s, Stribeck velocity [rad/s], > 0.

    """

    coulomb: float = 0.001
    stiction: float = 0.001
    viscous: float = 0.001
    stiction_velocity: float = 0.001

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise ValueError(f'friction.{f.name} = {value!r} is invalid: '
                                 'must be a finite number')
            object.__setattr__(self, f.name, float(value))
            if f.name == 'stiction_velocity':
                if value <= 0.0:
                    raise ValueError(f'friction.{f.name} = {value:g} is invalid: '
                                     'must be > 0 [rad/s]')
            elif value < 0.0:
                raise ValueError(f'friction.{f.name} = {value:g} is invalid: '
                                 'must be >= 0')

    @classmethod
    def from_mapping(cls, mapping):
        """Build from a mapping with (a subset of) the field names.

        Missing keys take the paper's defaults; unknown keys raise
        ValueError naming them and listing the known ones.

        """
        known = tuple(f.name for f in fields(cls))
        unknown = sorted(str(k) for k in mapping if k not in known)
        if unknown:
            raise ValueError(f"unknown friction parameter(s) {', '.join(unknown)}; "
                             f"known parameters are: {', '.join(known)}")
        return cls(**dict(mapping))


#: Values of the ``square`` argument of :func:`friction_torque_scalar`: how (omega / v_s)^2
#: is computed. numpy squares an array by a product (``r * r``, as the plant's right-hand
#: side always did) but a scalar by libm ``pow(r, 2.0)``; the two differ in the last bit in
#: about 0.1 % of the speeds, so each caller keeps the one it had. ``SQUARE_BY_POW`` is the
#: exponent itself, to be passed at run time (from Python, or from a kernel out of a
#: run-time array such as the model's constants): a literal 2.0 inside a kernel would let
#: the compiler turn the ``pow`` into a product.
SQUARE_BY_PRODUCT = 0.0
SQUARE_BY_POW = 2.0


@kernel
def friction_torque_scalar(speed, coulomb, stiction, viscous, stiction_velocity, square):
    """Friction torque F(omega) of eq. (19a) or (19b) for one shaft speed (compiled kernel).

    Parameters
    ----------
    speed : float
        Shaft speed omega_r or omega_g [rad/s].
    coulomb, stiction, viscous, stiction_velocity : float
        F_c [N m], F_s [N m], F_v [N m s/rad] and v_s [rad/s] of
        :class:`FrictionParameters`.
    square : float
        :data:`SQUARE_BY_PRODUCT` (``r * r``) or :data:`SQUARE_BY_POW` (``pow(r, 2.0)``)
        for r^2 = (omega / v_s)^2.

    Returns
    -------
    float
        Friction torque [N m], same sign as `speed`; 0 at rest (sgn(0) = 0).

    """
    if speed == 0.0:
        return 0.0
    s = 1.0 if speed > 0.0 else -1.0
    r = speed / stiction_velocity
    # F_c sgn + (F_s - F_c) e^{-r^2} sgn + F_v omega, eq. (19); exp underflows to 0 for
    # large |r|. Multiplying by sgn = +-1 is exact, so (a + b) sgn == a sgn + b sgn.
    rise = stiction - coulomb
    if rise != 0.0:
        r2 = r * r if square == SQUARE_BY_PRODUCT else math.pow(r, square)
        rise = rise * math.exp(-r2)
    # else F_s = F_c (the paper's values): rise is +0.0, and so is +0.0 e^{-r^2} (the
    # exponential is in [0, 1]), so the exponential is skipped with the same bits
    return (coulomb + rise) * s + viscous * speed


@kernel
def _friction_torque_array(speeds, coulomb, stiction, viscous, stiction_velocity, out):
    """Eq. (19) over a flat array of speeds, into `out` (numpy's product square)."""
    for i in range(speeds.size):
        out[i] = friction_torque_scalar(speeds[i], coulomb, stiction, viscous,
                                        stiction_velocity, SQUARE_BY_PRODUCT)


def friction_torque(speed, params):
    """Friction torque F(omega) of eq. (19a) (rotor) or (19b) (generator).

    Parameters
    ----------
    speed : float or array_like
        Shaft speed omega_r or omega_g [rad/s].
    params : FrictionParameters

    Returns
    -------
    float or ndarray
        Friction torque [N m] opposing the motion (same sign as `speed`); a numpy
        scalar for a scalar `speed`.

    Notes
    -----
    Evaluated by :func:`friction_torque_scalar`, squaring as numpy did on the input's
    kind (libm ``pow`` for a scalar, a product for an array; see
    :data:`SQUARE_BY_PRODUCT`).

    """
    w = np.asarray(speed, dtype=float)
    if w.ndim == 0:
        return np.float64(friction_torque_scalar(
            float(w), params.coulomb, params.stiction, params.viscous,
            params.stiction_velocity, SQUARE_BY_POW))
    out = np.empty(w.shape)
    _friction_torque_array(np.ravel(w), params.coulomb, params.stiction, params.viscous,
                           params.stiction_velocity, out.reshape(-1))
    return out

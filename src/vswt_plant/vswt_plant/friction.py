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

__all__ = ['FrictionParameters', 'friction_torque']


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
        Friction torque [N m] opposing the motion (same sign as `speed`).

    """
    w = np.asarray(speed, dtype=float)
    s = np.sign(w)
    torque = (params.coulomb * s
              + (params.stiction - params.coulomb)
              * np.exp(-(w / params.stiction_velocity) ** 2) * s
              + params.viscous * w)
    return torque[()] if torque.ndim == 0 else torque


def _friction_scalar(w, coulomb, stiction, viscous, stiction_velocity):
    """Scalar fast path of :func:`friction_torque` for python floats."""
    if w == 0.0:
        return 0.0
    s = 1.0 if w > 0.0 else -1.0
    r = w / stiction_velocity
    # exp(-r^2) underflows harmlessly to 0 for large |r|
    return (coulomb + (stiction - coulomb) * math.exp(-r * r)) * s + viscous * w

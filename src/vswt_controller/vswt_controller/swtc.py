r"""Standard wind turbine controller (SWTC) of Region II, eq. (84).

.. math::

    T_{g,ref} = (K_{opt}\,\omega_r^2 - D_t\,\omega_r) / \eta_g,
    \qquad K_{opt} = 0.5\,\pi\rho R^5 C_{p,max} / \lambda_{opt}^3

Which side of the gearbox
-------------------------
K_opt omega_r^2 is the aerodynamic torque of the rotor at the optimal tip
speed ratio: with lambda = lambda_opt, eq. (1)-(2) give
T_r = 0.5 rho pi R^2 v^3 C_p,max / omega_r = K_opt omega_r^2.  It is a
**rotor-side** torque (1.94e6 N m at omega_r = 1.26 rad/s).  The generator
torque T_g of eqs (9), (15) and (18b) is **generator-side**: in steady state
eqs (7)-(9) give T_g = T_r / N_g.  The torque demand that balances the rotor at
lambda_opt is therefore K_opt omega_r^2 / N_g (20.0e3 N m at 1.26 rad/s, below
the rated 40.7e3 N m).  Read literally, eq. (84) would ask for 1.94e6 N m,
27 times the actuator limit of 7.13e4 N m, and the controller would sit at the
limit throughout Region II.  The default ``torque_side='generator'`` divides
by N_g; ``'rotor'`` is the literal reading, kept for comparison.

D_t and eta_g
-------------
D_t in eq. (84) is the equivalent rotor-side viscous damping of the drive
train, the loss torque D_t omega_r the generator must not demand; it is **not**
the tower damping D_t of Table A1 that shares its symbol.  In this model the
shaft damping D_s acts only on the twist rate, which is zero in steady state,
so the nominal value is 0.  eta_g is the drive-train efficiency; the paper
states the transmission is lossless (eq. 16), so the default is 1.

In the torque control region the pitch demand stays at its lower limit
(theta_ref = 0 deg).

"""

import math
from dataclasses import dataclass, fields

import numpy as np

from vswt_common.config import Param
from vswt_common.jit import kernel
from vswt_common.parameters import check_fields, param

__all__ = ['SwtcParameters', 'optimal_gain', 'swtc_torque', 'swtc_command', 'SwtcController']

_SIDES = ('generator', 'rotor')

#: The rule of ``SwtcParameters.optimal_gain`` (a number > 0 when given).
_OPTIMAL_GAIN = Param('optimal_gain', 'float', None, 'K_opt', 'N m s^2/rad^2', minimum=0.0,
                      exclusive_minimum=True)


@dataclass(frozen=True)
class SwtcParameters:
    """Settings of the SWTC law eq. (84).

    Each field made by :func:`~vswt_common.parameters.param` is a ROS parameter of the
    ``swtc`` node, its doc, unit and range given there (the one definition).

    Attributes
    ----------
    optimal_gain : float or None
        K_opt [N m s^2/rad^2]; None computes it from the turbine's C_p,max and
        lambda_opt (:attr:`TurbineParameters.optimal_gain_k_opt`). Not a ROS parameter.

    """

    efficiency: float = param(
        1.0, 'eta_g of eq. (84); the model is lossless (eq. 16)',
        minimum=0.0, exclusive_minimum=True, maximum=1.0)
    drivetrain_damping: float = param(
        0.0, 'D_t of eq. (84): equivalent rotor-side viscous damping of the drive train '
        '(not the tower damping of Table A1)', unit='N m s/rad', minimum=0.0)
    torque_side: str = param(
        'generator', 'side K_opt omega_r^2 is applied on: "generator" divides by N_g '
        '(physics of eqs 7-9), "rotor" takes (84) literally', choices=_SIDES)
    optimal_gain: float | None = None

    def __post_init__(self):
        check_fields(self, 'swtc')
        if self.optimal_gain is not None:          # not a ROS parameter: checked by hand
            object.__setattr__(self, 'optimal_gain', _OPTIMAL_GAIN.check(self.optimal_gain,
                                                                         'swtc'))

    @classmethod
    def from_mapping(cls, mapping):
        """Build from a mapping of (a subset of) the field names."""
        known = tuple(f.name for f in fields(cls))
        unknown = sorted(str(k) for k in mapping if k not in known)
        if unknown:
            raise ValueError(f"unknown swtc parameter(s) {', '.join(unknown)}; "
                             f"known parameters are: {', '.join(known)}")
        return cls(**dict(mapping))


def optimal_gain(params, swtc=None):
    """K_opt of eq. (84) [N m s^2/rad^2] (rotor side).

    Parameters
    ----------
    params : TurbineParameters
    swtc : SwtcParameters, optional
        Its `optimal_gain`, if set, overrides the turbine's value.

    """
    if swtc is not None and swtc.optimal_gain is not None:
        return swtc.optimal_gain
    return params.optimal_gain_k_opt


@kernel
def swtc_law(rotor_speed, k_opt, damping, efficiency, gear_ratio, saturate, limit):
    """T_g,ref of eq. (84) for one rotor speed [rad/s].

    ``(k_opt w^2 - damping w) / efficiency``, divided by ``gear_ratio`` (1 for the
    rotor side), clipped to ``±limit`` when ``saturate`` (numpy's clip: NaN kept).
    """
    w = rotor_speed
    torque = (k_opt * w * w - damping * w) / efficiency
    if gear_ratio != 1.0:
        torque = torque / gear_ratio
    if saturate and not math.isnan(torque):
        torque = torque if torque > -limit else -limit
        torque = torque if torque < limit else limit
    return torque


def swtc_torque(rotor_speed, params, swtc=None, saturate=True):
    """Return the generator torque demand T_g,ref of the SWTC law, eq. (84).

    Parameters
    ----------
    rotor_speed : float or array_like
        Measured omega_r [rad/s].
    params : TurbineParameters
        Supplies K_opt (through C_p,max, lambda_opt, rho, R), N_g and the
        torque limit.
    swtc : SwtcParameters, optional
        Law settings; the defaults if omitted.
    saturate : bool, optional
        Clip to |T_g,ref| <= max_generator_torque.

    Returns
    -------
    float or ndarray
        T_g,ref [N m] (generator side unless ``torque_side='rotor'``).

    """
    swtc = SwtcParameters() if swtc is None else swtc
    if isinstance(rotor_speed, (float, int, np.floating, np.integer)):  # one kernel call
        ratio = params.gear_ratio if swtc.torque_side == 'generator' else 1.0
        return float(swtc_law(float(rotor_speed), float(optimal_gain(params, swtc)),
                              float(swtc.drivetrain_damping), float(swtc.efficiency),
                              float(ratio), bool(saturate),
                              float(params.max_generator_torque)))
    w = np.asarray(rotor_speed, dtype=float)
    torque = (optimal_gain(params, swtc) * w * w - swtc.drivetrain_damping * w) / swtc.efficiency
    if swtc.torque_side == 'generator':
        torque = torque / params.gear_ratio
    if saturate:
        torque = np.clip(torque, -params.max_generator_torque, params.max_generator_torque)
    return float(torque) if torque.ndim == 0 else torque


def swtc_command(rotor_speed, params, swtc=None):
    """Full SWTC command ``[theta_ref, T_g,ref]`` for the torque control region.

    The pitch demand is held at ``params.min_pitch_deg`` (0 deg).

    Returns
    -------
    ndarray, shape (2,)

    """
    return np.array([params.min_pitch_deg, swtc_torque(float(rotor_speed), params, swtc)])


class SwtcController:
    """The SWTC as a callable ``controller(t, x) -> u`` for offline simulation.

    Only the measured output y = x[0] = omega_r is used.

    Parameters
    ----------
    params : TurbineParameters
    swtc : SwtcParameters, optional

    """

    def __init__(self, params, swtc=None):
        self.params = params
        self.swtc = SwtcParameters() if swtc is None else swtc

    def __call__(self, t, x):
        """Return the SWTC command for the state ``x`` at time ``t``."""
        return swtc_command(x[0], self.params, self.swtc)

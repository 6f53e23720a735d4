r"""Adaptive quasi-sliding mode controller (QSMC) with RBFNN, eqs (65)-(73).

With S of eq. (59) and the auxiliary surface

.. math::

    \bar S = \dot S + \bar\lambda S                                        \quad (65)

the control is the integral of a switching law, ``u_c = ∫ ū_c dt``, with

.. math::

    \bar u_c = \hat\Upsilon_a^{-1}\Big[-\hat\Upsilon_c + Z_{1d}^{(4)}
        - \mu\{\hat\Upsilon_b + \hat\Upsilon_a u_c - \dddot Z_{1d}\}
        - (\lambda^2 + 2\bar\lambda\lambda)(\hat Z_3 - \ddot Z_{1d})
        - \bar\lambda\lambda^2(\hat Z_2 - \dot Z_{1d}) + \bar u_r\Big]   \quad (68)

``μ = 2λ + λ̄``, ``ū_r = -K̄_r sgn(S̄)``, so that ``dS̄/dt = ū_r`` when the
estimates are exact (69).  ``Υ_a = ā``, ``Υ_b = b̄`` and
``Υ_c = Υ̇_b + Υ̇_a u_c`` come from :mod:`.normal_form`; the RBFNN estimates of
eqs (70)-(71) use the paper's input sets (RBFNN-1: x1, x̂1, x̂5, x̂6, v_w;
RBFNN-2: x1, x̂1..x̂8, v_w; RBFNN-3: those and u_c) and sizes (5, 10, 11), and
adapt by eq. (72) driven by S̄.  (Eqs 67-68 print ``Z⃛1d`` where the
derivation gives the fourth derivative ``Z1d^(4)``; eq. 72 omits the factor
u_c that (73) and the Lyapunov argument put in the law of Ŵ_a.)

Region II: ``T_g,ref = ∫ ū_c``, ``θ_ref = 0``; Region III: ``θ_ref = ∫ ū_c``,
``T_g,ref = 40680.17 N m``.

Discrete realisation and anti-windup
------------------------------------
At each control instant t_k the law (68) is evaluated with the command held
over the previous period, and the integrator is advanced by one period at
once, ``u_c,k = clip(u_c,k-1 + T ū_c,k)``, so the command of step k already
carries the decision of step k (no extra period of delay).  The clip to the
actuator limits *is* the integrator state: it never winds up beyond the
limits, and the law's ``Υ̂_a u_c`` term always sees the command the plant
actually gets.  The integrator starts from the estimate of the controlled
actuator state (x̂8 in Region II, x̂6 in Region III), clipped.

The remaining choices (errors, estimator, sgn, reference derivatives) are the
same as for SMC, see :mod:`.smc`.

"""

from __future__ import annotations

from dataclasses import dataclass

from vswt_common.parameters import param

from .smc import SlidingBase, SlidingParameters

__all__ = ['QsmcParameters', 'QsmcController']


@dataclass(frozen=True)
class QsmcParameters(SlidingParameters):
    """Settings of the QSMC law (68): :class:`~.smc.SlidingParameters` plus these.

    Each field is a ROS parameter of the ``qsmc`` node (``lam_bar`` is ``lambda_bar``,
    ``eta_c`` is ``rbfnn.eta_c``, ...); its doc, unit and range are given by
    :func:`~vswt_common.parameters.param` (the one definition). ``switching_gain`` is
    K_bar_r [rad/s^5] and ``boundary_layer`` is in units of S_bar [rad/s^4].
    """

    PARAM_TEXT = {'surface': 'S_bar', 'surface_units': 'rad/s^4', 'networks': 3}
    NODE = 'qsmc'

    eta_c: float = param(0.001, 'learning rate of RBFNN-3 (Upsilon_c) in eq. (72) (paper: '
                         '0.001)', minimum=0.0, name='rbfnn.eta_c')
    neurons_c: int = param(11, 'neurons of RBFNN-3 (Upsilon_c) (paper: 11)', minimum=1,
                           maximum=1000, name='rbfnn.neurons_c')
    lam_bar: float = param(
        50.0, 'lambda_bar of S_bar = S\' + lambda_bar S, eq. (65) (paper: 50 in Region II, '
        '75 in Region III)', unit='1/s', minimum=0.0, exclusive_minimum=True,
        name='lambda_bar')
    switching_gain: float = param(
        15.0, 'K_bar_r of u_bar_r = -K_bar_r sgn(S_bar), eq. (68) (paper: 15 in Region II, '
        '81 in Region III)', unit='rad/s^5', minimum=0.0, exclusive_minimum=True)


class QsmcController(SlidingBase):
    """QSMC law (68) with RBFNN estimates (70)-(72) on one region, ROS-free.

    Parameters
    ----------
    params : TurbineParameters
    region : {2, 3}
    settings : QsmcParameters, optional
    period : float, optional
        Control period [s].
    """

    def __init__(self, params, region=2, settings=None, period=0.01):
        settings = QsmcParameters() if settings is None else settings
        mu = 2.0 * settings.lam + settings.lam_bar
        super().__init__(params, region, settings, period, 'abc', mu)
        self.mu = mu

    def step(self, t, y, xhat, wind_speed, disturbance=None) -> tuple[float, float]:
        """One control step (same arguments and result as :meth:`SmcController.step`)."""
        out = self.law_step(y, xhat, wind_speed, disturbance)     # (59)-(72), one kernel
        S, S_bar, e, u_bar, raw, ups_a, ups_b, ups_c, _ = out.tolist()   # slots D_*
        u0, u1 = self.u.tolist()
        self.diagnostics = {'S': S, 'S_bar': S_bar, 'e': e, 'u_bar': u_bar,
                            'u_c_unclipped': raw, 'upsilon_a': ups_a, 'upsilon_b': ups_b,
                            'upsilon_c': ups_c, 'saturated': (u1 if self.index else u0) != raw}
        return u0, u1


# ======================================================================================
# In-process studies: the laws on the model of vswt_plant, without ROS
# ======================================================================================

#: The paper's winds: 4 sin(0.1 t) + 7 (Region II), 7 sin(0.1 t) + 18 (Region III) [m/s].
PAPER_WIND = {2: (7.0, 4.0, 0.1), 3: (18.0, 7.0, 0.1)}
#: The paper's initial plant state [1.26 0 0 0 0 0 0 0].
PAPER_X0 = (1.26, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
CONTROLLERS = ('qsmc', 'smc')


def config_dir():
    """Return the ``config/`` that holds ``variants/`` (:func:`vswt_common.config.find_config`)."""
    from pathlib import Path

    from vswt_common.config import find_config
    return Path(find_config('variants')).parent


def variant_files(controller: str, variant: str, region: int) -> list:
    """``config/variants/<variant>/<controller>.yaml`` and ``..._region3.yaml`` (if any)."""
    base = config_dir() / 'variants' / variant
    files = [base / f'{controller}.yaml']
    extra = base / f'{controller}_region{region}.yaml'
    if extra.is_file():
        files.append(extra)
    return [str(f) for f in files if f.is_file()]


def settings_from_files(controller: str, files, overrides=None):
    """Return validated law settings from ROS parameter files (as the node would read them).

    Parameters
    ----------
    controller : {'qsmc', 'smc'}
    files : list of str
        Parameter files, later ones winning.
    overrides : dict, optional
        ``{parameter name: value}`` applied last.

    Returns
    -------
    QsmcParameters or SmcParameters
    """
    from vswt_common.config import ParamsFile, load_params_file, validate_node_parameters
    from vswt_common.parameters import from_parameters, schema_of

    from .smc import SmcParameters
    sources = [load_params_file(f) for f in files]
    if overrides:
        sources.append(ParamsFile('<overrides>', {controller: dict(overrides)}))
    cls = QsmcParameters if controller == 'qsmc' else SmcParameters
    values = validate_node_parameters(controller, sources, schema_of(cls))
    return from_parameters(cls, values)


def make_controller(params, controller, region, settings=None, period=0.01):
    """Return a :class:`QsmcController` or :class:`~.smc.SmcController`."""
    from .smc import SmcController
    cls = QsmcController if controller == 'qsmc' else SmcController
    return cls(params, region, settings, period)


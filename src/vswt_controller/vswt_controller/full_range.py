r"""Full-range laws: one of the paper's Region II laws and one of its Region III laws, switched.

========== ============================== ======================================
law        below rated (Region II)        above rated (Region III)
========== ============================== ======================================
swtc_pi    SWTC, eq. (84) (``swtc.*``)    PI, eq. (85) (``pi.*``)
qft_full   QFT, eq. (86a)                 QFT, eq. (86b) (one ``qft`` parameter set)
smc_full   SMC, eq. (63) (``region2.*``)  SMC, eq. (63) (``region3.*``)
qsmc_full  QSMC, eq. (68) (``region2.*``) QSMC, eq. (68) (``region3.*``)
========== ============================== ======================================

Each sub-law is the single-region law's own step (:mod:`.steps`), built from the node's
parameters under its prefix, so a full-range law whose wind never leaves one region gives
that region's law bit for bit. Which one runs is decided each step by
:class:`~.region_switch.RegionSwitch` (``switch.*``), and the command is handed over
without a bump (:class:`~.region_switch.CommandTransfer` and the functions here):

* **PI (85)**: its integral is back-calculated so that its unclipped output equals the
  pitch last commanded, I = (theta_last / s - K_p e1) / K_i, with s = 180/pi for gains in
  rad: the pitch loop starts from the pitch actually commanded (0 deg from Region II).
* **SWTC (84)**: no state; the offset fades out.
* **QFT (86a/b)**: the incoming filter's integrator mode starts at 0, as a fresh
  filter's, and its lag mode so that its output C_d x + D_d e equals the command last sent
  of the input it controls (torque for 86a, pitch for 86b); the filter's own pole then
  removes that difference (time constants 0.68 s and 0.89 s). The integrators of (86a/b)
  are weak (r_0 = -170 N m and -7026 deg per rad): a difference put there would stay for
  minutes.
* **SMC (63), QSMC (68)**: the incoming law's command vector starts from the command last
  sent for the input it controls (QSMC's integral u_c = int u_bar_c starts there) and its
  fixed input at its own value; the wind's polynomial fit (reference and wind derivatives)
  is fed every step, active or not, so the derivatives are continuous at the switch; the
  RBFNN weights of the inactive law are not adapted (its step is not run).

What is left (a different fixed input, an SMC's command computed afresh) fades out over
``switch.transfer_time``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vswt_common.parameters import nested

from .pi import PiParameters
from .qft import QftParameters
from .qsmc import QsmcParameters
from .region_switch import RegionSwitchParameters
from .smc import SmcParameters
from .swtc import SwtcParameters

__all__ = ['SwtcPiParameters', 'QftFullParameters', 'SmcFullParameters',
           'QsmcFullParameters', 'SUB_LAWS', 'FULL_RANGE_LAWS', 'variant_parameters',
           'sub_values', 'hand_over_pi', 'hand_over_qft', 'hand_over_sliding']


@dataclass(frozen=True)
class SwtcPiParameters:
    """Settings of ``swtc_pi``: SWTC (``swtc.*``), PI (``pi.*``), the switch (``switch.*``)."""

    swtc: SwtcParameters = nested(SwtcParameters, 'swtc')
    pi: PiParameters = nested(PiParameters, 'pi')
    switch: RegionSwitchParameters = nested(RegionSwitchParameters, 'switch')


@dataclass(frozen=True)
class QftFullParameters(QftParameters):
    """Settings of ``qft_full``: the QFT parameters (both filters) and ``switch.*``."""

    switch: RegionSwitchParameters = nested(RegionSwitchParameters, 'switch')


@dataclass(frozen=True)
class SmcFullParameters:
    """Settings of ``smc_full``: SMC of each region (``region2.*``, ``region3.*``), the switch."""

    PARAM_TEXT = SmcParameters.PARAM_TEXT

    region2: SmcParameters = nested(SmcParameters, 'region2')
    region3: SmcParameters = nested(SmcParameters, 'region3')
    switch: RegionSwitchParameters = nested(RegionSwitchParameters, 'switch')


@dataclass(frozen=True)
class QsmcFullParameters:
    """Settings of ``qsmc_full``: QSMC of each region (``region2.*``, ``region3.*``), the switch."""

    PARAM_TEXT = QsmcParameters.PARAM_TEXT

    region2: QsmcParameters = nested(QsmcParameters, 'region2')
    region3: QsmcParameters = nested(QsmcParameters, 'region3')
    switch: RegionSwitchParameters = nested(RegionSwitchParameters, 'switch')


#: Full-range law -> its (parameter prefix, single-region law, region) below and above
#: rated. The single-region law's variant files (``config/variants/<v>/<law>.yaml`` and
#: ``<law>_region<r>.yaml``) give the sub-law's parameters under the prefix.
SUB_LAWS = {
    'swtc_pi': (('swtc.', 'swtc', 2), ('pi.', 'pi', 3)),
    'qft_full': (('', 'qft', 2), ('', 'qft', 3)),
    'smc_full': (('region2.', 'smc', 2), ('region3.', 'smc', 3)),
    'qsmc_full': (('region2.', 'qsmc', 2), ('region3.', 'qsmc', 3)),
}
FULL_RANGE_LAWS = tuple(SUB_LAWS)


def _merge(base: dict, top: dict) -> dict:
    """Return ``base`` with ``top`` merged into it, nested mappings key by key."""
    out = dict(base)
    for key, value in top.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def variant_parameters(law: str, variant: str) -> dict:
    """Return the ``ros__parameters`` of full-range ``law`` in a variant of the paper's laws.

    Composed from the single-region laws' variant files, each under its prefix (so each
    number stays in one file): ``config/variants/<variant>/<sub>.yaml`` and, on top,
    ``<sub>_region<r>.yaml`` of the sub-law's region; then the full-range law's own
    ``<law>.yaml`` if there is one.
    """
    import os

    import yaml

    from vswt_common.config import ConfigError, find_config

    def section(name: str, node: str) -> dict:
        try:
            path = find_config(os.path.join('variants', variant, name))
        except ConfigError:
            return {}
        with open(path, encoding='utf-8') as f:
            data = yaml.safe_load(f) or {}
        return (data.get(node) or {}).get('ros__parameters') or {}

    out: dict = {}
    for prefix, sub, region in SUB_LAWS[law]:
        own = _merge(section(f'{sub}.yaml', sub), section(f'{sub}_region{region}.yaml', sub))
        if prefix:
            own = {prefix.rstrip('.'): own}
        out = _merge(out, own)
    return _merge(out, section(f'{law}.yaml', law))


def sub_values(values: dict, prefix: str, region: int) -> dict:
    """Return the parameter values of a sub-law: those under ``prefix``, unprefixed.

    Every other value (``control_period``, ``uncertainty``, ...) is kept; ``region`` is
    the sub-law's.
    """
    out = {k: v for k, v in values.items() if not (prefix and k.startswith(prefix))}
    if prefix:
        out.update({k[len(prefix):]: v for k, v in values.items() if k.startswith(prefix)})
    out['region'] = region
    return out


def hand_over_pi(law, pitch_deg: float, rotor_speed: float) -> None:
    """Back-calculate the PI integral (85) so that its next output is ``pitch_deg``."""
    if law.pi.ki == 0.0:
        return
    e = law.error(rotor_speed)
    law.integral = (pitch_deg / law.scale - law.pi.kp * e) / law.pi.ki


def hand_over_qft(law, value: float, rotor_speed: float, wind_speed: float) -> None:
    """Set the QFT filter so that its next output is ``value`` (its input's unit).

    ``value`` is the generator torque [N m] (86a) or the pitch [deg] (86b). The integrator
    mode starts at 0, as a fresh filter's; the first stable (lag) mode carries the
    difference, which the filter's own pole then removes (1/1.468 s for 86a, 1/1.118 s for
    86b); any other stable mode starts at its steady state for the present error. (The
    integrator of either filter is weak, r_0 = -170 and -7026 per rad: a difference put
    there would stay for minutes.)
    """
    f = law.filter
    Ad, Bd, Cd, Dd = f.discrete
    e = law.error(rotor_speed, wind_speed)
    target = value / law.scale if law.region == 3 else value
    state = np.zeros_like(f.state)
    lags = [i for i in range(state.size) if not f.integrator_modes[i]]
    if not f.modal or not lags:
        return                          # no mode to carry the difference: the offset does
    for i in lags[1:]:
        state[i] = Bd[i] * e / (1.0 - Ad[i, i])
    first = lags[0]
    if Cd[first] != 0.0:
        rest = float(Cd @ state) + Dd * e
        state[first] = (target - rest) / Cd[first]
    f.state[:] = state


def hand_over_sliding(law, pitch_deg: float, torque: float) -> None:
    """Start a sliding law's command (SMC, QSMC) from the command last sent.

    Its controlled input starts at the value last commanded, its fixed input at its own
    value (theta_ref = min pitch in Region II, the rated torque in Region III).
    """
    u = law.u
    u[0], u[1] = pitch_deg, torque
    u[1 - law.index] = law.fixed_input
    for i in range(2):
        u[i] = min(max(u[i], law.lower[i]), law.upper[i])
    law._started = True

"""The per-step work of the controller nodes, without ROS: one law step per controller.

A controller node (:class:`.controller_node.ControllerNode` and its subclasses) and the
ROS-free engine (:mod:`vswt_bringup.engine`) both build a law step from the node's
validated parameters and call :meth:`LawStep.compute` with the values of the step's
inputs (the float64 values their messages carry), then clip the command to the actuator
limits with :func:`saturate_output`. So a law gives the same command in both, bit for bit.

Inputs by name (a law's ``inputs``): ``rotor_speed`` (float, rad/s), ``wind`` (float, the
control side's v_w, m/s), ``state_estimate`` (x_hat, ndarray (8,)), ``disturbance_estimate``
(T_hat_Fd, ndarray (8,)).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from vswt_common import topics
from vswt_common.config import ConfigError, find_config
from vswt_common.parameters import from_parameters
from vswt_common.simtime import period_to_ns

from .full_range import SUB_LAWS, hand_over_pi, hand_over_qft, hand_over_sliding, sub_values
from .openloop import OpenLoopParameters
from .pi import PiController, PiParameters
from .qft import QftController, QftParameters
from .qsmc import QsmcController, QsmcParameters
from .region_switch import CommandTransfer, RegionSwitch, RegionSwitchParameters
from .smc import SmcController, SmcParameters
from .swtc import SwtcParameters, swtc_torque

#: Input name -> the topic that carries it.
INPUT_TOPICS = {
    'rotor_speed': topics.ROTOR_SPEED,
    'wind': topics.WIND,
    'state_estimate': topics.STATE_ESTIMATE,
    'disturbance_estimate': topics.DISTURBANCE_ESTIMATE,
}


def saturate_output(turbine, pitch_ref_deg: float, generator_torque_ref: float
                    ) -> tuple[float, float]:
    """Return the command clipped to the actuator limits of ``config/turbine.yaml``."""
    t = turbine
    return (float(min(max(pitch_ref_deg, t.min_pitch_deg), t.max_pitch_deg)),
            float(min(max(generator_torque_ref, -t.max_generator_torque),
                      t.max_generator_torque)))


class ControllerFault(RuntimeError):
    """The law cannot go on (e.g. ROSCO's aviFAIL < 0): the run stops with this reason."""


class LawStep:
    """Base of the law steps: ``inputs`` names what :meth:`compute` is given."""

    inputs: tuple[str, ...] = ('rotor_speed',)

    def __init__(self, setup, name: str, period_s: float):
        self.name = name
        self.turbine = setup.turbine
        self.params = setup.values
        self.period_s = period_s

    def compute(self, time_s: float, inputs: dict) -> tuple[float, float]:
        """Return ``(pitch_ref_deg, generator_torque_ref)`` for step ``time_s``."""
        raise NotImplementedError

    def close(self) -> None:
        """Release what the law holds (nothing by default)."""


class SwtcStep(LawStep):
    """T_g,ref = (K_opt omega_r^2 - D_t omega_r) / eta_g, eq. (84); theta_ref = 0."""

    def __init__(self, setup, name: str, period_s: float):
        super().__init__(setup, name, period_s)
        self.law = from_parameters(SwtcParameters, self.params)

    def compute(self, time_s, inputs):
        """Return ``(pitch_ref_deg, generator_torque_ref)`` for step ``time_s``."""
        return 0.0, swtc_torque(inputs['rotor_speed'], self.turbine, self.law)


class PiStep(LawStep):
    """theta_ref of eq. (85) from omega_r; T_g,ref = rated. Region III only."""

    def __init__(self, setup, name: str, period_s: float):
        if setup.values['region'] != 3:
            raise ConfigError(f'node {name!r}: the PI law (85) is the Region III pitch '
                              f'comparator; set region: 3 (got region: '
                              f'{setup.values["region"]})')
        super().__init__(setup, name, period_s)
        self.law = PiController(self.turbine, period_s, from_parameters(PiParameters,
                                                                        self.params))

    def compute(self, time_s, inputs):
        """Return ``(pitch_ref_deg, generator_torque_ref)`` for step ``time_s``."""
        return self.law.step(inputs['rotor_speed'])


class QftStep(LawStep):
    """Eq. (86a) or (86b) as a discrete LTI filter of the rotor-speed error."""

    inputs = ('rotor_speed', 'wind')

    def __init__(self, setup, name: str, period_s: float):
        super().__init__(setup, name, period_s)
        self.law = QftController(self.turbine, self.params['region'], period_s,
                                 from_parameters(QftParameters, self.params))

    def compute(self, time_s, inputs):
        """Return ``(pitch_ref_deg, generator_torque_ref)`` for step ``time_s``."""
        return self.law.step(inputs['rotor_speed'], inputs['wind'])


class SlidingStep(LawStep):
    """Shared step of QSMC (eq. 68) and SMC (eq. 63) on the SMO's and NFDO's estimates."""

    inputs = ('rotor_speed', 'wind', 'state_estimate', 'disturbance_estimate')
    law_class: type = SmcController
    settings_class: type = SmcParameters

    def __init__(self, setup, name: str, period_s: float):
        super().__init__(setup, name, period_s)
        try:
            self.settings = from_parameters(self.settings_class, self.params)
            self.law = self.law_class(self.turbine, self.params['region'], self.settings,
                                      period_s)
        except ValueError as exc:       # a combination the schema alone cannot reject
            raise ConfigError(f'{name}: {exc}') from None

    def describe(self) -> str:
        """Return the one-line description the node logs at start."""
        s = self.settings
        return (f'{self.name}: region {self.law.region}, lambda {s.lam:g}'
                + (f', lambda_bar {s.lam_bar:g}' if hasattr(s, 'lam_bar') else '')
                + f', switching gain {s.switching_gain:g} ({s.switching}), reaching gain '
                f'{s.reaching_gain:g}, estimator {s.estimator}')

    def compute(self, time_s, inputs):
        """Return ``(pitch_ref_deg, generator_torque_ref)`` for step ``time_s``."""
        return self.law.step(time_s, inputs['rotor_speed'], inputs['state_estimate'],
                             inputs['wind'], inputs['disturbance_estimate'])


class SmcStep(SlidingStep):
    """u_c of eq. (63)."""

    law_class = SmcController
    settings_class = SmcParameters


class QsmcStep(SlidingStep):
    """u_c = ∫ u_bar_c, u_bar_c of eq. (68), with the RBFNNs of (70)-(72)."""

    law_class = QsmcController
    settings_class = QsmcParameters


class OpenLoopStep(LawStep):
    """u1 = pitch(t), u2 = torque(t): the paper's SMO test input, whatever the measurement."""

    def __init__(self, setup, name: str, period_s: float):
        super().__init__(setup, name, period_s)
        settings = from_parameters(OpenLoopParameters, self.params)
        self.pitch = settings.pitch
        self.torque = settings.torque

    def compute(self, time_s, inputs):
        """Return ``(pitch_ref_deg, generator_torque_ref)`` for step ``time_s``."""
        return self.pitch(time_s), self.torque(time_s)


class FullRangeStep(LawStep):
    """A Region II law below rated, a Region III law above, switched without a bump.

    The sub-laws are the single-region steps above, built from the node's parameters
    under their prefixes (:data:`.full_range.SUB_LAWS`); the region of each step comes
    from :class:`.region_switch.RegionSwitch` on the control side's wind, the hand-over
    from :meth:`hand_over` and :class:`.region_switch.CommandTransfer`
    (:mod:`.full_range`). ``switches`` counts the switches so far.
    """

    #: The single-region steps below and above rated (set by the subclasses).
    below_class: type = LawStep
    above_class: type = LawStep

    def __init__(self, setup, name: str, period_s: float):
        super().__init__(setup, name, period_s)
        (below_prefix, _, below_region), (above_prefix, _, above_region) = SUB_LAWS[name]
        self.laws = {}
        for region, prefix, cls in ((below_region, below_prefix, self.below_class),
                                    (above_region, above_prefix, self.above_class)):
            values = sub_values(self.params, prefix, region)
            self.laws[region] = cls(SimpleNamespace(turbine=self.turbine, values=values),
                                    name, period_s)
        settings = from_parameters(RegionSwitchParameters, self.params, 'switch.')
        try:
            self.switch = RegionSwitch(settings, self.turbine, period_s)
        except ValueError as exc:
            raise ConfigError(f'{name}: {exc}') from None
        self.transfer = CommandTransfer(period_s, settings.transfer_time)
        self.region = 0
        self.switches = 0
        self.last = (0.0, 0.0)

    def hand_over(self, law, inputs) -> None:
        """Give the incoming ``law`` the state that continues ``self.last`` (no state here)."""

    def idle(self, law, inputs) -> None:
        """Keep the inactive ``law`` current (nothing by default)."""

    def compute(self, time_s, inputs):
        """Return ``(pitch_ref_deg, generator_torque_ref)`` for step ``time_s``."""
        region = self.switch.update(inputs['wind'])
        law = self.laws[region]
        switched = self.region not in (0, region)
        if switched:
            self.hand_over(law, inputs)
        command = saturate_output(self.turbine, *law.compute(time_s, inputs))
        if switched:
            self.switches += 1
            self.transfer.start(self.last, command)
        command = saturate_output(self.turbine, *self.transfer.apply(*command))
        for r, other in self.laws.items():
            if r != region:
                self.idle(other, inputs)
        self.region = region
        self.last = command
        return command

    def close(self) -> None:
        """Release both laws."""
        for law in self.laws.values():
            law.close()


class SwtcPiStep(FullRangeStep):
    """SWTC (84) below rated, PI (85) above; the PI integral back-calculated at a switch."""

    inputs = ('rotor_speed', 'wind')
    below_class = SwtcStep
    above_class = PiStep

    def hand_over(self, law, inputs):
        """Start the PI integral from the pitch last commanded."""
        if isinstance(law, PiStep):
            hand_over_pi(law.law, self.last[0], inputs['rotor_speed'])


class QftFullStep(FullRangeStep):
    """QFT (86a) below rated, (86b) above; the incoming filter started from the command."""

    inputs = ('rotor_speed', 'wind')
    below_class = QftStep
    above_class = QftStep

    def hand_over(self, law, inputs):
        """Set the incoming filter's states so that it continues the command."""
        value = self.last[1] if law.law.region == 2 else self.last[0]
        hand_over_qft(law.law, value, inputs['rotor_speed'], inputs['wind'])


class SlidingFullStep(FullRangeStep):
    """SMC or QSMC of each region; the incoming law's command started from the last one."""

    inputs = SlidingStep.inputs

    def hand_over(self, law, inputs):
        """Start the incoming law's command vector from the command last sent."""
        hand_over_sliding(law.law, *self.last)

    def idle(self, law, inputs):
        """Feed the inactive law's wind fit (its reference and wind derivatives)."""
        law.law.wind_derivatives.update(inputs['wind'])

    def describe(self) -> str:
        """Return the one-line description the node logs at start."""
        return '; '.join(law.describe() for law in self.laws.values())


class SmcFullStep(SlidingFullStep):
    """SMC (63) of Region II below rated, of Region III above."""

    below_class = SmcStep
    above_class = SmcStep


class QsmcFullStep(SlidingFullStep):
    """QSMC (68) of Region II below rated, of Region III above."""

    below_class = QsmcStep
    above_class = QsmcStep


def resolve_discon_file(value: str) -> str:
    """Return the DISCON.IN to load: ``value``, or config/rosco/DISCON.IN when empty."""
    if value:
        return value
    return find_config('rosco/DISCON.IN')


class RoscoStep(LawStep):
    """NREL's ROSCO (torque and pitch) from omega_r and the control side's wind.

    Called every ``rosco_period`` (a whole multiple of the control period); its last
    commands are held in between. See :mod:`.rosco_node` for what ROSCO is given.
    """

    inputs = ('rotor_speed', 'wind')

    def __init__(self, setup, name: str, period_s: float):
        from .discon import DisconError, RoscoController, RoscoParameters
        values = setup.values
        settings = from_parameters(RoscoParameters, values)
        control_ns = period_to_ns(values['control_period'])
        rosco_ns = period_to_ns(settings.rosco_period)
        if rosco_ns % control_ns:
            raise ConfigError(f'node {name!r}: rosco_period {settings.rosco_period:g} s is '
                              f'not a whole multiple of control_period '
                              f'{values["control_period"]:g} s; set rosco_period to k * '
                              f'control_period')
        discon = resolve_discon_file(settings.discon_file)
        try:
            self.rosco = RoscoController(discon, rosco_ns * 1e-9,
                                         debug_root=settings.debug_root or None)
        except DisconError as exc:
            raise ConfigError(f'node {name!r}: {exc}') from None
        super().__init__(setup, name, period_s)
        self.discon_file = discon
        self.dt_s = rosco_ns * 1e-9
        self._every = rosco_ns // control_ns
        self._steps = 0
        self._pitch_rad = 0.0
        self._torque = 0.0
        self._faulted = False

    @property
    def call_every(self) -> int:
        """Control periods per ROSCO call (``rosco_period / control_period``)."""
        return self._every

    def held_state(self) -> tuple[float, float, int, bool]:
        """Return ``(pitch_rad, torque, steps, faulted)``: ROSCO's last commands, held.

        The steps counted so far and whether ROSCO failed; :meth:`set_held_state` sets them
        (the core engine's compiled loop steps them on in its kernel).
        """
        return self._pitch_rad, self._torque, self._steps, self._faulted

    def set_held_state(self, pitch_rad: float, torque: float, steps: int,
                       faulted: bool = False) -> None:
        """Set ROSCO's held commands, the step count and its fault (see :meth:`held_state`)."""
        self._pitch_rad, self._torque, self._steps = float(pitch_rad), float(torque), int(steps)
        self._faulted = bool(faulted)

    def measurements(self, rotor_speed: float, wind_speed: float):
        """Return what ROSCO is given at this call (see :mod:`.rosco_node`)."""
        from .discon import Measurements
        generator_speed = self.turbine.gear_ratio * rotor_speed
        return Measurements(rotor_speed=rotor_speed, generator_speed=generator_speed,
                            generator_torque=self._torque, pitch_rad=self._pitch_rad,
                            wind_speed=wind_speed,
                            electrical_power=self._torque * generator_speed,
                            mechanical_power=self._torque * generator_speed)

    def compute(self, time_s, inputs):
        """Return ``(pitch_ref_deg, generator_torque_ref)``; ROSCO's error raises a fault."""
        from .discon import DisconError
        if self._steps % self._every == 0 and not self._faulted:
            m = self.measurements(inputs['rotor_speed'], inputs['wind'])
            try:
                self._pitch_rad, self._torque = self.rosco.step(time_s, m)
            except DisconError as exc:
                self._faulted = True
                raise ControllerFault(str(exc)) from None
            if not (math.isfinite(self._pitch_rad) and math.isfinite(self._torque)):
                self._faulted = True
                raise ControllerFault(f'ROSCO returned a non-finite command at t = '
                                      f'{time_s:g} s (pitch {self._pitch_rad}, torque '
                                      f'{self._torque})')
        self._steps += 1
        return math.degrees(self._pitch_rad), self._torque

    def close(self) -> None:
        """Make ROSCO's last call, then unload it."""
        self.rosco.finish(self._steps * self.period_s, self.measurements(0.0, 0.0))
        self.rosco.close()


def input_values(key: str, msg):
    """Return the value of input ``key`` carried by its message ``msg`` (for :meth:`compute`)."""
    if key == 'rotor_speed':
        return msg.rotor_speed
    if key == 'wind':
        return msg.wind_speed
    if key == 'state_estimate':
        from vswt_common.state import state_from_message
        return state_from_message(msg)
    if key == 'disturbance_estimate':
        return np.asarray(msg.disturbance, dtype=float)
    raise KeyError(key)

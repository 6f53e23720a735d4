"""ROSCO node: NREL's Reference OpenSource Controller on the vswt plant, same topics.

ROSCO (the compiled controller of the ``rosco`` wheel, through :mod:`.discon`) controls
torque and pitch together in every region, so one node serves Region II and III. It is
called every ``rosco_period`` (its own DT, default 0.01 s, a whole multiple of the control
period) on the simulation clock; between calls its last commands are held, and every
control step publishes ``/command`` like any other controller.

What ROSCO is given (the plant measures only the rotor speed, see docs/rosco.md):

* rotor speed: ``/rotor_speed``;
* generator speed: N_g omega_r (the plant does not measure it; with the shaft stiffness
  of Table A1 the twist rate is small, and the SMO's omega_g estimate carries the
  start-up error of Table 1, so it is not used);
* hub wind (avrSWAP 27, a nacelle anemometer): ``/wind``. ROSCO uses it only to start its
  wind speed estimator and when that estimator leaves its bounds;
* measured pitch and torque: ROSCO's own previous commands (after the first call ROSCO
  feeds back its own pitch command anyway), electrical power T_g,ref N_g omega_r;
* tower-top acceleration: 0 (not measured; used only by floating feedback, which is off).

Commands: pitch avrSWAP(45) [rad] -> ``pitch_ref_deg``, torque avrSWAP(47) [N m] ->
``generator_torque_ref``, both clamped to the turbine's limits by the base class. A ROSCO
error (aviFAIL < 0) stops the run with ROSCO's message as the fault reason.
"""

import math

from vswt_common.config import ConfigError, find_config
from vswt_common.lockstep import NodeSetup, period_to_ns
from vswt_common.parameters import from_parameters
from vswt_common.runner import run_standalone

from .controller_node import ControllerNode
from .discon import DisconError, Measurements, RoscoController, RoscoParameters


def resolve_discon_file(value: str) -> str:
    """Return the DISCON.IN to load: ``value``, or config/rosco/DISCON.IN when empty."""
    if value:
        return value
    return find_config('rosco/DISCON.IN')


class RoscoNode(ControllerNode):
    """ROSCO (torque and pitch) from /rotor_speed and /wind."""

    inputs = ('rotor_speed', 'wind')

    def __init__(self, setup: NodeSetup, name: str = 'rosco'):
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
        try:
            super().__init__(setup, name)
        except BaseException:
            self.rosco.close()               # no private library copy left behind
            raise
        self.discon_file = discon
        self._every = rosco_ns // control_ns
        self._steps = 0
        self._pitch_rad = 0.0
        self._torque = 0.0
        self._faulted = False
        self.get_logger().info(f'ROSCO from {discon}, DT {rosco_ns * 1e-9:g} s')

    def measurements(self, rotor_speed: float, wind_speed: float) -> Measurements:
        """Return what ROSCO is given at this call (see the module docstring)."""
        generator_speed = self.turbine.gear_ratio * rotor_speed
        return Measurements(rotor_speed=rotor_speed, generator_speed=generator_speed,
                            generator_torque=self._torque, pitch_rad=self._pitch_rad,
                            wind_speed=wind_speed,
                            electrical_power=self._torque * generator_speed,
                            mechanical_power=self._torque * generator_speed)

    def compute(self, time_s, inputs):
        """Return ``(pitch_ref_deg, generator_torque_ref)`` for step ``time_s``."""
        if self._steps % self._every == 0 and not self._faulted:
            m = self.measurements(inputs['rotor_speed'].rotor_speed,
                                  inputs['wind'].wind_speed)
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

    def _step(self, stamp_ns, got):
        try:
            super()._step(stamp_ns, got)
        except ControllerFault as exc:
            self.fault(stamp_ns, f'rosco: {exc}')

    def close(self):
        """Make ROSCO's last call, then unload it."""
        self.rosco.finish(self._steps * self.period_s, self.measurements(0.0, 0.0))
        self.rosco.close()


class ControllerFault(RuntimeError):
    """ROSCO cannot go on: the run stops with this reason."""


def main(argv=None):
    """Run the ROSCO controller node (console script)."""
    raise SystemExit(run_standalone('vswt-rosco', 'rosco', RoscoNode, argv))


if __name__ == '__main__':
    main()

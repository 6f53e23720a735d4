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

from vswt_common.lockstep import NodeSetup
from vswt_common.runner import run_standalone

from .controller_node import ControllerNode
from .steps import ControllerFault, RoscoStep, resolve_discon_file

__all__ = ['RoscoNode', 'ControllerFault', 'resolve_discon_file', 'main']


class RoscoNode(ControllerNode):
    """ROSCO (torque and pitch) from /rotor_speed and /wind."""

    step_class = RoscoStep

    def __init__(self, setup: NodeSetup, name: str = 'rosco'):
        super().__init__(setup, name)
        self.rosco = self.core.rosco
        self.discon_file = self.core.discon_file
        self.get_logger().info(f'ROSCO from {self.discon_file}, DT {self.core.dt_s:g} s')

    def _step(self, stamp_ns, got):
        try:
            super()._step(stamp_ns, got)
        except ControllerFault as exc:
            self.fault(stamp_ns, f'rosco: {exc}')


def main(argv=None):
    """Run the ROSCO controller node (console script)."""
    raise SystemExit(run_standalone('vswt-rosco', 'rosco', RoscoNode, argv))


if __name__ == '__main__':
    main()

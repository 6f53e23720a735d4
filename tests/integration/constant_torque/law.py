"""The constant-torque law: theta_ref = 0 deg, T_g,ref = a constant (ROS-free)."""

from dataclasses import dataclass

from vswt_common.parameters import from_parameters, param
from vswt_controller.steps import LawStep


@dataclass(frozen=True)
class ConstantTorqueParameters:
    """Settings of the constant-torque law (the ``constant_torque`` section)."""

    generator_torque_nm: float = param(1000.0, 'the generator torque reference, held',
                                       unit='N m', minimum=0.0)


class ConstantTorqueStep(LawStep):
    """T_g,ref = ``generator_torque_nm`` at every step, from the rotor speed's stamp."""

    inputs = ('rotor_speed',)

    def __init__(self, setup, name: str, period_s: float):
        super().__init__(setup, name, period_s)
        self.law = from_parameters(ConstantTorqueParameters, self.params)

    def compute(self, time_s, inputs):
        """Return ``(pitch_ref_deg, generator_torque_ref)`` for step ``time_s``."""
        return 0.0, self.law.generator_torque_nm

"""Open-loop excitation: u1 = u2 = 0.5 sin(0.5 t), the paper's SMO test input.

Each input is ``offset + amplitude sin(frequency t + phase)``; the paper's observer test
uses ``u1 = u2 = 0.5 sin(0.5 t)`` (pitch in deg, torque in N m).
"""

import math
from dataclasses import dataclass

from vswt_common.jit import kernel
from vswt_common.parameters import param


@kernel
def sinusoid(t, offset, amplitude, frequency, phase):
    """``offset + amplitude sin(frequency t + phase)``."""
    return offset + amplitude * math.sin(frequency * t + phase)


@dataclass(frozen=True)
class Sinusoid:
    """``offset + amplitude sin(frequency t + phase)``."""

    offset: float = 0.0
    amplitude: float = 0.5
    frequency: float = 0.5
    phase: float = 0.0

    def __call__(self, t: float) -> float:
        """Return the value at time ``t`` [s]."""
        return sinusoid(float(t), float(self.offset), float(self.amplitude),
                        float(self.frequency), float(self.phase))


@dataclass(frozen=True)
class OpenLoopParameters:
    """Settings of the open-loop node: u1 (pitch) and u2 (torque) as :class:`Sinusoid`.

    Each field is a ROS parameter of the ``openloop`` node (``pitch_offset`` is
    ``pitch.offset``, ...); its doc, unit and range are given by
    :func:`~vswt_common.parameters.param` (the one definition).
    """

    pitch_offset: float = param(0.0, 'u1 = offset + amplitude sin(frequency t + phase)',
                                unit='deg', name='pitch.offset')
    pitch_amplitude: float = param(0.5, 'amplitude of u1 (the paper\'s SMO test: 0.5)',
                                   unit='deg', name='pitch.amplitude')
    pitch_frequency: float = param(0.5, 'angular frequency of u1', unit='rad/s', minimum=0.0,
                                   name='pitch.frequency')
    pitch_phase: float = param(0.0, 'phase of u1', unit='rad', name='pitch.phase')
    torque_offset: float = param(0.0, 'u2 = offset + amplitude sin(frequency t + phase)',
                                 unit='N m', name='torque.offset')
    torque_amplitude: float = param(0.5, 'amplitude of u2 (the paper\'s SMO test: 0.5)',
                                    unit='N m', name='torque.amplitude')
    torque_frequency: float = param(0.5, 'angular frequency of u2', unit='rad/s',
                                    minimum=0.0, name='torque.frequency')
    torque_phase: float = param(0.0, 'phase of u2', unit='rad', name='torque.phase')

    @property
    def pitch(self) -> Sinusoid:
        """u1 [deg]."""
        return Sinusoid(self.pitch_offset, self.pitch_amplitude, self.pitch_frequency,
                        self.pitch_phase)

    @property
    def torque(self) -> Sinusoid:
        """u2 [N m]."""
        return Sinusoid(self.torque_offset, self.torque_amplitude, self.torque_frequency,
                        self.torque_phase)

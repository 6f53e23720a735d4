"""Open-loop excitation: u1 = u2 = 0.5 sin(0.5 t), the paper's SMO test input.

Each input is ``offset + amplitude sin(frequency t + phase)``; the paper's observer test
uses ``u1 = u2 = 0.5 sin(0.5 t)`` (pitch in deg, torque in N m).
"""

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Sinusoid:
    """``offset + amplitude sin(frequency t + phase)``."""

    offset: float = 0.0
    amplitude: float = 0.5
    frequency: float = 0.5
    phase: float = 0.0

    def __call__(self, t: float) -> float:
        """Return the value at time ``t`` [s]."""
        return self.offset + self.amplitude * math.sin(self.frequency * t + self.phase)

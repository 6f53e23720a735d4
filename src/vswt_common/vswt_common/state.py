"""The eight plant states x1..x8 of eq. (22): names, units and symbols, defined once.

The plant model, the ``PlantState`` and ``StateEstimate`` messages (one field per state,
same names), the observers, the controllers and the analysis of bags all take the state
order from here.
"""

from __future__ import annotations

import numpy as np

#: Names of the states x1..x8 of eq. (22) (also the message field names).
STATE_NAMES = ('rotor_speed', 'generator_speed', 'shaft_twist', 'tower_displacement',
               'tower_velocity', 'pitch_deg', 'pitch_rate_deg', 'generator_torque')
#: Units of the states.
STATE_UNITS = ('rad/s', 'rad/s', 'rad', 'm', 'm/s', 'deg', 'deg/s', 'N m')
#: The paper's symbols of the states.
STATE_SYMBOLS = ('omega_r', 'omega_g', 'delta', 'xi', 'xi_dot', 'theta', 'theta_dot', 'T_g')
NSTATES = len(STATE_NAMES)


def state_from_message(msg) -> np.ndarray:
    """x (or x_hat) of a ``PlantState`` or ``StateEstimate`` message, in eq. (22) order."""
    return np.array([getattr(msg, name) for name in STATE_NAMES], dtype=float)

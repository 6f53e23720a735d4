"""Declared parameters of the linear controllers (PI eq. 85, QFT eq. 86).

The defaults are the paper's printed values, read with the paper's own conventions where
it is silent (error omega_r - omega_ref as in eqs 59 and 85, rotor-shaft speed, pitch in
degrees): the "literal" variant. ``config/variants/corrected/{pi,qft}.yaml`` holds the
documented changes; ``docs/controllers_linear.md`` gives the evidence for each.
"""

from .config import Param

_ERRORS = ('measured_minus_reference', 'reference_minus_measured')
_SIDES = ('rotor', 'generator')
_PITCH_UNITS = ('deg', 'rad')
_ANTI_WINDUP = ('clamp', 'none')

PI = [
    Param('kp', 'float', -1.024, 'K_p of eq. (85) (pitch per rad/s of e1, in output_units)',
          'output_units per rad/s'),
    Param('ki', 'float', -1.01, 'K_i of eq. (85) (pitch per rad of int e1, in output_units)',
          'output_units per rad'),
    Param('error', 'str', 'measured_minus_reference', 'e1 of eq. (85): "measured_minus_reference" '
          'is the printed omega_r - omega_rated, "reference_minus_measured" its negative',
          choices=_ERRORS),
    Param('error_side', 'str', 'rotor', 'shaft the speed error is taken on: "rotor" '
          '(omega_r, as printed) or "generator" (N_g times the rotor error)', choices=_SIDES),
    Param('output_units', 'str', 'deg', 'unit of K_p e1 + K_i int e1 (the command is sent in '
          'degrees; "rad" multiplies by 180/pi)', choices=_PITCH_UNITS),
    Param('anti_windup', 'str', 'clamp', 'integral at the pitch limits: "clamp" holds it while '
          'the clipped command would wind further out, "none" integrates regardless',
          choices=_ANTI_WINDUP),
    Param('initial_integral', 'float', 0.0, 'int e1 dt at t = 0', 'rad'),
]

QFT = [
    Param('region2.numerator', 'float_list', [-9598.0, -4.804e5, -250.2],
          'numerator of eq. (86a), descending powers of s (T_g,ref per rad/s of error)',
          'N m per rad/s'),
    Param('region2.denominator', 'float_list', [1.0, 1.468, 0.0],
          'denominator of eq. (86a), descending powers of s'),
    Param('region3.numerator', 'float_list', [-2.497e5, -2.971e6, -7855.0],
          'numerator of eq. (86b), descending powers of s (theta_ref per rad/s of error)',
          'pitch_units per rad/s'),
    Param('region3.denominator', 'float_list', [1.0, 1.118, 0.0],
          'denominator of eq. (86b), descending powers of s'),
    Param('error', 'str', 'measured_minus_reference', 'filtered error: "measured_minus_reference"'
          ' = omega_r - omega_ref (the paper\'s convention of eqs 59, 85), '
          '"reference_minus_measured" = omega_ref - omega_r', choices=_ERRORS),
    Param('error_side', 'str', 'rotor', 'shaft the speed error is taken on: "rotor" or '
          '"generator" (N_g times the rotor error)', choices=_SIDES),
    Param('pitch_units', 'str', 'deg', 'unit of the (86b) output (the command is sent in '
          'degrees)', choices=_PITCH_UNITS),
    Param('discretization', 'str', 'zoh', 'scipy.signal.cont2discrete method at the control '
          'period', choices=('zoh', 'bilinear')),
    Param('anti_windup', 'str', 'clamp', 'integrator mode at the actuator limits: "clamp" '
          '(conditional integration) or "none"', choices=_ANTI_WINDUP),
]

#: node name -> list of Param ('pi', 'qft')
LINEAR_SCHEMAS: dict = {'pi': PI, 'qft': QFT}

"""Declared parameters of the ROSCO controller node (see :mod:`.schemas`)."""

from .config import Param

ROSCO = [
    Param('discon_file', 'str', '', 'ROSCO DISCON.IN; empty: config/rosco/DISCON.IN, tuned for '
          'this plant by vswt rosco-tune (from ./config or the installed share)'),
    Param('rosco_period', 'float', 0.01, 'time step DT of ROSCO, called on the sim clock every '
          'rosco_period (a whole multiple of control_period); commands are held in between',
          's', minimum=1e-4, maximum=1.0),
    Param('debug_root', 'str', '', 'root name of ROSCO\'s debug files (written when '
          'DISCON.IN sets LoggingLevel > 0); empty: a throw-away directory'),
]

ROSCO_SCHEMAS = {'rosco': ROSCO}

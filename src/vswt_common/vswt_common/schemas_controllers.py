"""Declared parameters of the controller nodes other than SWTC (see :mod:`.schemas`)."""

from .config import Param
from .schemas_linear import LINEAR_SCHEMAS
from .schemas_rosco import ROSCO_SCHEMAS
from .schemas_sliding import SLIDING_SCHEMAS

OPENLOOP = [
    Param('pitch.offset', 'float', 0.0, 'u1 = offset + amplitude sin(frequency t + phase)',
          'deg'),
    Param('pitch.amplitude', 'float', 0.5, 'amplitude of u1 (the paper\'s SMO test: 0.5)', 'deg'),
    Param('pitch.frequency', 'float', 0.5, 'angular frequency of u1', 'rad/s', minimum=0.0),
    Param('pitch.phase', 'float', 0.0, 'phase of u1', 'rad'),
    Param('torque.offset', 'float', 0.0, 'u2 = offset + amplitude sin(frequency t + phase)',
          'N m'),
    Param('torque.amplitude', 'float', 0.5, 'amplitude of u2 (the paper\'s SMO test: 0.5)',
          'N m'),
    Param('torque.frequency', 'float', 0.5, 'angular frequency of u2', 'rad/s', minimum=0.0),
    Param('torque.phase', 'float', 0.0, 'phase of u2', 'rad'),
]

#: node name -> list of Param
CONTROLLER_SCHEMAS: dict = {'openloop': OPENLOOP, **SLIDING_SCHEMAS, **LINEAR_SCHEMAS,
                             **ROSCO_SCHEMAS}

#: Observers a controller needs in the graph; the launcher adds them when a scenario
#: does not name them.
REQUIRED_OBSERVERS = {'qsmc': ('smo', 'nfdo'), 'smc': ('smo', 'nfdo')}

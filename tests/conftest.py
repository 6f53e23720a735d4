"""Test configuration: make the packages importable from the source tree."""

import sys
from pathlib import Path

_SRC = Path(__file__).resolve().parents[1] / 'src'
for _package in ('vswt_plant', 'vswt_wind', 'vswt_controller', 'vswt_common',
                 'vswt_observers', 'vswt_bringup'):
    _path = _SRC / _package
    if _path.is_dir() and str(_path) not in sys.path:
        sys.path.insert(0, str(_path))

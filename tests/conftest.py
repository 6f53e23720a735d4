"""Test configuration: make the packages importable from the source tree."""

import sys
from pathlib import Path

_SRC = Path(__file__).resolve().parents[1] / 'src'
for _package in ('vswt_plant', 'vswt_wind', 'vswt_controller', 'vswt_common',
                 'vswt_observers', 'vswt_bringup'):
    _path = _SRC / _package
    if _path.is_dir() and str(_path) not in sys.path:
        sys.path.insert(0, str(_path))


_INTEGRATION = Path(__file__).resolve().parent / 'integration'


def pytest_collection_modifyitems(config, items):
    """Mark every test under tests/integration ``integration`` (``-m 'not integration'``)."""
    import pytest

    for item in items:
        if _INTEGRATION in Path(str(item.path)).parents:
            item.add_marker(pytest.mark.integration)

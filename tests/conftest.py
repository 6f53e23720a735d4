"""Test configuration of the whole suite.

The tests import the installed packages (``make setup`` installs src/* into the venv; run
it again after changing src/), never the source tree. Helper modules shared by tests/unit
and tests/integration (``wind_files``) sit beside this file: pytest puts its directory on
the path. Without AMENT_PREFIX_PATH (a bare ``pytest`` outside make), the venv running the
tests is taken as the install prefix, where the packages find their share/ files.
"""

import os
import sys
from pathlib import Path

os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)

from skip_policy import pytest_make_collect_report, pytest_runtest_makereport  # noqa: E402,F401

_INTEGRATION = Path(__file__).resolve().parent / 'integration'


def pytest_collection_modifyitems(config, items):
    """Mark every test under tests/integration ``integration`` (``-m 'not integration'``)."""
    import pytest

    for item in items:
        if _INTEGRATION in Path(str(item.path)).parents:
            item.add_marker(pytest.mark.integration)

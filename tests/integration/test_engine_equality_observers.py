"""The core engine equals both graphs bit for bit: the laws that run with the SMO and NFDO.

The other half of test_engine_equality.py's covering cases (tests/integration/
engine_cases.py), in a module of its own so that the suite's two workers share them.
"""

import pytest

from engine_cases import COVERING, OBSERVED, assert_engine_equals_both_graphs


@pytest.mark.parametrize('case', [c for c in COVERING if c.controller in OBSERVED],
                         ids=lambda c: c.name)
def test_engine_equals_both_graphs_with_observers(tmp_path, case):
    assert_engine_equals_both_graphs(tmp_path, case)

"""``vswt compare``'s options reach the library as values, never as another module's global."""

import sys
from pathlib import Path

import pytest

from vswt_common.config import ConfigError

ROOT = Path(__file__).resolve().parents[2]


def test_user_columns_are_passed_not_written_into_table2():
    from vswt_analysis.table2 import REGION_CONTROLLERS, format_table2
    from vswt_bringup.compare import (
        CompareOptions,
        parse_user_controllers,
        plan_cases,
        region_controllers,
    )
    before = {r: tuple(v) for r, v in REGION_CONTROLLERS.items()}
    user = parse_user_controllers(['mine=python3 mine.py'])
    assert user == {'mine': 'python3 mine.py'}
    columns = region_controllers(user, external=True)
    assert all(names[-2:] == ('mine', 'external') for names in columns.values())
    assert {r: tuple(v) for r, v in REGION_CONTROLLERS.items()} == before   # untouched
    assert region_controllers() == before
    cases, unavailable = plan_cases(CompareOptions(
        regions=(2,), uncertainties=(False,), variants=('corrected',), period=0.01,
        columns=columns, user_controllers=user, controllers=('mine', 'external')))
    assert unavailable == {}
    assert [(c.controller, c.controller_cmd) for c in cases] == [
        ('mine', 'python3 mine.py'), ('external', None)]
    text = format_table2(cases, [2], [False], ['corrected'], 1.0, 0.01, None, columns)
    assert 'MINE' in text and 'EXTERNAL' in text
    assert 'MINE' not in format_table2(cases, [2], [False], ['corrected'], 1.0, 0.01)
    with pytest.raises(ConfigError, match='--controller-cmd'):
        parse_user_controllers(['no equals sign'])


def test_set_options_put_the_command_lines_choices_into_the_campaign(monkeypatch):
    monkeypatch.chdir(ROOT)
    from vswt_bringup.compare_set import SetOptions, _apply_options, load_set
    campaign = load_set('turbulent')
    cmd = f'{sys.executable} examples/swtc_controller.py'
    _apply_options(campaign, SetOptions(
        set='turbulent', horizon=30.0, transient=5.0, retries=0, seeds=(4,),
        wind_measurements=('estimator',), user_controllers={'mine': cmd}))
    d = campaign.data
    assert (d['horizon'], d['transient'], d['retries']) == (30.0, 5.0, 0)
    assert (d['seeds'], d['seeds_per_speed'], d['wind_measurements']) == ([4], None,
                                                                        ['estimator'])
    assert all(names[-1] == 'mine' for names in campaign.controllers.values())
    assert campaign.commands['mine'] == \
        f'{sys.executable} {ROOT / "examples" / "swtc_controller.py"}'
    with pytest.raises(ConfigError, match=r'transient 5 s must be in \[0, horizon = 4 s\)'):
        _apply_options(load_set('turbulent'), SetOptions(set='turbulent', horizon=4.0,
                                                         transient=5.0))

"""The step-topic syntax ``/topic@N`` (every N steps): one parser, the launcher's one line."""

from pathlib import Path

import pytest
import yaml

from vswt_common.config import ConfigError
from vswt_common.topics import step_topic_period

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize('entry, expected', [
    ('/command', ('/command', 1)), ('/my/estimate@3', ('/my/estimate', 3)),
    ('/x@1', ('/x', 1)), ('/x@250', ('/x', 250))])
def test_entries_parse(entry, expected):
    assert step_topic_period(entry) == expected


@pytest.mark.parametrize('entry, says', [
    ('estimate@3', 'is not an absolute topic name'), ('@3', 'is not an absolute topic name'),
    ('/', 'is not an absolute topic name'),
    ('/x@', 'whole number of steps >= 1'), ('/x@0', 'whole number of steps >= 1'),
    ('/x@-2', 'whole number of steps >= 1'), ('/x@2.5', 'whole number of steps >= 1'),
    ('/x@three', 'whole number of steps >= 1'), ('/x@3@4', 'whole number of steps >= 1'),
    ('/x@²', 'whole number of steps >= 1')])
def test_bad_entries_are_one_line_naming_entry_and_parameter(entry, says):
    with pytest.raises(ConfigError) as err:
        step_topic_period(entry, 'vswt.external_publishes')
    text = str(err.value)
    assert text.startswith(f'vswt.external_publishes: {entry!r}') and says in text
    assert '\n' not in text and 'write "/' in text


def _external_scenario(tmp_path, publishes):
    data = yaml.safe_load((ROOT / 'config' / 'scenarios' / 'region2.yaml').read_text())
    data['vswt']['ros__parameters'].update(controller='external',
                                          external_publishes=publishes)
    path = tmp_path / 'external.yaml'
    path.write_text(yaml.safe_dump(data))
    return str(path)


def test_launcher_refuses_a_bad_entry_before_starting_anything(tmp_path):
    from vswt_bringup.launch import Graph, RunOptions
    with pytest.raises(ConfigError) as err:
        Graph(RunOptions(scenario=_external_scenario(tmp_path, ['/command', '/estimate@0'])))
    assert str(err.value) == ("vswt.external_publishes: '/estimate@0': the period after "
                              '"@" must be a whole number of steps >= 1; write "/estimate@N" '
                              '(every N steps) or "/estimate"')


def test_launcher_passes_the_period_to_the_clock_and_the_recorder(tmp_path):
    from vswt_bringup.launch import Graph, RunOptions
    graph = Graph(RunOptions(scenario=_external_scenario(tmp_path,
                                                         ['/command', '/estimate@3'])))
    launch = graph.launch_params(str(tmp_path / 'bag'), False, str(tmp_path / 's.json'))
    clock, recorder = (launch[n]['ros__parameters'] for n in ('clock', 'recorder'))
    assert '/estimate@3' in clock['step_topics'] and '/estimate@3' in recorder['step_topics']
    assert '/command' in clock['step_topics']          # named once, every step
    assert '/estimate=*' in clock['publishers'] and '/estimate=recorder' in clock['subscribers']
    assert '/estimate' in recorder['topics']            # recorded by name, without "@3"

"""Campaign files: checks, deterministic expansion, case ids and turbulence seeds."""

from pathlib import Path

import pytest
import yaml

from vswt_analysis.campaign_report import case_label
from vswt_bringup import campaign as cp
from vswt_common.config import ConfigError
from vswt_common.turbine import load_turbine_parameters

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / 'config' / 'campaigns' / 'smoke.yaml'


@pytest.fixture(scope='module')
def turbine():
    return load_turbine_parameters(ROOT / 'config' / 'turbine.yaml')


def _write(tmp_path, **changes):
    data = yaml.safe_load(SMOKE.read_text())
    data.update(changes)
    path = tmp_path / 'c.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def _entries(campaign, turbine):
    """Return the campaign's cases as their manifest entries (what the files rely on)."""
    return [c.to_dict() for c in cp.expand(campaign, turbine)]


def _expand(tmp_path, turbine, **changes):
    return _entries(cp.load_campaign(str(_write(tmp_path, **changes))), turbine)


def test_expansion_is_deterministic_and_ordered(tmp_path, turbine, monkeypatch):
    monkeypatch.chdir(ROOT)
    a = _expand(tmp_path, turbine, seeds_per_speed=2)
    b = _expand(tmp_path, turbine, seeds_per_speed=2)
    assert a == b
    assert [(c['mean_speed'], c['seed_index'], c['controller']) for c in a] == [
        (v, i, ctrl) for v in (8.0, 14.0) for i in (0, 1) for ctrl in ('rosco', 'qft')]
    assert len({c['id'] for c in a}) == len(a) == 8
    assert len({c['dir'] for c in a}) == 8
    assert [c['region'] for c in a] == [2] * 4 + [3] * 4


def test_turbulence_seeds_shared_by_controllers_unique_per_speed(tmp_path, turbine,
                                                                  monkeypatch):
    monkeypatch.chdir(ROOT)
    cases = _expand(tmp_path, turbine, seeds_per_speed=3)
    by = {}
    for c in cases:
        by.setdefault((c['mean_speed'], c['seed_index']), set()).add(c['seed'])
    assert all(len(s) == 1 for s in by.values())          # every controller, same wind
    seeds = [next(iter(s)) for s in by.values()]
    assert len(set(seeds)) == len(seeds) == 6               # unique per speed and index
    assert all(0 <= s < 2 ** 31 for s in seeds)
    assert cp.turbulence_seed(2026, 8.0, 0) == cases[0]['seed']
    assert cp.turbulence_seed(2027, 8.0, 0) != cases[0]['seed']


def test_case_id_follows_what_decides_the_result(tmp_path, turbine, monkeypatch):
    monkeypatch.chdir(ROOT)
    base = {c['dir'].split('_')[2]: c['id'] for c in _expand(tmp_path, turbine)[:2]}
    longer = {c['dir'].split('_')[2]: c['id'] for c in _expand(tmp_path, turbine,
                                                                  horizon=25.0)[:2]}
    other = {c['dir'].split('_')[2]: c['id'] for c in _expand(
        tmp_path, turbine, overrides={'plant': {'substeps': 8}})[:2]}
    same = {c['dir'].split('_')[2]: c['id'] for c in _expand(
        tmp_path, turbine, step_timeout=300.0, description='x')[:2]}
    assert base == same                    # how a run is supervised is not its result
    assert not set(base.values()) & set(longer.values())
    assert not set(base.values()) & set(other.values())


@pytest.mark.parametrize('changes, expected', [
    ({'controllers': ['rosco', 'nosuch']}, 'unknown controller(s) nosuch'),
    ({'controllers': []}, 'controllers is empty'),
    ({'mean_speeds': []}, 'mean_speeds is empty'),
    ({'mean_speeds': [14.0, 8.0]}, 'mean_speeds must increase strictly'),
    ({'mean_speeds': [0.0, 8.0]}, 'mean_speeds = 0.0 is invalid: must be > 0 [m/s]'),
    ({'seeds_per_speed': -1}, 'seeds_per_speed = -1 is invalid: must be >= 1'),
    ({'seeds_per_speed': 0}, 'seeds_per_speed = 0 is invalid: must be >= 1'),
    ({'horizon': 0}, 'horizon = 0.0 is invalid: must be > 0 [s]'),
    ({'transient': 30.0}, 'transient = 30 is invalid: must be in [0, horizon = 20) [s]'),
    ({'wind_class': 'IV'}, "wind_class = 'IV' is invalid: must be one of 'I', 'II', 'III'"),
    ({'turbulence_class': 'D'}, "turbulence_class = 'D' is invalid: must be one of 'A', 'B', 'C'"),
    ({'colour': 'red'}, 'unknown key(s) colour'),
    ({'cut_in': 9.0}, 'outer bin edges'),
    ({'scenario': 'scenarios/nowhere.yaml'}, "scenario 'scenarios/nowhere.yaml' not found"),
    ({'scenario': 'scenarios/region2.yaml'},
     "scenario 'scenarios/region2.yaml' has wind profile 'sinusoid'"),
])
def test_bad_campaign_files_name_the_problem(tmp_path, monkeypatch, changes, expected):
    monkeypatch.chdir(ROOT)
    with pytest.raises(ConfigError) as err:
        cp.load_campaign(str(_write(tmp_path, **changes)))
    assert expected in str(err.value)
    assert '\n' not in str(err.value)


def test_missing_keys_and_campaign_names(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    path = tmp_path / 'm.yaml'
    path.write_text(yaml.safe_dump({'scenario': 'scenarios/turbulent.yaml'}))
    with pytest.raises(ConfigError, match='missing key.s. controllers, mean_speeds, '
                                          'horizon'):
        cp.load_campaign(str(path))
    assert cp.load_campaign('smoke').name == 'smoke'
    with pytest.raises(ConfigError, match="unknown campaign 'nosuch'.*smoke, turbulent"):
        cp.load_campaign('nosuch')


def _write_data(tmp_path, data, name='c.yaml'):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def test_explicit_seeds_are_those_of_every_speed_and_controller(tmp_path, turbine,
                                                               monkeypatch):
    monkeypatch.chdir(ROOT)
    data = yaml.safe_load(SMOKE.read_text())
    del data['seeds_per_speed'], data['seed']
    data['seeds'] = [7, 3]
    cases = _entries(cp.load_campaign(str(_write_data(tmp_path, data))), turbine)
    assert [(c['mean_speed'], c['seed_index'], c['seed'], c['controller']) for c in cases] == [
        (v, i, s, ctrl) for v in (8.0, 14.0) for i, s in enumerate((7, 3))
        for ctrl in ('rosco', 'qft')]
    assert len({c['id'] for c in cases}) == 8
    # the turbulent campaign (the README's set) lists seeds 1, 2, 3
    turbulent = _entries(cp.load_campaign('turbulent'), turbine)
    assert sorted({c['seed'] for c in turbulent}) == [1, 2, 3] and len(turbulent) == 60


def test_a_selection_of_seeds_and_winds_is_a_part_of_the_whole_campaign(turbine,
                                                                        monkeypatch):
    from vswt_bringup.campaign import select
    monkeypatch.chdir(ROOT)
    modes = ['true', 'anemometer', 'estimator']
    whole = _entries(select(cp.load_campaign('turbulent'), modes=modes), turbine)
    part = _entries(select(cp.load_campaign('turbulent'), [1], modes), turbine)
    plain = _entries(cp.load_campaign('turbulent'), turbine)
    assert len(whole) == 180 and len(part) == 60 and {c['seed'] for c in part} == {1}
    by_id = {c['id']: c for c in whole}
    assert all(c['id'] in by_id and by_id[c['id']]['dir'] == c['dir'] for c in part)
    assert {c['id'] for c in plain} <= set(by_id)          # the file's own cases too
    # seeds 2 and 3 alone: the same cases as in the whole, in the same directories and
    # under the same labels (named by the seed, not by its place in the selection)
    rest = _entries(select(cp.load_campaign('turbulent'), [2, 3], modes), turbine)
    assert {c['id'] for c in rest} | {c['id'] for c in part} == set(by_id)
    assert all(by_id[c['id']]['dir'] == c['dir'] for c in rest)
    assert all(case_label(by_id[c['id']]) == case_label(c) for c in rest)
    first = next(c for c in rest if c['seed'] == 2)
    assert f'_s2_{first["controller"]}_' in first['dir']
    assert case_label(first).startswith(f'{first["mean_speed"]:g} m/s seed 2 ')


@pytest.mark.parametrize('changes, drop, expected', [
    ({'seeds': [1, 2]}, (), 'give either seeds_per_speed'),
    ({}, ('seeds_per_speed',), 'missing seeds_per_speed or seeds'),
    ({'seeds': [1, 2]}, ('seeds_per_speed',), 'with a list of seeds drop it'),
    ({'seeds': []}, ('seeds_per_speed', 'seed'), 'seeds must be a non-empty list'),
    ({'seeds': [1, 1]}, ('seeds_per_speed', 'seed'), 'seeds must differ'),
    ({'seeds': [-1]}, ('seeds_per_speed', 'seed'), 'integers >= 0, got [-1]'),
    ({'wind_measurements': ['lidar']}, (), 'wind_measurements: unknown lidar; choose from '
                                           'true, anemometer, estimator'),
    ({'wind_measurements': []}, (), 'wind_measurements: give a non-empty list'),
    ({'controllers': ['rosco', {'name': 'mine'}]}, (), 'controller mine: cmd is missing'),
    ({'controllers': ['rosco', {'name': 'mine', 'cmd': 'no-such-program-x a.py'}]}, (),
     "program 'no-such-program-x'"),
    ({'controllers': [{'name': 'swtc', 'cmd': 'python3'}]}, (), 'swtc is a built-in name'),
    ({'controllers': [{'name': 'mine', 'cmd': 'python3', 'colour': 1}]}, (),
     'a user controller is {name: NAME, cmd: "COMMAND"}'),
    ({'controllers': ['rosco', 'external']}, (), 'controller external waits for a node'),
])
def test_bad_seeds_winds_and_user_controllers(tmp_path, monkeypatch, changes, drop, expected):
    monkeypatch.chdir(ROOT)
    data = yaml.safe_load(SMOKE.read_text())
    data.update(changes)
    for key in drop:
        del data[key]
    with pytest.raises(ConfigError) as err:
        cp.load_campaign(str(_write_data(tmp_path, data)))
    assert expected in str(err.value)
    assert '\n' not in str(err.value)


def test_wind_measurements_are_an_axis_of_the_cases(tmp_path, turbine, monkeypatch):
    monkeypatch.chdir(ROOT)
    # unquoted YAML true is the mode "true"
    path = tmp_path / 'w.yaml'
    path.write_text(SMOKE.read_text() + '\nwind_measurements: [true, estimator]\n')
    cases = _entries(cp.load_campaign(str(path)), turbine)
    assert [(c['controller'], c['wind_measurement']) for c in cases[:4]] == [
        ('rosco', 'true'), ('rosco', 'estimator'), ('qft', 'true'), ('qft', 'estimator')]
    assert len(cases) == 8 and len({c['id'] for c in cases}) == 8
    assert [c['label'] for c in cases[:2]] == ['rosco/true', 'rosco/estimator']
    assert all(f"_{c['wind_measurement']}_" in c['dir'] for c in cases)
    # one wind: the scenario's, named in the case, and the plain controller as its column
    plain = _expand(tmp_path, turbine)
    assert {c['wind_measurement'] for c in plain} == {'true'}
    assert [c['label'] for c in plain[:2]] == ['rosco', 'qft']
    same = {(c['mean_speed'], c['controller']): c['id'] for c in plain}
    true = {(c['mean_speed'], c['controller']): c['id'] for c in cases
            if c['wind_measurement'] == 'true'}
    assert same == true               # the same case whether named or the scenario's


def test_a_user_controller_command_is_a_column(tmp_path, turbine, monkeypatch):
    monkeypatch.chdir(ROOT)
    data = yaml.safe_load(SMOKE.read_text())
    data['controllers'] = {'region2': ['swtc', {'name': 'mine', 'cmd':
                                                 'python3 examples/swtc_controller.py'}],
                           'region3': ['pi']}
    cases = _entries(cp.load_campaign(str(_write_data(tmp_path, data))), turbine)
    mine = [c for c in cases if c['controller'] == 'mine']
    assert len(mine) == 1 and mine[0]['region'] == 2
    # relative to the directory vswt runs in, made absolute for the workers
    assert mine[0]['controller_cmd'] == f'python3 {ROOT / "examples" / "swtc_controller.py"}'
    assert mine[0]['params_files'] == []                 # no variant files of ours
    assert all(c['controller_cmd'] is None for c in cases if c['controller'] != 'mine')


def _user_entry(tmp_path, **keys):
    data = yaml.safe_load(SMOKE.read_text())
    data['controllers'] = {'region2': [{'name': 'mine', 'cmd': 'python3', **keys}],
                           'region3': []}
    return _write_data(tmp_path, data)


@pytest.mark.parametrize('keys, expected', [
    ({'node': 'my-node'}, "controller mine: node 'my-node' is not a ROS node name"),
    ({'observers': ['kalman']}, "observers ['kalman']: give a list of smo, nfdo"),
    ({'variants': ['a.yaml']}, 'variants must map a variant to its parameter file(s)'),
    ({'variants': {'fancy': 'a.yaml'}}, "unknown variant 'fancy' in variants"),
    ({'variants': {'corrected': 'no-such.yaml'}}, "variants.corrected: 'no-such.yaml' is not"),
    ({'variants': {'literal': 'config/turbine.yaml'}},
     "variants has no file of the campaign's variant corrected"),
])
def test_bad_user_controller_entries_are_one_line(tmp_path, monkeypatch, keys, expected):
    monkeypatch.chdir(ROOT)
    with pytest.raises(ConfigError) as err:
        cp.load_campaign(str(_user_entry(tmp_path, **keys)))
    assert expected in str(err.value) and '\n' not in str(err.value), str(err.value)


def test_a_user_controller_entry_names_its_node_observers_and_variant_files(
        tmp_path, turbine, monkeypatch):
    monkeypatch.chdir(ROOT)
    mine = tmp_path / 'mine_corrected.yaml'
    mine.write_text(yaml.safe_dump({'my_swtc': {'ros__parameters': {'gain': 2.0}}}))
    plain = cp.expand(cp.load_campaign(str(_user_entry(tmp_path))), turbine)[0]
    case = cp.expand(cp.load_campaign(str(_user_entry(
        tmp_path, node='my_swtc', observers=['smo', 'nfdo'],
        variants={'corrected': str(mine), 'literal': [str(mine)]}))), turbine)[0]
    # the node name and the observers reach the run's launcher section; the variant's file
    # comes before the campaign's own files, like a built-in law's
    case, plain = case.to_dict(), plain.to_dict()    # as the manifest stores them
    assert case['overrides']['vswt'] == {'controller_node': 'my_swtc',
                                         'observers': ['smo', 'nfdo']}
    assert case['params_files'] == [str(mine)]
    assert 'vswt' not in plain['overrides'] and plain['params_files'] == []
    assert case['id'] != plain['id']          # they decide the result: part of the id

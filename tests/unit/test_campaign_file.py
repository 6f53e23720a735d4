"""Campaign files: checks, deterministic expansion, case ids and turbulence seeds."""

from pathlib import Path

import pytest
import yaml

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


def _expand(tmp_path, turbine, **changes):
    return cp.expand(cp.load_campaign(str(_write(tmp_path, **changes))), turbine)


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
    ({'mean_speeds': [0.0, 8.0]}, 'mean_speeds must be numbers > 0'),
    ({'seeds_per_speed': -1}, 'seeds_per_speed must be an integer >= 1, got -1'),
    ({'seeds_per_speed': 0}, 'seeds_per_speed must be an integer >= 1'),
    ({'horizon': 0}, 'horizon must be a number > 0'),
    ({'transient': 30.0}, 'transient must be in [0, horizon = 20)'),
    ({'wind_class': 'IV'}, 'wind_class must be I, II or III'),
    ({'turbulence_class': 'D'}, 'turbulence_class must be A, B or C'),
    ({'colour': 'red'}, 'unknown key(s) colour'),
    ({'cut_in': 9.0}, 'outer bin edges'),
    ({'scenario': 'scenarios/nowhere.yaml'}, "scenario 'scenarios/nowhere.yaml' not found"),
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
                                          'seeds_per_speed, horizon'):
        cp.load_campaign(str(path))
    assert cp.load_campaign('smoke').name == 'smoke'
    with pytest.raises(ConfigError, match="unknown campaign 'nosuch'"):
        cp.load_campaign('nosuch')

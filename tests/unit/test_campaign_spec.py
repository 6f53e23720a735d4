"""A campaign case is a frozen spec and a result, stored in the files' own formats."""

import dataclasses
from pathlib import Path

import pytest
import yaml

from vswt_bringup import campaign as cp
from vswt_bringup.campaign_spec import CaseResult, CaseSpec

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / 'config' / 'campaigns' / 'smoke.yaml'

#: The keys of a manifest entry (docs/campaigns.md), in their order.
MANIFEST_KEYS = ['id', 'dir', 'controller', 'controller_cmd', 'wind_measurement', 'label',
                 'region', 'variant', 'uncertainty', 'mean_speed', 'seed_index', 'seed',
                 'turbulence_class', 'horizon', 'control_period', 'transient', 'overrides',
                 'scenario', 'params_files', 'step_timeout', 'retries', 'composed', 'engine']


@pytest.fixture
def cases(turbine, monkeypatch):
    monkeypatch.chdir(ROOT)
    return cp.expand(cp.load_campaign(str(SMOKE)), turbine)


def test_a_case_is_frozen_and_its_manifest_entry_round_trips(cases):
    case = next(c for c in cases if c.controller == 'qft')     # one with variant files
    assert isinstance(case, CaseSpec)
    with pytest.raises(dataclasses.FrozenInstanceError):
        case.seed = 1                                        # type: ignore[misc]
    entry = case.to_dict()
    assert list(entry) == MANIFEST_KEYS
    assert isinstance(entry['params_files'], list) and entry['params_files']
    assert yaml.safe_load(yaml.safe_dump(entry)) == entry        # plain types only
    assert CaseSpec.from_dict(entry) == case
    assert [CaseSpec.from_dict(c.to_dict()) for c in cases] == cases


def test_an_older_manifest_entry_takes_the_defaults(cases):
    entry = cases[0].to_dict()
    for key in ('composed', 'engine', 'controller_cmd', 'wind_measurement', 'label'):
        del entry[key]
    entry['unknown_later_key'] = 1
    old = CaseSpec.from_dict(entry)
    assert (old.composed, old.engine, old.controller_cmd) == (True, 'graph', None)
    assert old.label == old.controller and old.id == cases[0].id


def test_a_result_keeps_the_keys_of_result_json(cases):
    case = cases[0]
    done = CaseResult(case.id, case.dir, 'completed', '', 0, 12.5, host='h', pid=7,
                      timed_out_attempts=('FAILED (step timeout)',),
                      run_dir=f'{case.dir}/run', summary={'status': 'completed'},
                      metrics={'horizon_s': 20.0}, channels={'x': {'max': 1.0}},
                      plot={'power': [1.0]})
    stored = done.to_dict(case)
    assert set(stored) == {'id', 'dir', 'host', 'pid', 'status', 'exit_code', 'reason',
                           'timed_out_attempts', 'wall_time_s', 'run_dir', 'summary',
                           'metrics', 'channels', 'plot', 'case'}
    assert stored['case'] == case.to_dict()
    assert stored['timed_out_attempts'] == ['FAILED (step timeout)']
    assert CaseResult.from_dict(stored) == done
    failed = CaseResult(case.id, case.dir, 'failed', 'KilledWorker: x')
    assert failed.to_dict(case) == {'id': case.id, 'dir': case.dir, 'status': 'failed',
                                    'exit_code': None, 'reason': 'KilledWorker: x',
                                    'wall_time_s': 0.0, 'case': case.to_dict()}
    assert CaseResult.from_dict(failed.to_dict(case)) == failed
    # a stored result with nulls (an older file) reads as empty values
    older = CaseResult.from_dict({'id': case.id, 'dir': case.dir, 'status': 'stopped',
                                  'reason': None, 'metrics': None, 'wall_time_s': None})
    assert (older.reason, older.metrics, older.wall_time_s) == ('', {}, 0.0)


def test_the_campaign_module_keeps_its_names():
    from vswt_bringup import campaign_file, campaign_worker
    assert cp.run_case is campaign_worker.run_case
    assert cp.load_campaign is campaign_file.load_campaign
    for name in ('expand', 'turbulence_seed', 'seed_list_problem', 'resolve_command',
                 'wind_measurement_list', 'Progress', 'connect', 'close', 'run_campaign',
                 'execute_campaign', 'FINAL_STATUSES', 'STOP_FILE', 'BAG_POLICIES',
                 'CAMPAIGN_KEYS', 'CAMPAIGN_PARAMS', 'Campaign', 'select',
                 'wind_measurement_arg', 'check_seeds'):
        assert hasattr(cp, name), name

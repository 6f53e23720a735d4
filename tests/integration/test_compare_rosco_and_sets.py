"""``vswt compare`` with ROSCO beside the paper's laws, load figures, and scenario sets."""

import argparse
import csv
import json
from pathlib import Path

import pytest
import yaml
from helpers import ROOT, STEP_TOPICS, payloads, run_cli
from wind_checks import assert_seeded_turbulence

HORIZON = 3.0


@pytest.fixture(scope='module')
def rosco_compare(tmp_path_factory):
    out = tmp_path_factory.mktemp('compare_rosco') / 'cmp'
    proc = run_cli(['compare', '--region', '3', '--uncertainty', 'off', '--variant',
                    'corrected', '--controllers', 'pi,rosco', '--horizon', HORIZON,
                    '--jobs', '2', '--out', out, '--no-plots'], timeout=200)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out, proc


def test_rosco_column_and_its_numbers_come_from_the_bag(rosco_compare):
    from vswt_analysis.loads import load_metrics
    from vswt_analysis.series import load_series
    from vswt_common.turbine import load_turbine_parameters
    out, proc = rosco_compare
    report = json.loads((out / 'compare.json').read_text())
    runs = {r['controller']: r for r in report['runs']}
    assert set(runs) == {'pi', 'rosco'}
    assert runs['rosco']['variant'] == 'tuned' and runs['rosco']['paper_rms'] is None
    head = next(ln for ln in proc.stdout.splitlines() if 'ROSCO' in ln and 'PI' in ln)
    assert head.split().index('ROSCO') > head.split().index('QSMC')
    paper = next(ln for ln in proc.stdout.splitlines() if ln.strip().startswith('paper'))
    assert paper.split()[-1] == '-'                        # the paper has no ROSCO
    row = next(ln for ln in proc.stdout.splitlines() if ln.strip().startswith('ours, corrected'))
    rosco = runs['rosco']['metrics']
    assert row.split()[-1] == f'{rosco["rms_tracking_error"]:.4f}'
    # every load figure is the bag's
    turbine = load_turbine_parameters(ROOT / 'config' / 'turbine.yaml')
    series = load_series(out / 'runs' / runs['rosco']['run_dir'].split('/')[-1] / 'bag')
    fresh = load_metrics(series, turbine)
    for key in ('tower_base_del_Nm', 'shaft_del_Nm', 'pitch_travel_deg', 'energy_kWh'):
        assert rosco['loads'][key] == pytest.approx(fresh[key], rel=1e-12), key
    # Region III: the capped reference is the rated speed, the same as Table 2's
    assert rosco['rms_error_capped_reference'] == pytest.approx(rosco['rms_tracking_error'])
    assert 'Loads and actuators' in proc.stdout and 'tower DEL' in proc.stdout
    md = (out / 'compare.md').read_text()
    assert '## Loads and actuators (whole run)' in md and 'ROSCO (RIII)' in md


def _small_set(tmp_path, **changes):
    """Write a set in the former set-file keys (a campaign file): 12 s at 14 m/s, seed 5."""
    data = {'scenario': 'scenarios/turbulent.yaml', 'horizon': 12.0, 'mean_speeds': [14.0],
            'seeds': [5], 'variant': 'corrected', 'uncertainty': False,
            'controllers': {'region2': ['swtc', 'rosco'], 'region3': ['pi', 'rosco']}}
    data.update(changes)
    path = tmp_path / 'small.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def test_set_run_composed_table_and_same_bags_as_distributed(tmp_path):
    out = tmp_path / 'set'
    proc = run_cli(['compare', '--set', _small_set(tmp_path), '--composed', '--jobs', '2',
                    '--out', out], timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    report = json.loads((out / 'compare.json').read_text())
    assert [(r['mean_speed'], r['controller']) for r in report['table']] == [
        (14.0, 'pi'), (14.0, 'rosco')]
    assert all(r['status'] == 'completed' for r in report['runs'])
    for name in ('power_curve.png', 'del_bars.png'):
        assert (out / 'plots' / name).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    row = next(ln for ln in proc.stdout.splitlines() if ln.split()[:3] == ['14', '3', 'rosco'])
    rosco_run = next(r for r in report['runs'] if r['controller'] == 'rosco')
    tower = rosco_run['metrics']['loads_after_transient']['tower_base_del_Nm']
    assert f'{tower / 1e6:.3f}' in row.split()
    # one engine: the campaign's (its manifest, progress lines, result files and tables)
    manifest = json.loads((out / 'manifest.json').read_text())
    assert [c['seed'] for c in manifest['cases']] == [5, 5]
    assert 'done 2, failed 0, running 0, left 0' in proc.stderr
    with open(out / 'results' / 'controllers.csv') as f:
        assert sorted(r['controller'] for r in csv.DictReader(f)) == ['pi', 'rosco']
    assert len(list((out / 'cases').glob('*/result.json'))) == 2
    # the composed run's bag equals the same case through the distributed graph, message
    # for message (Fast DDS pads a serialized sample to 4 bytes, the in-process bus does not)
    run_dir = Path(rosco_run['run_dir'])
    dist = tmp_path / 'distributed'
    proc = run_cli(['run', '--scenario', ROOT / 'config' / 'scenarios' / 'turbulent.yaml',
                    '--controller', 'rosco', '--horizon', '12', '--params',
                    run_dir.parent / 'campaign.params.yaml', '--params',
                    f'{run_dir}.params.yaml', '--out', dist, '--no-progress'], timeout=200)
    assert proc.returncode == 0, proc.stderr
    composed = payloads(run_dir / 'bag')
    distributed = payloads(dist / 'bag')
    def padded(payloads):
        return [p + b'\0' * (-len(p) % 4) for p in payloads]
    for topic in STEP_TOPICS:
        assert padded(composed[topic]) == padded(distributed[topic]), topic
    # and its wind is the seeded turbulence the manifest names (14 m/s, seed 5), bit for bit
    case = next(c for c in manifest['cases'] if c['controller'] == 'rosco')
    assert (case['mean_speed'], case['seed']) == (14.0, 5)
    for bag_dir in (run_dir / 'bag', dist / 'bag'):
        assert_seeded_turbulence(bag_dir, case['mean_speed'], case['seed'],
                                 case['turbulence_class'], what=str(bag_dir))
    # --resume of the finished set runs nothing and writes the same table
    before = (out / 'compare.json').read_text()
    proc = run_cli(['compare', '--set', _small_set(tmp_path), '--composed', '--out', out,
                    '--resume', '--no-plots'], timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert '2 cases, 2 already done, 0 to run' in proc.stdout
    assert json.loads((out / 'compare.json').read_text())['table'] == json.loads(before)[
        'table']


# --------------------------------------------------------------------- no ROS needed below
def _set_args(tmp_path, set_name, **kw):
    base = dict(region='both', uncertainty='both', variant='both', controllers=None,
                horizon=None, period=None, convergence=False, jobs=1, transient=None,
                params=[], step_timeout=120.0, retries=0, set=str(set_name), composed=False,
                engine='graph',
                out=str(tmp_path / 'out'), no_plots=True)
    base.update(kw)
    return argparse.Namespace(**base)


@pytest.mark.parametrize('change, message', [
    ({'colour': 'red'}, 'unknown key'),
    ({'seeds': []}, 'seeds must be a non-empty list'),
    ({'mean_speeds': [-3.0]}, r'mean_speeds = -3.0 is invalid: must be > 0 \[m/s\]'),
    ({'variant': 'fancy'}, "variant = 'fancy' is invalid: must be one of 'literal', 'corrected'"),
    ({'controllers': {'region2': ['swtc'], 'region3': ['nope']}}, "unknown controller"),
    ({'seeds_per_speed': 2}, 'give either seeds_per_speed'),
    ({'wind_measurements': ['lidar']}, 'wind_measurements: unknown lidar'),
])
def test_bad_set_files_are_one_line_errors(tmp_path, monkeypatch, change, message):
    monkeypatch.chdir(ROOT)
    from vswt_bringup.commands import compare
    from vswt_common.config import ConfigError
    data = yaml.safe_load((ROOT / 'config' / 'campaigns' / 'turbulent.yaml').read_text())
    data.update(change)
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=message) as info:
        compare._cmd_compare(_set_args(tmp_path, path))
    assert '\n' not in str(info.value)
    assert not (tmp_path / 'out').exists()                   # nothing created


def test_unknown_set_and_options_that_do_not_apply(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    from vswt_bringup.commands import compare
    from vswt_common.config import ConfigError
    with pytest.raises(ConfigError, match="unknown scenario set 'windy'.*turbulent"):
        compare._cmd_compare(_set_args(tmp_path, 'windy'))
    with pytest.raises(ConfigError, match='--region does not apply to --set'):
        compare._cmd_compare(_set_args(tmp_path, 'turbulent', region='2'))
    with pytest.raises(ConfigError, match='--controller external does not apply to --set'):
        compare._cmd_compare(_set_args(tmp_path, 'turbulent', controller='external'))
    with pytest.raises(ConfigError, match=r'--wind-measurement lidar: unknown lidar'):
        compare._cmd_compare(_set_args(tmp_path, 'turbulent', wind_measurement=['lidar']))
    with pytest.raises(ConfigError, match=r'transient 10 s must be in \[0, horizon = 5 s\)'):
        compare._cmd_compare(_set_args(tmp_path, 'turbulent', horizon=5.0))
    assert not (tmp_path / 'out').exists()                   # nothing created


def test_regions_and_seed_combination():
    from types import SimpleNamespace

    from vswt_analysis import scenario_set
    from vswt_common.turbine import load_turbine_parameters
    turbine = load_turbine_parameters(ROOT / 'config' / 'turbine.yaml')
    assert [scenario_set.region_of(v, turbine) for v in (8.0, 10.7, 11.0, 18.0)] == [2, 2, 3, 3]
    cases = [SimpleNamespace(mean_speed=8.0, controller='rosco', region=2, seed=s,
                             status='completed',
                             metrics={'loads_after_transient': {'tower_base_del_Nm': d,
                                                                'energy_kWh': e},
                                      'max_rotor_speed': w})
             for s, d, e, w in ((1, 1.0, 10.0, 1.2), (2, 2.0, 20.0, 1.4))]
    row = scenario_set.summarise(cases, turbine)[0]
    assert row['completed'] == 2
    # damage-equivalent combination with m = 4, not the mean of the DELs
    assert row['values']['loads_after_transient.tower_base_del_Nm'] == pytest.approx(
        ((1.0 + 16.0) / 2) ** 0.25)
    assert row['values']['loads_after_transient.energy_kWh'] == pytest.approx(15.0)
    assert row['values']['max_rotor_speed'] == pytest.approx(1.4)

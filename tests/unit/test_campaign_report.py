"""A campaign's tables from stored results: wind classes, extremes, power band, limits."""

import csv
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from vswt_analysis import campaign_report as cr
from vswt_analysis import campaign_stats as cs
from vswt_bringup import campaign as cp
from vswt_common.turbine import load_turbine_parameters

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / 'config' / 'campaigns' / 'smoke.yaml'


@pytest.fixture(scope='module')
def turbine():
    return load_turbine_parameters(ROOT / 'config' / 'turbine.yaml')


def _manifest(tmp_path, turbine, **changes):
    data = yaml.safe_load(SMOKE.read_text())
    data.pop('wind_class')
    data.update(changes)
    path = tmp_path / 'c.yaml'
    path.write_text(yaml.safe_dump(data))
    campaign = cp.load_campaign(str(path))
    return {'name': 'test', 'campaign': campaign.data,
            'cases': [c.to_dict() for c in cp.expand(campaign, turbine)]}


def _channel(mean, lo, hi, n=100):
    return {'mean': mean, 'std': 0.1 * abs(mean), 'min': lo, 'max': hi, 'samples': n}


def _result(case, power_w, tower_del, rotor_max, torque_limit_s, seconds=20):
    """Return a completed case's stored result, every figure a function of its inputs."""
    rng = np.random.default_rng(case['seed'])
    plot_power = power_w + 1e5 * rng.standard_normal(seconds)
    channels = {name: _channel(1.0, 0.5, 1.5) for name, _ in cr.CHANNELS}
    channels['rotor_speed'] = _channel(1.0, 0.7, rotor_max)
    channels['electrical_power'] = _channel(power_w, 0.5 * power_w, 1.2 * power_w)
    metrics = {'rms_error_capped_reference_after_transient': 0.01,
               'loads_after_transient': {
                   'tower_base_del_Nm': tower_del, 'shaft_del_Nm': 0.1 * tower_del,
                   'tower_del_wohler_exponent': 4.0, 'shaft_del_wohler_exponent': 4.0,
                   'time_at_torque_limit_s': torque_limit_s, 'time_at_max_pitch_s': 0.0,
                   'time_at_min_pitch_s': 1.0}}
    return {'id': case['id'], 'status': 'completed', 'metrics': metrics,
            'channels': channels, 'plot': {'wind': [case['mean_speed']] * seconds,
                                           'power': plot_power.tolist()}}


def _results(manifest):
    out = {}
    for i, c in enumerate(manifest['cases']):
        power = 1e6 * c['mean_speed'] / 4.0
        out[c['id']] = _result(c, power, 1e6 * (1 + i), 1.2 + 0.01 * i, float(i))
    return out


def test_every_wind_class_gets_its_aep_and_lifetime_dels(tmp_path, turbine, monkeypatch):
    monkeypatch.chdir(ROOT)
    manifest = _manifest(tmp_path, turbine, wind_classes=['I', 'III'], controllers=['rosco'])
    results = _results(manifest)
    summary = cr.summarise(manifest, results)
    (entry,) = summary['controllers']
    assert set(entry['classes']) == {'I', 'III'}
    edges = cs.bin_edges([8.0, 14.0], None, None)
    powers = [b['electrical_power']['mean'] for b in summary['bins']]
    for wc in ('I', 'III'):
        p = cs.bin_probabilities(edges, cs.CLASS_MEAN_SPEED_MPS[wc], 2.0)
        assert entry['classes'][wc]['aep_MWh'] == pytest.approx(
            float(np.sum(p * np.array(powers))) * cs.HOURS_PER_YEAR / 1e6, rel=1e-12)
    # a lower annual mean puts less of the year in the 14 m/s bin: less energy
    assert entry['classes']['III']['aep_MWh'] < entry['classes']['I']['aep_MWh']
    assert entry['aep_MWh'] == entry['classes']['I']['aep_MWh']      # the first: headline
    cr.write_report(str(tmp_path / 'out'), manifest, results, plots=False)
    with open(tmp_path / 'out' / 'results' / 'controllers.csv', encoding='utf-8') as f:
        row = next(csv.DictReader(f))
    assert float(row['class_III_aep_MWh']) == pytest.approx(entry['classes']['III']['aep_MWh'])
    text = (tmp_path / 'out' / 'summary.md').read_text()
    assert 'Wind class I (annual mean 10 m/s)' in text
    assert 'Wind class III (annual mean 7.5 m/s)' in text


def test_extremes_name_the_case_that_gave_them(tmp_path, turbine, monkeypatch):
    monkeypatch.chdir(ROOT)
    manifest = _manifest(tmp_path, turbine, seeds_per_speed=2)
    results = _results(manifest)
    rows = cr.extremes(manifest['cases'], results)
    for ctrl in {c['label'] for c in manifest['cases']}:
        mine = [c for c in manifest['cases'] if c['label'] == ctrl]
        top = max(mine, key=lambda c: results[c['id']]['channels']['rotor_speed']['max'])
        (row,) = [r for r in rows if r['label'] == ctrl and r['channel'] == 'rotor_speed']
        assert row['max_case'] == top['id']
        assert row['max'] == results[top['id']]['channels']['rotor_speed']['max']
        assert (row['max_speed'], row['max_seed']) == (top['mean_speed'], top['seed'])
    # a failed case's figures are not an extreme of the campaign
    worst = max(manifest['cases'], key=lambda c: results[c['id']]['channels']['rotor_speed']
                ['max'])
    results[worst['id']] = {**results[worst['id']], 'status': 'failed'}
    rows = cr.extremes(manifest['cases'], results)
    assert all(r['max_case'] != worst['id'] for r in rows)


def test_power_band_and_time_at_limits_per_bin(tmp_path, turbine, monkeypatch):
    monkeypatch.chdir(ROOT)
    manifest = _manifest(tmp_path, turbine, seeds_per_speed=2, controllers=['rosco'])
    results = _results(manifest)
    summary = cr.summarise(manifest, results)
    skip = math.ceil(manifest['campaign']['transient'])
    for b in summary['bins']:
        group = [c for c in manifest['cases'] if c['mean_speed'] == b['mean_speed']]
        pooled = np.concatenate([results[c['id']]['plot']['power'][skip:] for c in group])
        assert (b['power_p05'], b['power_p95']) == tuple(np.percentile(pooled, [5, 95]))
        assert b['power_p05'] < b['electrical_power']['mean'] < b['power_p95']
        assert b['time_at_torque_limit_s'] == pytest.approx(np.mean(
            [results[c['id']]['metrics']['loads_after_transient']['time_at_torque_limit_s']
             for c in group]))


@pytest.mark.parametrize('classes, expected', [
    (['IV'], "wind_classes = 'IV' is invalid: must be one of 'I', 'II', 'III'"),
    (['I', 'I'], "wind_classes = ['I', 'I'] is invalid: must be a list of distinct wind"),
    ([], 'wind_classes = [] is invalid: must be a list of distinct wind classes'),
    ('I', "wind_classes = 'I' is invalid: must be a list (one of 'I', 'II', 'III')"),
])
def test_bad_wind_classes_are_one_line(tmp_path, monkeypatch, classes, expected):
    monkeypatch.chdir(ROOT)
    data = yaml.safe_load(SMOKE.read_text())
    data['wind_classes'] = classes
    path = tmp_path / 'c.yaml'
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(cp.ConfigError) as err:
        cp.load_campaign(str(path))
    assert expected in str(err.value) and '\n' not in str(err.value)


def test_wind_class_and_wind_classes_must_agree(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    data = yaml.safe_load(SMOKE.read_text())
    data['wind_classes'] = ['II', 'I']          # the file's wind_class is I
    path = tmp_path / 'c.yaml'
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(cp.ConfigError, match='is not the first of wind_classes'):
        cp.load_campaign(str(path))


def test_campaign_report_dir_prints_the_tables_again(tmp_path, turbine, monkeypatch, capsys):
    from vswt_bringup.cli import build_parser
    monkeypatch.chdir(ROOT)
    manifest = _manifest(tmp_path, turbine, wind_classes=['I', 'II', 'III'])
    results = _results(manifest)
    out = tmp_path / 'campaign'
    for c in manifest['cases']:
        (out / c['dir']).mkdir(parents=True)
        cr.write_json_atomic(str(out / c['dir'] / 'result.json'), results[c['id']])
    cr.write_json_atomic(str(out / 'manifest.json'), manifest)
    args = build_parser().parse_args(['campaign', 'report', str(out), '--no-plots'])
    assert args.func(args) == 0
    printed = capsys.readouterr().out
    assert printed.startswith('# vswt campaign test')
    assert printed.count('Wind class ') == 3
    assert f'rewritten from {len(results)} stored case results' in printed
    args = build_parser().parse_args(['campaign', 'report'])
    with pytest.raises(cp.ConfigError, match='give the campaign directory'):
        args.func(args)

"""``vswt compare``: a short comparison through the distributed graph, read back from the bags."""

import argparse
import json
import math

import numpy as np
import pytest
from helpers import ROOT, run_cli

HORIZON = 3.0


@pytest.fixture(scope='module')
def short_compare(tmp_path_factory):
    out = tmp_path_factory.mktemp('compare') / 'cmp'
    proc = run_cli(['compare', '--region', '2', '--uncertainty', 'off', '--variant',
                    'corrected', '--controllers', 'swtc,qft', '--horizon', HORIZON,
                    '--jobs', '2', '--out', out], timeout=150)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out, proc


def _rms_from_bag(bag_dir):
    """RMS of omega_r - 9.5 v_w / 63 and the first command, decoded with rosbags."""
    from rosbags.highlevel import AnyReader
    speed, wind, commands = {}, {}, []
    with AnyReader([bag_dir]) as reader:
        conns = [c for c in reader.connections if c.topic in ('/rotor_speed', '/wind', '/command')]
        for conn, _t, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            if conn.topic == '/rotor_speed':
                speed[stamp] = msg.rotor_speed
            elif conn.topic == '/wind':
                wind[stamp] = msg.wind_speed
            else:
                commands.append((stamp, msg))
    stamps = sorted(speed)
    assert stamps == sorted(wind)
    err = np.array([speed[s] - 9.5 * wind[s] / 63.0 for s in stamps])
    commands.sort(key=lambda c: c[0])
    return float(np.sqrt(np.mean(err ** 2))), len(stamps), commands[0][1]


def test_every_run_has_a_bag_and_the_table_comes_from_it(short_compare):
    out, proc = short_compare
    report = json.loads((out / 'compare.json').read_text())
    runs = {r['controller']: r for r in report['runs']}
    assert set(runs) == {'swtc', 'qft'}
    lines = proc.stdout.splitlines()
    row = next(ln for ln in lines if ln.strip().startswith('ours, corrected'))
    paper = next(ln for ln in lines if ln.strip().startswith('paper'))
    assert '0.3735' in paper and '0.0245' in paper                # Region II without uncertainty
    for name, run in runs.items():
        assert run['status'] == 'completed', run
        rms, steps, first = _rms_from_bag(out / 'runs' / run['run_dir'].split('/')[-1] / 'bag')
        assert steps == int(round(HORIZON / 0.01))
        assert run['metrics']['rms_tracking_error'] == pytest.approx(rms, rel=1e-12)
        assert f'{rms:.4f}' in row                             # the printed cell is the bag's
        assert first.controller == name
    # the corrected QFT variant file reached the node: e = omega_opt - omega_r, so the first
    # command of the overspeeding rotor (1.26 > 9.5 * 7 / 63 rad/s) is +9598 e > 0
    assert any(p.endswith('variants/corrected/qft.yaml') for p in runs['qft']['params_files'])
    _, _, first = _rms_from_bag(out / 'runs' / runs['qft']['run_dir'].split('/')[-1] / 'bag')
    assert first.generator_torque_ref == pytest.approx(9598.0 * (1.26 - 9.5 * 7.0 / 63.0),
                                                       rel=1e-9)
    assert first.pitch_ref_deg == 0.0


def test_outputs_written(short_compare):
    out, proc = short_compare
    md = (out / 'compare.md').read_text()
    assert '| Without uncertainty | paper | 0.3735 | 0.0245 | 0.0115 | 0.0101 |' in md
    assert '| Without uncertainty | ours, corrected |' in md
    plots = out / 'plots' / 'without_uncertainty_corrected'
    for name in ('fig15_rotor_speed_region2.png', 'fig17_torque_effort_region2.png',
                 'fig20_power_vs_wind_swtc_pi.png', 'fig21_tracking_error_region2.png',
                 'fig19_power_vs_wind_qsmc.png'):
        data = (plots / name).read_bytes()
        assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 5000, name
    assert 'Per run' in proc.stdout


# --------------------------------------------------------------------- no ROS needed below
def _args(tmp_path, **kw):
    base = dict(region='2', uncertainty='off', variant='both', controllers='qft', horizon=3.0,
                period=None, convergence=False, jobs=1, transient=10.0, params=[],
                step_timeout=120.0, retries=1, set=None, composed=False, engine='graph',
                out=str(tmp_path / 'out'), no_plots=True)
    base.update(kw)
    return argparse.Namespace(**base)


def test_unavailable_controller_is_reported_not_run(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(ROOT)
    from vswt_bringup import compare as runs
    from vswt_bringup.commands import compare
    monkeypatch.setattr(runs, 'controller_availability',
                        lambda name: (False, f'module vswt_controller.{name}_node is not '
                                             f'installed'))
    assert compare._cmd_compare(_args(tmp_path)) == 0
    text = capsys.readouterr().out
    assert 'QFT not available (module vswt_controller.qft_node is not installed)' in text
    row = next(ln for ln in text.splitlines() if ln.strip().startswith('ours, literal'))
    assert row.split('|')[1].split()[1] == 'n/a'
    report = json.loads((tmp_path / 'out' / 'compare.json').read_text())
    assert report['not_available'] == {'qft': 'module vswt_controller.qft_node is not installed'}
    assert all(r['status'] == 'not available' for r in report['runs'])


def test_real_availability_of_the_linear_controllers():
    from vswt_bringup.compare import controller_availability
    for name in ('swtc', 'pi', 'qft'):
        ok, why = controller_availability(name)
        assert ok, why
    ok, why = controller_availability('nonexistent')
    assert not ok and 'schema' in why


def test_variant_files_exist_for_every_linear_controller(monkeypatch):
    monkeypatch.chdir(ROOT)
    from vswt_bringup.compare import variant_files
    from vswt_common.config import load_params_file
    for variant in ('literal', 'corrected'):
        for name, region in (('swtc', 2), ('pi', 3), ('qft', 2), ('qft', 3)):
            files = variant_files(variant, [name], region)
            assert files, (variant, name)
            for f in files:
                sections = load_params_file(f).sections
                assert set(sections) == {name}
                assert sections[name], f                     # never an empty section


def test_bad_options(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    from vswt_bringup.commands import compare
    from vswt_common.config import ConfigError
    with pytest.raises(ConfigError, match='controllers'):
        compare._cmd_compare(_args(tmp_path, controllers='pi'))        # PI is Region III
    with pytest.raises(ConfigError, match='jobs'):
        compare._cmd_compare(_args(tmp_path, jobs=0))
    with pytest.raises(ConfigError, match='--seeds applies to --set only'):
        compare._cmd_compare(_args(tmp_path, seeds=[1]))
    with pytest.raises(ConfigError,
                       match='--seeds 2 -1: seeds must be a non-empty list of integers >= 0'):
        compare._cmd_compare(_args(tmp_path, set='turbulent', region='both',
                                   uncertainty='both', seeds=[2, -1]))
    (tmp_path / 'full').mkdir()
    (tmp_path / 'full' / 'x').write_text('x')
    with pytest.raises(ConfigError, match='not empty'):
        compare._cmd_compare(_args(tmp_path, out=str(tmp_path / 'full')))


def test_holdable_split_only_in_region3():
    from vswt_common.turbine import load_turbine_parameters
    from vswt_plant.model import holdable_wind_range
    lo, hi = holdable_wind_range(load_turbine_parameters())
    # the paper's Region III wind 7 sin(0.1 t) + 18 is above hi for 45 % of 100 s
    t = np.arange(0.0, 100.0, 0.01)
    v = 7 * np.sin(0.1 * t) + 18
    assert np.mean(v > hi) == pytest.approx(0.451, abs=0.002)
    assert not np.any(v < lo)
    assert math.isfinite(lo) and math.isfinite(hi)

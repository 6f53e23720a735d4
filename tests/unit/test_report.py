"""ROS-free offline analysis.

``vswt report`` metrics on a synthetic bag, ``vswt info`` text, and the ROS-free parts of ``vswt
replay`` (topic selection, comparison of payloads).

The bags are written with vswt_bag from the project's own .msg files (CDR from
rosbags' type system), so the metrics are checked against values known in closed form.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

import vswt_bag as bagmod
from vswt_analysis import report
from vswt_bringup import replay
from vswt_bringup.commands import info

ROOT = Path(__file__).resolve().parents[2]
MSG_DIR = ROOT / 'src' / 'vswt_interfaces' / 'msg'
TIME_MSG = 'int32 sec\nuint32 nanosec\n'
HEADER_MSG = 'builtin_interfaces/Time stamp\nstring frame_id\n'
CLOCK_MSG = 'builtin_interfaces/Time clock\n'
PERIOD = 0.01
N = 1000                       # 10 s: 5 s of transient and 5 s after it
TRANSIENT = 5.0
# Loads of the synthetic run: the tower-top displacement xi is a square wave of period 1 s
# (sign flips every 50 steps), amplitude XI_EARLY up to t = 5 s and XI_LATE after; the
# shaft twist is DELTA0 + DELTA_AMP cos(2 pi t) with omega_r - omega_g / N_g = SLIP.
XI_EARLY, XI_LATE = 0.02, 0.01
DELTA0, DELTA_AMP, SLIP = 4e-3, 1e-4, 1e-3
STEP_QOS = bagmod.qos_profiles_yaml([bagmod.QosProfile(history='unknown', depth=0,
                                                        durability='transient_local')])


@pytest.fixture(scope='module')
def prefix(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp('prefix')
    files = {('builtin_interfaces', 'Time'): TIME_MSG, ('std_msgs', 'Header'): HEADER_MSG,
             ('rosgraph_msgs', 'Clock'): CLOCK_MSG}
    files.update({('vswt_interfaces', p.stem): p.read_text() for p in MSG_DIR.glob('*.msg')})
    for (pkg, typ), text in files.items():
        d = root / 'share' / pkg / 'msg'
        d.mkdir(parents=True, exist_ok=True)
        (d / f'{typ}.msg').write_text(text)
    return root


@pytest.fixture(scope='module')
def store(prefix):
    ts = get_typestore(Stores.EMPTY)
    types = {}
    for path in sorted((prefix / 'share').glob('*/msg/*.msg')):
        pkg = path.parts[-3]
        types.update(get_types_from_msg(path.read_text(), f'{pkg}/msg/{path.stem}'))
    ts.register(types)
    return ts


def _stamp(ts, k):
    sec, nsec = divmod(round(k * PERIOD * 1e9), 10**9)
    return ts.types['builtin_interfaces/msg/Time'](sec=sec, nanosec=nsec)


def _header(ts, k):
    return ts.types['std_msgs/msg/Header'](stamp=_stamp(ts, k), frame_id='')


def _hub_wind(ts, value):
    """``hub_wind_speed=value`` where the Wind type has that field (not in older bags)."""
    fields = ts.types['vswt_interfaces/msg/Wind'].__dataclass_fields__
    return {'hub_wind_speed': value} if 'hub_wind_speed' in fields else {}


def write_synthetic_bag(bag_dir: Path, prefix: Path, ts, turbine, *, n=N,
                        with_estimates=True, with_truth=True, topics_only=None):
    """Write a bag of a Region II run with known figures (see the test below for them)."""
    t = ts.types
    defs = {}
    types = {'/clock': 'rosgraph_msgs/msg/Clock', '/wind': 'vswt_interfaces/msg/Wind',
             '/rotor_speed': 'vswt_interfaces/msg/RotorSpeed',
             '/command': 'vswt_interfaces/msg/Command'}
    if with_truth:
        types['/truth/plant_state'] = 'vswt_interfaces/msg/PlantState'
    if with_estimates:
        types['/state_estimate'] = 'vswt_interfaces/msg/StateEstimate'
        types['/disturbance_estimate'] = 'vswt_interfaces/msg/DisturbanceEstimate'
    if topics_only is not None:
        types = {k: v for k, v in types.items() if k in topics_only}
    ref = 9.5 * 7.0 / 63.0
    tq_max = turbine.max_generator_torque
    with bagmod.BagWriter(bag_dir, chunk_size=64 * 1024) as w:
        for topic, typ in types.items():
            if typ not in defs:
                defs[typ] = bagmod.message_definition(typ, [prefix])
            w.add_topic(topic, typ, defs[typ], STEP_QOS)

        def put(topic, msg, k):
            if topic in types:
                w.write(topic, round(k * PERIOD * 1e9),
                        bytes(ts.serialize_cdr(msg, types[topic])))

        for k in range(n):
            time_s = k * PERIOD
            late = time_s > TRANSIENT
            put('/clock', t['rosgraph_msgs/msg/Clock'](clock=_stamp(ts, k)), k)
            put('/wind', t['vswt_interfaces/msg/Wind'](header=_header(ts, k), wind_speed=7.0,
                                                       **_hub_wind(ts, 7.0)), k)
            speed = ref + (0.1 if late else 0.2)
            put('/rotor_speed', t['vswt_interfaces/msg/RotorSpeed'](
                header=_header(ts, k), rotor_speed=speed), k)
            xi = (XI_LATE if late else XI_EARLY) * (1.0 if (k // 50) % 2 == 0 else -1.0)
            delta = DELTA0 + DELTA_AMP * math.cos(2.0 * math.pi * k / 100)
            state = np.array([speed, 97 * (speed - SLIP), delta, xi, 0.0, 1.0, 2.0,
                              100.0 * time_s])
            dist = np.full(8, 0.1)
            put('/truth/plant_state', t['vswt_interfaces/msg/PlantState'](
                header=_header(ts, k), rotor_speed=state[0], generator_speed=state[1],
                shaft_twist=state[2], tower_displacement=state[3], tower_velocity=0.0,
                pitch_deg=state[5], pitch_rate_deg=state[6], generator_torque=state[7],
                wind_speed=7.0, relative_wind_speed=7.0, tip_speed_ratio=9.5,
                power_coefficient=0.5, aerodynamic_torque=0.0, aerodynamic_power=3e6,
                thrust_force=0.0, electrical_power=2e6 if late else 1e6,
                rotor_friction_torque=0.0, generator_friction_torque=0.0, disturbance=dist,
                pitch_ref_deg=0.0, generator_torque_ref=0.0,
                command_saturated=k < 10), k)
            tq = tq_max if k < 250 else tq_max - 1000.0 * (time_s - 2.5)
            put('/command', t['vswt_interfaces/msg/Command'](
                header=_header(ts, k), pitch_ref_deg=0.0 if k < 500 else 25.0,
                generator_torque_ref=tq, controller='synthetic'), k)
            est = state + 0.01
            put('/state_estimate', t['vswt_interfaces/msg/StateEstimate'](
                header=_header(ts, k), rotor_speed=est[0], generator_speed=est[1],
                shaft_twist=est[2], tower_displacement=est[3], tower_velocity=est[4],
                pitch_deg=est[5], pitch_rate_deg=est[6], generator_torque=est[7],
                innovation=-0.01), k)
            dhat = dist + 0.02 * np.arange(1, 9)
            put('/disturbance_estimate', t['vswt_interfaces/msg/DisturbanceEstimate'](
                header=_header(ts, k), disturbance=dhat, norm=float(np.linalg.norm(dhat))), k)
    return bag_dir


@pytest.fixture(scope='module')
def synthetic(tmp_path_factory, prefix, store, turbine):
    return write_synthetic_bag(tmp_path_factory.mktemp('synth') / 'bag', prefix, store, turbine)


# ----------------------------------------------------------------------------- metrics
@pytest.fixture(scope='module')
def synthetic_run(synthetic):
    return report.load_run(synthetic)


def test_metrics_of_a_known_run(synthetic_run, turbine):
    m = report.compute_metrics(synthetic_run, turbine, region=2, transient=TRANSIENT)
    assert m['steps'] == N and m['control_period_s'] == pytest.approx(PERIOD)
    assert m['horizon_s'] == pytest.approx(N * PERIOD)
    assert m['controllers'] == ['synthetic']
    early, late = 501, N - 501              # t <= 5 s (k = 0..500), t > 5 s
    assert m['rms_tracking_error'] == pytest.approx(
        math.sqrt((early * 0.04 + late * 0.01) / N), rel=1e-9)
    assert m['rms_tracking_error_after_transient'] == pytest.approx(0.1, rel=1e-9)
    assert m['max_abs_tracking_error_after_transient'] == pytest.approx(0.1, rel=1e-9)
    assert m['mean_electrical_power'] == pytest.approx((early * 1e6 + late * 2e6) / N)
    assert m['mean_electrical_power_after_transient'] == pytest.approx(2e6)
    assert m['mean_aerodynamic_power'] == pytest.approx(3e6)
    assert m['time_at_torque_limit_s'] == pytest.approx(2.51)   # k = 0..250
    assert m['time_at_max_pitch_s'] == pytest.approx(5.0)
    assert m['time_at_min_pitch_s'] == pytest.approx(5.0)
    assert m['pitch_travel_deg'] == pytest.approx(2.0 * PERIOD * N)    # integral |theta_dot| dt
    assert m['pitch_ref_travel_deg'] == pytest.approx(25.0)
    assert m['rms_generator_torque_rate'] == pytest.approx(100.0, rel=1e-6)
    assert m['rms_generator_torque_ref_rate'] == pytest.approx(
        1000.0 * math.sqrt((N - 251) / (N - 1)), rel=1e-6)   # 250 zero steps
    assert m['saturated_commands'] == 10
    for name, value in m['rms_state_estimation_error'].items():
        assert value == pytest.approx(0.01, rel=1e-6), name
    assert m['rms_disturbance_estimation_error'] == pytest.approx(
        [0.02 * j for j in range(1, 9)], rel=1e-9)


def test_loads_of_a_known_run(synthetic_run, turbine):
    """Loads whole run and after the transient, against hand rainflow counts (ASTM E1049)."""
    m = report.compute_metrics(synthetic_run, turbine, region=2, transient=TRANSIENT)
    whole, after = m['loads'], m['loads_after_transient']
    assert whole['samples'] == N and after['samples'] == N - 501
    assert whole['duration_s'] == pytest.approx(10.0)
    assert after['duration_s'] == pytest.approx(4.99)
    assert whole['equivalent_cycles'] == pytest.approx(10.0)     # 1 Hz x duration

    # Tower: M_tb = K_t xi H. Reversals of the whole run: +A1 -A1 ... +A1 (11, t <= 5 s)
    # then -A2 +A2 ... -A2 (9). ASTM: 9 half cycles of 2 A1 while three points are held
    # and one more in the residue (5 cycles), 4 full cycles of 2 A2 closed inside the last
    # A1 range, and the residue half cycle of A1 + A2.
    kh = turbine.tower_stiffness * turbine.hub_height
    a1, a2 = XI_EARLY * kh, XI_LATE * kh
    damage = 5 * (2 * a1) ** 4 + 4 * (2 * a2) ** 4 + 0.5 * (a1 + a2) ** 4
    assert whole['tower_base_del_Nm'] == pytest.approx((damage / 10.0) ** 0.25, rel=1e-9)
    # After 5 s: +A2 -A2 ... -A2, 10 reversals, 9 half cycles of 2 A2 in 4.99 s.
    assert after['tower_base_del_Nm'] == pytest.approx(2 * a2 * (4.5 / 4.99) ** 0.25,
                                                       rel=1e-9)
    assert whole['tower_base_moment_max_abs_Nm'] == pytest.approx(a1, rel=1e-12)
    assert after['tower_base_moment_max_abs_Nm'] == pytest.approx(a2, rel=1e-12)

    # Shaft: T_s = K_s delta + D_s (omega_r - omega_g / N_g) = K_s delta + D_s SLIP.
    # delta - DELTA0 = a cos(2 pi t): reversals +a, -a, ... (20, every 0.5 s), then c a at
    # t = 9.99 s (c = cos(0.02 pi)): 19 half cycles of 2a and one of (1 + c) a.
    a = DELTA_AMP * turbine.shaft_stiffness
    c = math.cos(0.02 * math.pi)
    damage = 9.5 * (2 * a) ** 4 + 0.5 * ((1 + c) * a) ** 4
    assert whole['shaft_del_Nm'] == pytest.approx((damage / 10.0) ** 0.25, rel=1e-9)
    # After 5 s: c a, -a, +a, ..., -a, c a: 4 cycles of 2a and 1 of (1 + c) a.
    damage = 4 * (2 * a) ** 4 + ((1 + c) * a) ** 4
    assert after['shaft_del_Nm'] == pytest.approx((damage / 4.99) ** 0.25, rel=1e-9)
    assert whole['shaft_torque_max_abs_Nm'] == pytest.approx(
        turbine.shaft_stiffness * (DELTA0 + DELTA_AMP) + turbine.shaft_damping * SLIP,
        rel=1e-9)
    assert whole['tower_del_wohler_exponent'] == 4.0
    assert whole['shaft_del_wohler_exponent'] == 4.0

    # Actuators, energy, limits (see test_metrics_of_a_known_run for the signals).
    assert whole['pitch_travel_deg'] == pytest.approx(2.0 * PERIOD * N)
    assert after['pitch_travel_deg'] == pytest.approx(2.0 * PERIOD * (N - 501))
    assert whole['pitch_ref_travel_deg'] == pytest.approx(25.0)
    assert after['pitch_ref_travel_deg'] == 0.0               # the step is at t = 5 s
    assert whole['torque_rate_rms_Nm_per_s'] == pytest.approx(100.0, rel=1e-6)
    assert after['torque_rate_rms_Nm_per_s'] == pytest.approx(100.0, rel=1e-6)
    assert whole['torque_ref_rate_rms_Nm_per_s'] == pytest.approx(
        m['rms_generator_torque_ref_rate'], rel=1e-12)
    assert after['torque_ref_rate_rms_Nm_per_s'] == pytest.approx(1000.0, rel=1e-6)
    assert whole['energy_kWh'] == pytest.approx((501 * 1e6 + 499 * 2e6) * PERIOD / 3.6e6)
    assert after['energy_kWh'] == pytest.approx(499 * 2e6 * PERIOD / 3.6e6)
    assert whole['mean_power_W'] == pytest.approx(m['mean_electrical_power'])
    assert after['mean_power_W'] == pytest.approx(2e6)
    for key in ('time_at_torque_limit_s', 'time_at_max_pitch_s', 'time_at_min_pitch_s'):
        assert whole[key] == pytest.approx(m[key]), key
    assert after['time_at_torque_limit_s'] == 0.0
    assert after['time_at_max_pitch_s'] == pytest.approx(4.99)
    assert after['time_at_min_pitch_s'] == 0.0

    lines = report.format_metrics(m)
    row = next(ln for ln in lines if ln.lstrip().startswith('tower-base DEL'))
    assert row.split()[-4:] == [f"{whole['tower_base_del_Nm'] * 1e-6:.4f}",
                                f"{after['tower_base_del_Nm'] * 1e-6:.4f}", 'MN', 'm']
    assert any('t > 5 s' in ln and 'whole run' in ln for ln in lines)
    assert any('m = 4 (tower), 4 (shaft)' in ln for ln in lines)
    row = next(ln for ln in lines if ln.lstrip().startswith('time at max pitch'))
    assert row.split()[-3:] == ['5.00', '4.99', 's']
    assert not any(ln.lstrip().startswith('time at limits') for ln in lines)  # in the block


def test_region_3_tracks_the_rated_speed(synthetic_run, turbine):
    m = report.compute_metrics(synthetic_run, turbine, region=3, transient=TRANSIENT)
    ref = 9.5 * 7.0 / 63.0
    assert m['rms_tracking_error_after_transient'] == pytest.approx(
        abs(ref + 0.1 - turbine.rated_rotor_speed), rel=1e-9)
    assert m['reference'].startswith('rated')


def test_estimates_against_a_separate_truth_bag(tmp_path, prefix, store, turbine,
                                                synthetic_run):
    rerun = write_synthetic_bag(tmp_path / 'rerun', prefix, store, turbine, with_truth=False)
    m = report.compute_metrics(report.load_run(rerun), turbine, 2, truth=synthetic_run)
    assert m['rms_state_estimation_error']['rotor_speed'] == pytest.approx(0.01, rel=1e-6)
    assert m['state_estimate_max_abs_difference_from_truth_bag'] == 0.0
    assert m['state_estimate_matched_steps_with_truth_bag'] == N
    assert m['plant_from'] == 'truth bag'


@pytest.mark.slow
def test_report_writes_strict_json_and_plots(tmp_path, synthetic):
    out = tmp_path / 'out'
    doc, warnings = report.make_report(str(synthetic), out=str(out), transient=30.0)
    assert any('region unknown' in w for w in warnings)   # a bare bag: Region II assumed
    text = (out / 'metrics.json').read_text()
    assert 'NaN' not in text
    data = json.loads(text)
    assert data['metrics']['rms_tracking_error_after_transient'] is None   # nothing after 30 s
    assert data['metrics']['loads_after_transient']['shaft_del_Nm'] is None
    assert data['metrics']['loads_after_transient']['samples'] == 0
    assert data['metrics']['loads']['shaft_del_Nm'] > 0.0
    assert data['region'] == 2 and data['region_source'] == 'default'
    assert set(data['plots']) == {'tracking.png', 'actuators.png', 'power_wind.png',
                                  'state_estimate.png', 'disturbance_estimate.png'}
    for name in data['plots']:
        assert (out / name).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_region_from_the_run_directory(tmp_path, synthetic):
    run_dir = tmp_path / 'run'
    shutil.copytree(synthetic, run_dir / 'bag')
    scenario = tmp_path / 'scenario.yaml'
    scenario.write_text('/**:\n  ros__parameters:\n    region: 3\n')
    (run_dir / 'summary.json').write_text(json.dumps({'scenario_file': str(scenario)}))
    doc, warnings = report.make_report(str(run_dir), plots=False)
    assert doc['region'] == 3 and doc['region_source'].startswith('scenario')
    assert Path(doc['out']) == run_dir / 'report' and not warnings
    (run_dir / 'summary.json').write_text(json.dumps({'metrics': {'region': 2}}))
    assert report.resolve_region(run_dir / 'bag', None) == (2, 'summary.json')
    assert report.resolve_region(run_dir / 'bag', 3) == (3, '--region')


def test_partial_bags_give_the_metrics_they_support(tmp_path, prefix, store, turbine):
    only = write_synthetic_bag(tmp_path / 'cmd', prefix, store, turbine, n=50,
                               topics_only={'/command', '/wind'})
    m = report.compute_metrics(report.load_run(only), turbine, 2)
    assert 'rms_tracking_error' not in m and 'mean_electrical_power' not in m
    assert m['time_at_torque_limit_s'] == pytest.approx(0.5)
    assert math.isnan(m['loads']['tower_base_del_Nm'])           # no plant state
    assert m['loads']['time_at_torque_limit_s'] == pytest.approx(0.5)
    with pytest.raises(report.ReportError, match='none of the topics'):
        clock_only = write_synthetic_bag(tmp_path / 'clk', prefix, store, turbine, n=5,
                                         topics_only={'/clock'})
        report.make_report(str(clock_only), out=str(tmp_path / 'o'), plots=False)


def test_a_repeated_stamp_keeps_the_message_logged_first(tmp_path, prefix, store):
    """The loader reads in stored order; a stamp seen twice keeps the earlier log time."""
    typ = 'vswt_interfaces/msg/RotorSpeed'
    bag_dir = tmp_path / 'dup'

    def speed(k, value):
        msg = store.types[typ](header=_header(store, k), rotor_speed=value)
        return bytes(store.serialize_cdr(msg, typ))

    with bagmod.BagWriter(bag_dir, chunk_size=256) as w:   # several chunks
        w.add_topic('/rotor_speed', typ, bagmod.message_definition(typ, [prefix]), STEP_QOS)
        for k in range(40):
            w.write('/rotor_speed', 1000 + 10 * k, speed(k, float(k)))
        w.write('/rotor_speed', 5, speed(3, -1.0))           # stored last, logged first
        w.write('/rotor_speed', 5000, speed(7, -2.0))        # stored and logged last
    run = report.load_run(bag_dir)
    s = run.get('/rotor_speed')
    assert len(s) == 40 and list(s.stamps) == sorted(s.stamps)
    expected = [float(k) for k in range(40)]
    expected[3] = -1.0
    assert list(s['rotor_speed']) == expected
    # the same as the first message per stamp of a reader in log-time order
    first = {}
    for _topic, _log, msg in bagmod.iter_decoded(bag_dir, '/rotor_speed'):
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        first.setdefault(stamp, msg.rotor_speed)
    assert [first[t] for t in s.stamps] == expected


def test_report_of_a_truncated_bag_warns_and_covers_the_complete_chunks(tmp_path, synthetic):
    cut = tmp_path / 'cut'
    cut.mkdir()
    data = (synthetic / 'bag_0.mcap').read_bytes()
    from mcap.reader import make_reader
    with open(synthetic / 'bag_0.mcap', 'rb') as f:
        chunks = sorted(make_reader(f).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)
    mid = chunks[len(chunks) // 2]
    (cut / 'bag_0.mcap').write_bytes(data[:mid.chunk_start_offset + mid.chunk_length // 2])
    doc, warnings = report.make_report(str(cut), out=str(tmp_path / 'o'), region=2,
                                       plots=False)
    assert doc['truncated'] is True
    assert any('truncated' in w for w in warnings)
    assert 0 < doc['metrics']['steps'] < N


@pytest.mark.slow
def test_report_cli_imports_no_rclpy(tmp_path, synthetic):
    """``vswt report`` and ``vswt info`` run where rclpy cannot even be imported.

    Plots without ROS: see tests/integration/test_replay.py.
    """
    code = (
        'import sys\n'
        "sys.modules['rclpy'] = None\n"            # any `import rclpy` raises ImportError
        'from vswt_bringup import cli\n'
        'try:\n'
        '    cli.main(sys.argv[1:])\n'
        'except SystemExit as e:\n'
        '    sys.exit(e.code)\n')
    env = {'PATH': '/usr/bin:/bin', 'HOME': str(tmp_path)}     # the installed packages
    for args in (['report', str(synthetic), '--out', str(tmp_path / 'r'), '--region', '2',
                  '--turbine', str(ROOT / 'config' / 'turbine.yaml'), '--no-plots'],
                 ['info', str(synthetic)]):
        proc = subprocess.run([sys.executable, '-X', 'importtime', '-c', code, *args],
                              env=env, capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr[-2000:]
        imported = {line.split('|')[-1].strip() for line in proc.stderr.splitlines()
                    if line.startswith('import time:')}
        assert not any(name.split('.')[0] == 'rclpy' for name in imported)
    assert json.loads((tmp_path / 'r' / 'metrics.json').read_text())['metrics']['steps'] == N


# -------------------------------------------------------------------------------- info
def test_info_text_follows_ros2_bag_info(synthetic):
    s = bagmod.read_bag_summary(synthetic)
    text = info.format_info(s)
    lines = text.splitlines()
    assert lines[0] == ''
    assert lines[1] == 'Files:             bag_0.mcap'
    assert lines[3] == 'Storage id:        mcap'
    assert 'Duration:          9.990000000s' in lines
    assert 'Start:             ' in text and '(0.000000000)' in text
    assert 'End:               ' in text and '(9.990000000)' in text
    assert f'Messages:          {7 * N}' in lines
    topic_lines = [ln for ln in lines if 'Topic: ' in ln]
    assert topic_lines[0].startswith('Topic information: Topic: /clock | Type: '
                                     'rosgraph_msgs/msg/Clock | Count: 1000 | '
                                     'Serialization Format: cdr')
    assert all(ln.startswith(' ' * 19 + 'Topic: ') for ln in topic_lines[1:])
    assert len(topic_lines) == 7
    assert 'Status:            complete' in text


@pytest.mark.parametrize('size, text', [(0, '0 B'), (1023, '1023 B'), (1024, '1.0 KiB'),
                                        (1536, '1.5 KiB'), (5 * 2**20, '5.0 MiB')])
def test_file_size_text(size, text):
    assert info.format_file_size(size) == text


# ------------------------------------------------------------------------------ replay
def _summary(topics_counts):
    return SimpleNamespace(path=Path('/bags/b'), topics={
        t: SimpleNamespace(message_count=c, type='pkg/msg/T') for t, c in topics_counts.items()})


BAG_TOPICS = {'/clock': 10, '/wind': 10, '/rotor_speed': 10, '/command': 10,
              '/truth/plant_state': 10, '/vswt/step_ack': 30, '/vswt/ready': 3,
              '/rosout': 0, '/state_estimate': 10}


def test_select_topics_default_filters_and_errors():
    s = _summary(BAG_TOPICS)
    chosen, _ = replay.select_topics(s)
    assert chosen == ['/clock', '/command', '/rotor_speed', '/state_estimate',
                      '/truth/plant_state', '/wind']        # no handshake, no empty topic
    chosen, notes = replay.select_topics(s, clock=True, exclude=['/truth/plant_state'])
    assert '/clock' not in chosen and '/truth/plant_state' not in chosen and notes
    assert replay.select_topics(s, include=['/vswt/step_ack'])[0] == ['/vswt/step_ack']
    assert replay.select_topics(s, regex='^/(wind|command)$')[0] == ['/command', '/wind']
    assert replay.select_topics(s, exclude_regex='^/(c|t|s)')[0] == ['/rotor_speed', '/wind']
    with pytest.raises(replay.ReplayError, match='topic /nope is not in'):
        replay.select_topics(s, include=['/nope'])
    with pytest.raises(replay.ReplayError, match='--exclude: topic /wnd'):
        replay.select_topics(s, exclude=['/wnd'])
    with pytest.raises(replay.ReplayError, match='matches no topic'):
        replay.select_topics(s, regex='^/none')


def test_rerun_replays_control_inputs_only():
    s = _summary(BAG_TOPICS)
    chosen, notes = replay.select_topics(s, rerun=True, clock=True,
                                         rerun_outputs=('/state_estimate',))
    assert chosen == ['/rotor_speed', '/wind', '/command']
    assert any('/state_estimate' in n for n in notes)
    with pytest.raises(replay.ReplayError, match='control-side inputs'):
        replay.select_topics(s, rerun=True, include=['/truth/plant_state'])


def test_same_cdr_allows_only_trailing_zero_padding():
    assert replay.same_cdr(b'\x00\x01\x00\x00abc', b'\x00\x01\x00\x00abc\x00')
    assert replay.same_cdr(b'abcd', b'abcd\x00\x00\x00')
    assert not replay.same_cdr(b'abcd', b'abcd\x00\x00\x00\x00')
    assert not replay.same_cdr(b'abcd', b'abcd\x01')
    assert not replay.same_cdr(b'abcd', b'abce')


def test_compare_topics_counts_identical_padded_and_different(tmp_path, prefix, store,
                                                             turbine):
    typ = 'vswt_interfaces/msg/Wind'
    definition = bagmod.message_definition(typ, [prefix])

    def make(path, payloads):
        with bagmod.BagWriter(path) as w:
            w.add_topic('/wind', typ, definition, STEP_QOS)
            for k, data in enumerate(payloads):
                w.write('/wind', k * 10_000_000, data)

    msgs = [bytes(store.serialize_cdr(store.types[typ](header=_header(store, k),
                                                        wind_speed=7.0 + k,
                                                        hub_wind_speed=7.0 + k), typ))
            for k in range(5)]
    make(tmp_path / 'old', msgs)
    make(tmp_path / 'same', msgs)
    make(tmp_path / 'pad', [m + b'\x00' for m in msgs])
    make(tmp_path / 'diff', msgs[:2] + [msgs[3]])
    r = replay.compare_topics(tmp_path / 'same', tmp_path / 'old', ['/wind'])['/wind']
    assert r['reproduced'] and r['identical'] == 5
    r = replay.compare_topics(tmp_path / 'pad', tmp_path / 'old', ['/wind'])['/wind']
    assert r['reproduced'] and r['padding_only'] == 5
    r = replay.compare_topics(tmp_path / 'diff', tmp_path / 'old', ['/wind'])['/wind']
    assert not r['reproduced'] and r['different'] == 1 and r['missing'] == 2
    assert r['first_difference_s'] == pytest.approx(0.02)
    r = replay.compare_topics(tmp_path / 'diff', tmp_path / 'old', ['/wind'],
                              end_ns=25_000_000)['/wind']
    assert r['recorded'] == 3 and r['different'] == 1 and r['missing'] == 0


# ------------------------------------------------- bags recorded before Wind.hub_wind_speed
#: The Wind definition of the bags recorded before the hub point's wind had its own field.
OLDER_WIND_MSG = 'std_msgs/Header header\nfloat64 wind_speed\n'


@pytest.fixture(scope='module')
def older_prefix(tmp_path_factory, prefix) -> Path:
    root = tmp_path_factory.mktemp('older_prefix')
    shutil.copytree(prefix, root, dirs_exist_ok=True)
    (root / 'share' / 'vswt_interfaces' / 'msg' / 'Wind.msg').write_text(OLDER_WIND_MSG)
    return root


@pytest.fixture(scope='module')
def older_store(older_prefix):
    ts = get_typestore(Stores.EMPTY)
    types = {}
    for path in sorted((older_prefix / 'share').glob('*/msg/*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'{path.parts[-3]}/msg/{path.stem}'))
    ts.register(types)
    return ts


def test_a_bag_recorded_before_the_hub_field_reports_as_it_did(tmp_path, prefix, store,
                                                              older_prefix, older_store,
                                                              turbine):
    new = report.compute_metrics(report.load_run(
        write_synthetic_bag(tmp_path / 'new', prefix, store, turbine)), turbine, region=2,
        transient=TRANSIENT)
    older_bag = write_synthetic_bag(tmp_path / 'older', older_prefix, older_store, turbine)
    assert 'hub_wind_speed' not in bagmod.topic_schemas(older_bag)['/wind'][1]
    older = report.compute_metrics(report.load_run(older_bag), turbine, region=2,
                                   transient=TRANSIENT)
    assert older == new
    assert 'Topic: /wind | Type: vswt_interfaces/msg/Wind' in info.format_info(
        bagmod.read_bag_summary(older_bag))


def test_older_wind_reads_its_hub_wind_and_replays_in_todays_layout(tmp_path, older_prefix,
                                                                   older_store, store,
                                                                   prefix):
    from vswt_analysis.series import load_run
    typ = 'vswt_interfaces/msg/Wind'
    with bagmod.BagWriter(tmp_path / 'older') as w:
        for topic in ('/truth/wind', '/wind'):
            w.add_topic(topic, typ, bagmod.message_definition(typ, [older_prefix]), STEP_QOS)
        for k in range(5):
            data = bytes(older_store.serialize_cdr(older_store.types[typ](
                header=_header(older_store, k), wind_speed=9.0 + 0.25 * k), typ))
            w.write('/truth/wind', k * 10_000_000, data)
            w.write('/wind', k * 10_000_000, data)
    wanted = {'/truth/wind': {'wind_speed': 1, 'hub_wind_speed': 1}}
    truth = load_run(tmp_path / 'older', wanted).series['/truth/wind']
    np.testing.assert_array_equal(truth['wind_speed'], 9.0 + 0.25 * np.arange(5))
    np.testing.assert_array_equal(truth['hub_wind_speed'], truth['wind_speed'])  # the plant
    # felt the hub point then
    assert replay.older_wind_topics(tmp_path / 'older') == {'/truth/wind', '/wind'}
    for _topic, _typ, _log, data in bagmod.iter_messages(tmp_path / 'older', ['/wind']):
        msg = store.deserialize_cdr(replay.upgrade_wind_payload(data), typ)   # today's type
        assert msg.hub_wind_speed == msg.wind_speed
        assert store.serialize_cdr(msg, typ) == replay.upgrade_wind_payload(data)
    with bagmod.BagWriter(tmp_path / 'today') as w:
        w.add_topic('/wind', typ, bagmod.message_definition(typ, [prefix]), STEP_QOS)
    assert replay.older_wind_topics(tmp_path / 'today') == set()

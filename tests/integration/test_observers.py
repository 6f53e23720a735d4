"""SMO and NFDO through the distributed graph: `vswt table1`, the bags, and the lockstep."""

import json
import math
import subprocess

import numpy as np
import pytest
from helpers import BIN, ROOT, ros_env, run_cli
from ros_graph import probe_node, settled_graph

HORIZON = 4.0            # s: 400 steps per case
PERIOD = 0.01
N_STEPS = int(round(HORIZON / PERIOD))
CASES = ('without_uncertainty', 'with_uncertainty')



@pytest.fixture(scope='module')
def table1_run(tmp_path_factory):
    out = tmp_path_factory.mktemp('table1') / 'out'
    proc = run_cli(['table1', '--out', out, '--horizon', HORIZON], timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out, proc


def _decoded(bag_dir, topic):
    import vswt_bag as bag
    return [msg for _t, _ns, msg in bag.iter_decoded(bag_dir, topics=[topic])]


def _stamp(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_every_step_has_one_estimate_of_each_observer(table1_run):
    out, _ = table1_run
    expected = [k * 10_000_000 for k in range(N_STEPS)]
    for case in CASES:
        for topic in ('/state_estimate', '/disturbance_estimate'):
            stamps = [_stamp(m) for m in _decoded(out / case / 'bag', topic)]
            assert stamps == expected, (case, topic)


def test_estimation_errors_are_finite_and_decrease(table1_run):
    from vswt_analysis.table1 import errors, load_observer_series
    out, _ = table1_run
    for case in CASES:
        series = load_observer_series(out / case / 'bag')
        assert series['time'].size == N_STEPS
        for name, err in errors(series).items():
            assert np.all(np.isfinite(err)), (case, name)
        err = errors(series)
        t = series['time']
        first, last = t < 1.0, t >= HORIZON - 1.0
        def rms(e):
            return float(np.sqrt(np.mean(e ** 2)))
        # rotor speed: from |0.01| to the quasi-sliding band (K_1 T = 1e-3 rad/s); with
        # uncertainty d_1 = 0.1 sin(0.5 t) peaks at t = pi s, where sliding is marginal
        assert abs(err['rotor_speed'][0]) == pytest.approx(0.01)
        assert rms(err['rotor_speed'][last]) < 0.6 * rms(err['rotor_speed'][first])
        assert np.max(np.abs(err['rotor_speed'][last])) < 2.5e-3
        # generator speed: the drive-train transient of the inconsistent starts decays
        assert rms(err['generator_speed'][last]) < 0.2 * rms(err['generator_speed'][first])
        # the innovation published by the SMO is y - x_hat1 at the same stamp
        np.testing.assert_allclose(series['innovation'], err['rotor_speed'], atol=1e-15)
    # NFDO without uncertainty: T_Fd = 0, the estimate's transient dies out
    series = load_observer_series(out / 'without_uncertainty' / 'bag')
    assert np.all(series['t_fd'] == 0.0)
    e = np.abs(errors(series)['disturbance_norm'])
    assert e[series['time'] >= HORIZON - 1.0].max() < 0.5 * e[series['time'] < 1.0].max()


def test_graph_estimates_are_the_math_modules_on_the_recorded_inputs(table1_run):
    """Replay /rotor_speed, /wind and /command through the ROS-free classes.

    The same numbers as /state_estimate and /disturbance_estimate, so the nodes match inputs by
    stamp exactly as documented (u and v of t_{k-1} over [t_{k-1}, t_k)).
    """
    from vswt_common.turbine import load_turbine_parameters
    from vswt_observers.nfdo import FrictionDisturbanceObserver
    from vswt_observers.smo import SlidingModeObserver
    from vswt_plant.model import TurbineModel, saturate_command
    out, _ = table1_run
    params = load_turbine_parameters()
    model = TurbineModel(params)
    bag_dir = out / 'with_uncertainty' / 'bag'
    y = [m.rotor_speed for m in _decoded(bag_dir, '/rotor_speed')]
    v = [m.wind_speed for m in _decoded(bag_dir, '/wind')]
    u = [saturate_command([m.pitch_ref_deg, m.generator_torque_ref], params)[0]
         for m in _decoded(bag_dir, '/command')]
    fields = ('rotor_speed', 'generator_speed', 'shaft_twist', 'tower_displacement',
              'tower_velocity', 'pitch_deg', 'pitch_rate_deg', 'generator_torque')
    x_hat_graph = np.array([[getattr(m, f) for f in fields]
                            for m in _decoded(bag_dir, '/state_estimate')])
    t_hat_graph = np.array([list(m.disturbance)
                            for m in _decoded(bag_dir, '/disturbance_estimate')])
    smo = SlidingModeObserver(model, [0.06, 0.01, 0, 0, 0, 0, 0, 0], 0.1, 0.1)
    nfdo = FrictionDisturbanceObserver(model)
    x_hat = [smo.start(y[0])]
    t_hat = [nfdo.start(x_hat[0])]
    for k in range(1, N_STEPS):
        x_hat.append(smo.advance(u[k - 1], v[k - 1], y[k], PERIOD))
        t_hat.append(nfdo.advance(x_hat[-1], u[k - 1], v[k - 1], PERIOD))
    np.testing.assert_array_equal(np.array(x_hat), x_hat_graph)
    np.testing.assert_array_equal(np.array(t_hat), t_hat_graph)


def test_table1_report_is_reproduced_from_the_bags_alone(table1_run):
    out, proc = table1_run
    assert 'Table 1' in proc.stdout and '0.00017709' in proc.stdout and '3.3263' in proc.stdout
    first = json.loads((out / 'table1.json').read_text())
    assert first['transient_s'] == pytest.approx(HORIZON / 2)
    for case in CASES:
        for row in ('rotor_speed', 'generator_speed', 'disturbance_norm'):
            m = first['ours'][case][row]
            assert math.isfinite(m['rms']) and math.isfinite(m['rms_after_transient'])
        assert first['ours'][case]['published_norm_consistent']
    # uncertainty makes both speed estimates worse, as in the paper
    ours = first['ours']
    for row in ('rotor_speed', 'generator_speed'):
        assert ours['with_uncertainty'][row]['rms_after_transient'] > \
            ours['without_uncertainty'][row]['rms_after_transient']
    for name in first['plots']:
        assert (out / name).stat().st_size > 10_000, name
    assert len(first['plots']) == 6
    # the same numbers again from the bags alone (what `vswt table1 --analyze-only` does)
    from vswt_analysis.table1 import analyze
    (out / 'table1.json').unlink()
    second, _text = analyze(str(out), None, 'vswt table1 --analyze-only', plots=False)
    assert second['ours'] == first['ours']
    assert json.loads((out / 'table1.json').read_text())['ours'] == first['ours']


def test_observers_never_subscribe_to_ground_truth(tmp_path):
    """Judged on the settled graph (every node found, no endpoint change for a second)."""
    from vswt_bringup.launch import DomainReservation
    reservation = DomainReservation()
    env = ros_env(reservation.domain_id)
    args = ['--ros-args', '--params-file', str(ROOT / 'config' / 'turbine.yaml'),
            '--params-file', str(ROOT / 'config' / 'scenarios' / 'table1.yaml'),
            '-p', 'disturbance_feedback:=true']      # the SMO's largest set of inputs
    procs = [subprocess.Popen([str(BIN / f'vswt-{name}')] + args, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
             for name in ('smo', 'nfdo')]
    wanted = {
        'smo': {'/rotor_speed', '/wind', '/command', '/disturbance_estimate'},
        'nfdo': {'/state_estimate', '/wind', '/command'},
    }
    try:
        with probe_node(reservation.domain_id, 'observer_graph_probe') as probe:
            graph = settled_graph(probe, list(wanted), timeout_s=60.0)
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait(timeout=10)
        reservation.release()
    for name, topics in wanted.items():
        subs = graph[name]['subscriptions']
        data = {t for t in subs if not t.startswith(('/vswt/', '/clock'))}
        assert data == topics, (name, subs)
        assert not [t for t in subs if t.startswith('/truth/')], (name, subs)

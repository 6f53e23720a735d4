"""ROSCO: our use of its tuning, the DISCON interface, and the tuned loop on the plant.

ROS-free: the compiled controller is called through :mod:`vswt_controller.discon`, the
plant is :class:`vswt_plant.integrate.PlantSimulator`.
"""

import math
import os
import shutil
import sys

import numpy as np
import pytest
import yaml

from vswt_common.turbine import load_turbine_parameters
from vswt_controller import rosco_tune
from vswt_controller.discon import DisconError, Measurements, RoscoController

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CONFIG = os.path.join(ROOT, 'config')


def _values_close(a, b, rtol, atol=1e-12):
    a = np.atleast_1d(np.asarray(a, dtype=float))
    b = np.atleast_1d(np.asarray(b, dtype=float))
    return a.shape == b.shape and np.allclose(a, b, rtol=rtol, atol=atol)


@pytest.fixture(scope='module')
def nrel5mw_discon(tmp_path_factory):
    """DISCON.IN written by our pipeline for ROSCO's NREL-5MW example inputs."""
    example = rosco_tune.example_dir()
    with open(os.path.join(example, 'Tune_Cases', 'NREL5MW.yaml'), encoding='utf-8') as f:
        inputs = yaml.safe_load(f)
    turbine_params, controller_params = rosco_tune.tuning_inputs(inputs)
    turbine = rosco_tune.nrel5mw_reference_turbine(turbine_params)
    controller = rosco_tune.tune(turbine, controller_params)
    out = tmp_path_factory.mktemp('nrel5mw')
    path = rosco_tune.write_discon(turbine, controller, str(out),
                                   performance_name='Cp_Ct_Cq.NREL5MW.txt',
                                   write_performance=False)
    shipped = os.path.join(example, 'Test_Cases', 'NREL-5MW', 'DISCON.IN')
    return rosco_tune.read_discon(path), rosco_tune.read_discon(shipped)


@pytest.mark.slow
@pytest.mark.parametrize('key', rosco_tune.GAIN_KEYS)
def test_nrel5mw_gains_match_shipped_example(nrel5mw_discon, key):
    """Every gain ROSCO's tuning derives equals the shipped NREL-5MW DISCON.IN.

    Tolerance: 1e-4 relative, the last printed digit of DISCON.IN's 5-6 significant
    figures (the files are in fact identical but for the date line).
    """
    ours, shipped = nrel5mw_discon
    assert key in shipped
    assert _values_close(ours[key], shipped[key], rtol=1e-4), (key, ours[key], shipped[key])


@pytest.mark.slow
def test_nrel5mw_every_entry_matches(nrel5mw_discon):
    ours, shipped = nrel5mw_discon
    assert set(ours) == set(shipped)
    differ = [k for k in shipped if not (ours[k] == shipped[k] or (
        not isinstance(shipped[k], str) and _values_close(ours[k], shipped[k], rtol=1e-4)))]
    assert differ == []


def test_import_shim_leaves_no_stand_ins():
    rosco_tune.import_toolbox()
    for name in ('wisdem', 'wisdem.inputs', 'pandas', 'openfast_io'):
        module = sys.modules.get(name)
        # a stand-in has no file; a real installed package would
        assert module is None or getattr(module, '__file__', None), name


@pytest.mark.slow
def test_committed_discon_is_a_fresh_tuning(tmp_path):
    """config/rosco/DISCON.IN and its table are what vswt rosco-tune writes now.

    No drift from config/turbine.yaml or config/rosco/tuning.yaml.
    """
    params = load_turbine_parameters(os.path.join(CONFIG, 'turbine.yaml'))
    with open(os.path.join(CONFIG, 'rosco', 'tuning.yaml'), encoding='utf-8') as f:
        tuning = yaml.safe_load(f)
    fresh = rosco_tune.read_discon(rosco_tune.tune_vswt(params, tuning, str(tmp_path)))
    committed = rosco_tune.read_discon(os.path.join(CONFIG, 'rosco', 'DISCON.IN'))
    assert set(fresh) == set(committed)
    for key, value in committed.items():
        if isinstance(value, str):
            assert fresh[key] == value, key
        else:
            assert _values_close(fresh[key], value, rtol=1e-4), key
    with open(tmp_path / rosco_tune.PERFORMANCE_FILE) as f1, \
            open(os.path.join(CONFIG, 'rosco', rosco_tune.PERFORMANCE_FILE)) as f2:
        assert f1.read().split('\n')[3:] == f2.read().split('\n')[3:]


def test_vswt_tuning_uses_the_plant_numbers():
    params = load_turbine_parameters(os.path.join(CONFIG, 'turbine.yaml'))
    d = rosco_tune.read_discon(os.path.join(CONFIG, 'rosco', 'DISCON.IN'))
    ng = params.gear_ratio
    assert d['WE_Jtot'] == pytest.approx(params.rotor_inertia
                                         + ng ** 2 * params.generator_inertia, rel=1e-4)
    assert d['WE_GearboxRatio'] == pytest.approx(ng)
    assert d['WE_BladeRadius'] == pytest.approx(params.rotor_radius)
    assert d['PC_RefSpd'] == pytest.approx(params.rated_rotor_speed * ng, rel=1e-4)
    assert d['VS_MaxTq'] == pytest.approx(params.max_generator_torque, rel=1e-4)
    assert d['PC_MaxPit'] == pytest.approx(math.radians(params.max_pitch_deg), rel=1e-4)
    assert d['PC_MinPit'] == pytest.approx(math.radians(params.min_pitch_deg), abs=1e-6)
    assert d['VS_MinOMSpd'] == pytest.approx(params.min_generator_speed, rel=1e-4)
    assert d['VS_TSRopt'] == pytest.approx(params.optimal_tip_speed_ratio)
    # VS_Rgn2K = pi rho R^5 Cp_max / (2 lambda_opt^3 N_g^3) on the eq. (3) table
    _, tsr, cp, _, _ = rosco_tune.performance_grid(params)
    cp_max = float(np.max(cp))
    tsr_opt = tsr[np.argmax(np.max(cp, axis=1))]
    k = math.pi * params.air_density * params.rotor_radius ** 5 * cp_max / (
        2 * tsr_opt ** 3 * ng ** 3)
    assert d['VS_Rgn2K'] == pytest.approx(k, rel=1e-3)
    # rated wind: eq. (3) at rated speed and minimum pitch gives the rated power
    from vswt_plant.aero import aerodynamic_power
    v_rated = rosco_tune.rated_wind_speed(params)
    assert 10.5 < v_rated < 11.0
    assert aerodynamic_power(params.rated_rotor_speed, v_rated, params.min_pitch_deg,
                             params.rotor_radius, params.air_density) == pytest.approx(
        params.nominal_power, rel=1e-8)


# ----------------------------------------------------------------------------- DISCON
@pytest.fixture()
def debug_discon(tmp_path):
    """Return a copy of config/rosco/DISCON.IN with LoggingLevel 2 (ROSCO's LocalVars in .dbg2)."""
    src = os.path.join(CONFIG, 'rosco')
    shutil.copy(os.path.join(src, rosco_tune.PERFORMANCE_FILE), tmp_path)
    with open(os.path.join(src, 'DISCON.IN'), encoding='utf-8') as f:
        lines = f.readlines()
    lines = [('2' + line[1:]) if '! LoggingLevel' in line else line for line in lines]
    path = tmp_path / 'DISCON.IN'
    path.write_text(''.join(lines))
    return str(path)


def _read_dbg2(path):
    with open(path, encoding='utf-8') as f:
        lines = f.read().splitlines()
    names = lines[1].split()
    rows = [ln.split() for ln in lines[2:] if ln.strip()]
    return names, np.array(rows, dtype=float)


def test_avrswap_mapping_round_trips(debug_discon, tmp_path):
    """What we write into avrSWAP is what ROSCO reads (its LocalVars debug output)."""
    root = str(tmp_path / 'run')
    rosco = RoscoController(debug_discon, 0.02, debug_root=root)
    sent = [Measurements(rotor_speed=1.1 + 0.01 * k, generator_speed=106.7 + k,
                         generator_torque=30000.0 + 100 * k, pitch_rad=0.05,
                         wind_speed=9.5 + 0.1 * k, electrical_power=3.2e6,
                         mechanical_power=3.3e6 + 1e4 * k)
            for k in range(4)]
    try:
        for k, m in enumerate(sent):
            pitch, torque = rosco.step(0.02 * k, m)
            assert math.isfinite(pitch) and math.isfinite(torque)
        rosco.finish(0.08, sent[-1])
    finally:
        rosco.close()
    names, data = _read_dbg2(root + '.RO.dbg2')
    col = {}
    for i, n in enumerate(names):
        col.setdefault(n, i)
    assert data.shape[0] == len(sent)
    for k, m in enumerate(sent):
        row = data[k]
        assert row[col['iStatus']] == (0 if k == 0 else 1)
        assert row[col['DT']] == pytest.approx(0.02, rel=1e-6)
        assert row[names.index('Time', 1)] == pytest.approx(0.02 * k, abs=1e-6)
        assert row[col['RotSpeed']] == pytest.approx(m.rotor_speed, rel=1e-6)
        assert row[col['GenSpeed']] == pytest.approx(m.generator_speed, rel=1e-6)
        assert row[col['HorWindV']] == pytest.approx(m.wind_speed, rel=1e-6)
        assert row[col['GenTqMeas']] == pytest.approx(m.generator_torque, rel=1e-6)
        assert row[col['VS_MechGenPwr']] == pytest.approx(m.mechanical_power, rel=1e-6)
        assert row[col['NumBl']] == 3
    # first call: the pitch we sent; afterwards ROSCO feeds back its own command
    assert data[0, col['BlPitch']] == pytest.approx(0.05, rel=1e-6)


def test_library_copies_are_independent():
    """Two controllers in one process keep separate states (private library copies)."""
    discon = os.path.join(CONFIG, 'rosco', 'DISCON.IN')

    def run(rosco, speeds):
        out = []
        for k, w in enumerate(speeds):
            out.append(rosco.step(0.01 * k, Measurements(
                rotor_speed=w, generator_speed=97.0 * w, generator_torque=40000.0,
                wind_speed=14.0)))
        return out

    fast, slow = [1.30] * 200, [1.20] * 200
    alone = RoscoController(discon, 0.01)
    try:
        ref_fast = run(alone, fast)
    finally:
        alone.close()
    a, b = RoscoController(discon, 0.01), RoscoController(discon, 0.01)
    try:
        got_fast, got_slow = [], []
        for k in range(200):   # interleaved calls
            got_fast += run_one(a, k, fast[k])
            got_slow += run_one(b, k, slow[k])
    finally:
        a.close()
        b.close()
    assert got_fast == ref_fast
    assert got_slow != got_fast


def run_one(rosco, k, w):
    return [rosco.step(0.01 * k, Measurements(rotor_speed=w, generator_speed=97.0 * w,
                                              generator_torque=40000.0, wind_speed=14.0))]


def test_missing_discon_file_is_one_clear_error(tmp_path):
    with pytest.raises(DisconError, match='not found; run vswt rosco-tune'):
        RoscoController(str(tmp_path / 'nope.IN'), 0.01)


def test_rosco_error_is_raised_and_sticks(tmp_path):
    """A DISCON.IN ROSCO rejects gives aviFAIL < 0 as DisconError; the copy stays failed."""
    bad = tmp_path / 'DISCON.IN'
    bad.write_text('! not a ROSCO input file\n')
    rosco = RoscoController(str(bad), 0.01)
    try:
        with pytest.raises(DisconError, match='aviFAIL'):
            rosco.step(0.0, Measurements(rotor_speed=1.0, generator_speed=97.0))
        with pytest.raises(DisconError, match='failed earlier'):
            rosco.step(0.01, Measurements(rotor_speed=1.0, generator_speed=97.0))
    finally:
        rosco.close()


# ----------------------------------------------------------------------------- closed loop
def _closed_loop(wind, horizon, period=0.01):
    from vswt_plant.integrate import PlantSimulator
    from vswt_plant.model import TurbineModel
    params = load_turbine_parameters(os.path.join(CONFIG, 'turbine.yaml'))
    sim = PlantSimulator(TurbineModel(params), [1.26, 0, 0, 0, 0, 0, 0, 0], substeps=4)
    rosco = RoscoController(os.path.join(CONFIG, 'rosco', 'DISCON.IN'), period)
    u = np.zeros(2)
    rows = []
    try:
        for k in range(int(round(horizon / period))):
            t = k * period
            x = sim.state
            w_g = params.gear_ratio * x[0]
            pitch, torque = rosco.step(t, Measurements(
                rotor_speed=x[0], generator_speed=w_g, generator_torque=u[1],
                pitch_rad=math.radians(u[0]), wind_speed=wind(t),
                electrical_power=u[1] * w_g))
            u = np.array([min(max(math.degrees(pitch), params.min_pitch_deg),
                              params.max_pitch_deg),
                          min(torque, params.max_generator_torque)])
            rows.append((t, x[0], u[0], u[1]))
            sim.advance(u, wind(t), period)
    finally:
        rosco.close()
    return params, np.array(rows)


@pytest.mark.slow
def test_tuned_pitch_loop_settles_after_a_wind_step():
    """Above rated at constant wind the tuned loop settles: no limit cycle.

    The reason omega_pc is 0.2 rad/s, not ROSCO's NREL-5MW 0.6, with the slow actuator of eq. 17.
    """
    params, a = _closed_loop(lambda t: 14.0 if t < 50.0 else 16.0, 100.0)
    late = a[:, 0] > 75.0
    err = a[late, 1] - params.rated_rotor_speed
    assert np.sqrt(np.mean(err ** 2)) < 0.005
    assert np.ptp(a[late, 2]) < 0.5                       # pitch command [deg]
    assert abs(np.mean(a[late, 3]) - params.nominal_power / (
        params.rated_rotor_speed * params.gear_ratio)) < 50.0   # rated torque held


@pytest.mark.slow
def test_below_rated_torque_tracks_the_operating_tip_speed_ratio():
    params, a = _closed_loop(lambda t: 7.0, 150.0)
    late = a[:, 0] > 120.0
    tsr = a[late, 1] * params.rotor_radius / 7.0
    assert np.all(np.abs(tsr - params.optimal_tip_speed_ratio) < 0.15)
    assert np.all(a[late, 2] < 0.5)                       # pitch at fine pitch

"""A full-range law through the ROS graph: ``vswt run --controller qsmc_full`` for 5 s.

The wind steps from 9 to 14 m/s at 1 s, so the law switches from its Region II QSMC to
its Region III QSMC (filtered wind above 11.25 m/s at about 4 s) inside the run.
"""

import json

import numpy as np
from helpers import ROOT, assert_one_line_error, run_cli

from vswt_common import topics


def _wind(tmp_path):
    csv = tmp_path / 'wind.csv'
    csv.write_text('time,wind_speed\n0.0,9.0\n1.0,9.0\n1.01,14.0\n600.0,14.0\n')
    own = tmp_path / 'wind.yaml'
    own.write_text(f'wind:\n  ros__parameters:\n    csv:\n      file: {csv}\n')
    return own


def test_qsmc_full_runs_through_the_graph_and_switches(tmp_path):
    from vswt_analysis.series import read_series
    proc = run_cli(['run', '--scenario', ROOT / 'config' / 'scenarios' / 'through_rated.yaml',
                    '--controller', 'qsmc_full', '--variant', 'corrected', '--horizon', '5',
                    '--params', _wind(tmp_path), '--out', tmp_path / 'run',
                    '--series', tmp_path / 'run.npz', '--no-progress', '--json'], timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads(proc.stdout)
    assert summary['status'] == 'completed' and summary['steps_completed'] == 500
    assert summary['mode'] == 'distributed'
    s = read_series(tmp_path / 'run.npz')
    torque = s[topics.COMMAND]['generator_torque_ref']
    pitch = s[topics.COMMAND]['pitch_ref_deg']
    assert len(torque) == 500
    # Region II at first (theta_ref = 0), Region III at the end (the rated torque held)
    assert np.all(pitch[:300] == 0.0) and np.max(pitch[-50:]) > 0.0
    from vswt_common.turbine import load_turbine_parameters
    from vswt_controller.region_switch import rated_wind_speed
    up = rated_wind_speed(load_turbine_parameters()) + 0.5
    log = (tmp_path / 'run' / 'logs' / 'qsmc_full.log').read_text()
    assert f'Region III above {up:g} m/s' in log


def test_a_bad_switch_setting_is_one_line_before_anything_starts(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('qsmc_full:\n  ros__parameters:\n    switch:\n      time_constant: -1.0\n')
    proc = run_cli(['run', '--scenario', ROOT / 'config' / 'scenarios' / 'through_rated.yaml',
                    '--controller', 'qsmc_full', '--params', bad, '--out', tmp_path / 'run',
                    '--no-progress'])
    assert_one_line_error(proc, 'switch.time_constant')

"""The wind-measurement nodes in a running graph: how well /wind knows /truth/wind.

A short turbulent run (IEC NTM class B, 14 m/s, the turbulent scenario's seed, 30 s) under
SMC through the composed graph (every node, one process; the distributed graph's messages,
bit for bit: test_engine_equality), which reads the control side's /wind, once with
``wind_measurement: estimator`` and once with ``anemometer``. From the bag, the error
/wind - /truth/wind after the start-up transient (t > 10 s) is split into its mean (bias) and
its RMS about that mean; both are
judged against the same figures of the in-process study of docs/wind_measurement.md
(tools/wind_measurement_study.py's loop, run here on the same wind and horizon by
:func:`wind_checks.in_process_measurements`), never against copied numbers:

- the bias within :data:`BIAS_SLACK` of the study's bias, plus :data:`BIAS_FLOOR`;
- the RMS about the bias at most :data:`RMS_ALLOWANCE` times the study's.

The allowances are there because the study's loop runs the PI law of eq. (85), not SMC:
the rotor's speed and pitch, hence the wake deficit behind it and what the estimator
sees, differ. A constant /wind at the true wind's mean must fail the same bounds (the
anemometer's bias, the estimator's RMS), so the bounds tell a measurement from none.
"""

import json

import numpy as np
import pytest
from helpers import ROOT, run_cli
from wind_checks import (
    assert_seeded_turbulence,
    assert_wind_is_the_anemometers,
    in_process_measurements,
    recorded_wind,
)

HORIZON_S = 30.0
TRANSIENT_S = 10.0
MEAN_SPEED = 14.0

#: The turbulent scenario's seed (config/scenarios/turbulent.yaml).
SEED = 1

#: The study's bias may move by this share of itself under another law ...
BIAS_SLACK = 0.5
#: ... and by this much more [m/s] (the estimator's bias is a few cm/s either way).
BIAS_FLOOR = 0.1
#: The RMS about the bias may be this many times the study's under another law.
RMS_ALLOWANCE = 1.5


@pytest.fixture(scope='module')
def study():
    """Return the in-process study's measurements on the same wind, t > 10 s."""
    s = in_process_measurements(MEAN_SPEED, SEED, HORIZON_S)
    late = s['time'] > TRANSIENT_S
    return {k: v[late] for k, v in s.items()}


def _bias_and_spread(measured, truth):
    error = np.asarray(measured) - np.asarray(truth)
    bias = float(np.mean(error))
    return bias, float(np.sqrt(np.mean((error - bias) ** 2)))


def _within(bias, spread, ref_bias, ref_spread):
    """Return the reasons ``(bias, spread)`` fails the bounds of ``(ref_bias, ref_spread)``."""
    reasons = []
    if abs(bias - ref_bias) > BIAS_SLACK * abs(ref_bias) + BIAS_FLOOR:
        reasons.append(f'bias {bias:+.3f} m/s, the study {ref_bias:+.3f} m/s')
    if spread > RMS_ALLOWANCE * ref_spread:
        reasons.append(f'RMS about the bias {spread:.3f} m/s > {RMS_ALLOWANCE:g} x the '
                       f"study's {ref_spread:.3f} m/s")
    return reasons


@pytest.mark.parametrize('mode', ['estimator', 'anemometer'])
def test_the_measured_wind_is_as_good_as_the_study_says_and_a_constant_is_not(
        tmp_path, study, mode):
    out = tmp_path / mode
    # the study's plant feels the hub point's wind (its loop predates the rotor-effective
    # wind); the graph's plant is given the same, so both see one wind
    hub = tmp_path / 'hub_point.yaml'
    hub.write_text('wind:\n  ros__parameters:\n    plant_wind: hub_point\n')
    proc = run_cli(['run', '--scenario', ROOT / 'config' / 'scenarios' / 'turbulent.yaml',
                    '--controller', 'smc', '--params',
                    ROOT / 'config' / 'variants' / 'corrected' / 'smc_region3.yaml',
                    '--params', hub,
                    '--horizon', HORIZON_S, '--wind-measurement', mode, '--out', out,
                    '--composed', '--no-progress'], timeout=400)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['wind_measurement'] == mode and summary['controller'] == 'smc'
    truth = assert_seeded_turbulence(out / 'bag', MEAN_SPEED, SEED, what=mode)
    stamps, truth_stamps = recorded_wind(out / 'bag', '/wind')[0], recorded_wind(out / 'bag')[0]
    np.testing.assert_array_equal(stamps, truth_stamps)           # one /wind per step
    assert stamps.size == int(round(HORIZON_S / 0.01))
    wind = recorded_wind(out / 'bag', '/wind')[1]
    if mode == 'anemometer':              # the node is the ROS-free sensor on the plant's state
        np.testing.assert_array_equal(assert_wind_is_the_anemometers(out / 'bag', what=mode),
                                      wind)
    late = stamps * 1e-9 > TRANSIENT_S
    # the same wind as the study's, step for step (its series is the one regenerated)
    np.testing.assert_array_equal(truth[late], study['v'])
    ref_bias, ref_spread = _bias_and_spread(study[mode], study['v'])
    bias, spread = _bias_and_spread(wind[late], truth[late])
    rms_whole = float(np.sqrt(np.mean((wind - truth) ** 2)))
    rms_late = float(np.sqrt(np.mean((wind[late] - truth[late]) ** 2)))
    figures = (f'{mode}: RMS(/wind - /truth/wind) {rms_whole:.3f} m/s whole run, '
               f'{rms_late:.3f} m/s t > {TRANSIENT_S:g} s (bias {bias:+.3f}, about it '
               f'{spread:.3f}); study {ref_bias:+.3f} / {ref_spread:.3f}; time at the torque '
               f"limit {summary['metrics']['time_at_torque_limit_s']:.2f} s, at max pitch "
               f"{summary['metrics']['time_at_max_pitch_s']:.2f} s")
    print(figures)
    assert not _within(bias, spread, ref_bias, ref_spread), (_within(
        bias, spread, ref_bias, ref_spread), figures)
    # a constant /wind at the true wind's mean fails the same bounds
    constant = np.full(int(late.sum()), float(np.mean(truth[late])))
    c_bias, c_spread = _bias_and_spread(constant, truth[late])
    assert _within(c_bias, c_spread, ref_bias, ref_spread), \
        (f'a constant {constant[0]:.3f} m/s passes the bounds of the {mode} '
         f'(bias {c_bias:+.3f}, spread {c_spread:.3f}): they cannot tell a measurement')

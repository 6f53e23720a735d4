"""Full-range laws (swtc_pi, qft_full, smc_full, qsmc_full): switch, hand-over, closed loop.

The closed-loop cases run the laws' ROS-free steps with the plant, the observers and the
wind in the core engine's loop (``vswt_bringup.engine_check.record_core``), on the
corrected variant of the sub-laws (composed by ``vswt_bringup.compare.variant_files``).
"""

import math

import numpy as np
import pytest
import yaml

from vswt_common import topics
from vswt_common.turbine import load_turbine_parameters
from vswt_controller.full_range import FULL_RANGE_LAWS, SUB_LAWS, variant_parameters
from vswt_controller.region_switch import (
    CommandTransfer,
    RegionSwitch,
    RegionSwitchParameters,
    rated_wind_speed,
)

TURBINE = load_turbine_parameters()
PERIOD = 0.01


def test_the_switch_filters_the_wind_and_has_hysteresis():
    settings = RegionSwitchParameters()
    s = RegionSwitch(settings, TURBINE, PERIOD)
    rated = rated_wind_speed(TURBINE)
    assert s.rated_wind == rated and 10.0 < rated < 11.5
    assert s.update(9.0) == 2                        # the first sample: below rated
    # a step to 14 m/s: the filter reaches rated + h after tau ln((14 - 9) / (14 - up))
    expected = settings.time_constant * math.log(5.0 / (14.0 - s.up))
    steps = 1
    while s.update(14.0) == 2:
        steps += 1
    assert abs(steps * PERIOD - expected) <= PERIOD
    # inside the band the region holds, both ways
    for _ in range(5000):
        assert s.update(rated) == 3
    s2 = RegionSwitch(settings, TURBINE, PERIOD)
    assert s2.update(rated) == 3                     # v_0 >= v_rated starts above
    for _ in range(5000):
        s2.update(s.down + 0.01)
    assert s2.region == 3
    for _ in range(5000):
        s2.update(s.down - 0.5)
    assert s2.region == 2


def test_a_bad_switch_setting_is_one_line():
    with pytest.raises(ValueError, match='switch.time_constant'):
        RegionSwitchParameters(time_constant=0.0)
    with pytest.raises(ValueError, match='below the rated wind'):
        RegionSwitch(RegionSwitchParameters(hysteresis=20.0), TURBINE, PERIOD)


def test_the_transfer_starts_at_the_last_command_and_fades_out():
    t = CommandTransfer(PERIOD, 2.0)
    t.start((5.0, 30000.0), (0.0, 40000.0))
    first = t.apply(0.0, 40000.0)
    assert first == (5.0, 30000.0)
    out = [t.apply(0.0, 40000.0) for _ in range(t.steps)]
    steps = np.diff(np.array([first] + out), axis=0)
    assert np.allclose(steps, [-5.0 / t.steps, 10000.0 / t.steps])
    assert out[-1] == (0.0, 40000.0) and t.apply(1.0, 2.0) == (1.0, 2.0)


def test_variant_parameters_come_from_the_sub_laws_files():
    p = variant_parameters('smc_full', 'corrected')
    assert p['region2']['reaching_gain'] == 5.0                  # smc.yaml
    assert p['region3']['switching_gain'] == 0.01                # smc_region3.yaml on top
    assert p['region3']['wind_rate_terms'] is True               # smc.yaml under region3
    p = variant_parameters('swtc_pi', 'corrected')
    assert p['pi']['error'] == 'reference_minus_measured' and p['swtc']['torque_side'] == \
        'generator'
    assert variant_parameters('qft_full', 'literal')['error'] == 'measured_minus_reference'
    assert set(SUB_LAWS) == set(FULL_RANGE_LAWS)


def _run(tmp_path, law, wind, horizon, single=None):
    """Run ``law`` (or the single-region ``single = (law, region)``) on a CSV wind."""
    from vswt_bringup.compare import variant_files
    from vswt_bringup.engine_check import record_core
    from vswt_common.config import find_config
    from vswt_common.simtime import period_to_ns
    csv = tmp_path / f'{law}-wind.csv'
    csv.write_text('time,wind_speed\n' + ''.join(f'{t},{v}\n' for t, v in wind))
    region = single[1] if single else 2
    controller = single[0] if single else law
    own = tmp_path / f'{law}-{controller}.yaml'
    own.write_text(yaml.safe_dump({
        '/**': {'ros__parameters': {'region': region}},
        'clock': {'ros__parameters': {'horizon': float(horizon)}},
        'wind': {'ros__parameters': {'csv': {'file': str(csv)}}}}))
    extra = variant_files('corrected', [controller], region) + [str(own)]
    code, message, rec, ns = record_core(find_config('scenarios/through_rated.yaml'),
                                         controller, extra, 'true')
    assert ns == period_to_ns(PERIOD)
    return code, message, rec.series(period_ns=ns)


@pytest.mark.parametrize('law', FULL_RANGE_LAWS)
@pytest.mark.parametrize('region', (2, 3))
def test_a_law_that_stays_in_one_region_is_that_regions_law(tmp_path, law, region):
    """Bit for bit: the switch and the idle law leave the active law alone."""
    v = 8.0 if region == 2 else 16.0
    wind = ((0.0, v), (600.0, v))
    (_, sub, _) = SUB_LAWS[law][0 if region == 2 else 1]
    code, message, full = _run(tmp_path, law, wind, 10.0)
    code1, message1, single = _run(tmp_path, law, wind, 10.0, single=(sub, region))
    assert code == code1 == 0, (message, message1)
    for name in ('pitch_ref_deg', 'generator_torque_ref'):
        assert np.array_equal(full[topics.COMMAND][name], single[topics.COMMAND][name])


#: 9 m/s -> 14 m/s at 10 s -> 9 m/s at 100 s (the through-rated step, 190 s).
STEP = ((0.0, 9.0), (10.0, 9.0), (10.01, 14.0), (100.0, 14.0), (100.01, 9.0),
        (600.0, 9.0))
STEP_HORIZON = 190.0


@pytest.mark.slow
@pytest.mark.parametrize('law', FULL_RANGE_LAWS)
def test_a_wind_step_through_rated_switches_without_a_bump(tmp_path, law):
    code, message, s = _run(tmp_path, law, STEP, STEP_HORIZON)
    assert code == 0, message                    # no stall, no overspeed, no fault
    cmd = s[topics.COMMAND]
    t = cmd.time
    torque = cmd['generator_torque_ref']
    pitch = cmd['pitch_ref_deg']
    w = s[topics.ROTOR_SPEED]['rotor_speed']
    # the region of every step, from the control-side wind by the law's own switch
    switch = RegionSwitch(RegionSwitchParameters(), TURBINE, PERIOD)
    region = np.array([switch.update(v) for v in s[topics.WIND]['wind_speed']])
    k = np.flatnonzero(np.diff(region)) + 1
    assert region[0] == 2 and len(k) == 2 and region[k[0]] == 3 and region[k[1]] == 2
    assert 10.0 < t[k[0]] < 20.0 and 100.0 < t[k[1]] < 115.0
    # The bound (docs/controllers_full_range.md): the switching step sends the last
    # command again; each of the N = transfer_time / T steps after it moves the command
    # by at most the incoming law's own change plus |offset| / N <= 2 T_max / N
    # (1.75 % of the rated torque) and 25 deg / N.
    n = int(round(RegionSwitchParameters().transfer_time / PERIOD))
    for i in k:
        assert abs(torque[i] - torque[i - 1]) <= 2 * TURBINE.max_generator_torque / n
        assert abs(pitch[i] - pitch[i - 1]) <= (TURBINE.max_pitch_deg
                                                - TURBINE.min_pitch_deg) / n
    # Settled: over the last 20 s at 14 m/s near rated, over the last 20 s at 9 m/s near
    # the optimum (5 %), and there as the region's own law alone on the same wind does
    # (mean within 1 % of the rated speed, RMS about the reference at most 1 % more): the
    # transfer leaves nothing behind. (The PI's and QFT's pitch limit-cycles above rated
    # and QFT's steady error below rated are their own.)
    rated = TURBINE.rated_rotor_speed
    w_opt = TURBINE.optimal_tip_speed_ratio * 9.0 / TURBINE.rotor_radius
    windows = {3: ((t > 80.0) & (t <= 100.0), rated), 2: (t > 170.0, w_opt)}
    for (_, sub, r) in SUB_LAWS[law]:
        code1, message1, alone = _run(tmp_path, law, STEP, STEP_HORIZON, single=(sub, r))
        assert code1 == 0, message1
        w1 = alone[topics.ROTOR_SPEED]['rotor_speed']
        window, ref = windows[r]
        assert abs(np.mean(w[window]) - ref) < 0.05 * ref, (r, np.mean(w[window]))
        assert abs(np.mean(w[window]) - np.mean(w1[window])) < 0.01 * rated, r
        rms, rms1 = (np.sqrt(np.mean((x[window] - ref) ** 2)) for x in (w, w1))
        assert rms <= rms1 + 0.01 * rated, (r, rms, rms1)
    assert np.max(w) < 2.5 and np.min(w) > 0.5 * rated
    # both laws' outputs within the actuator limits
    assert np.all(np.abs(torque) <= TURBINE.max_generator_torque)
    assert np.all((pitch >= TURBINE.min_pitch_deg) & (pitch <= TURBINE.max_pitch_deg))

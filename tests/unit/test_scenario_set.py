"""A scenario set's tables by control-side wind and seed by seed (no ROS, no runs)."""

import pytest

from vswt_analysis.cases import Case
from vswt_analysis.scenario_set import seed_table, wind_table

MODES = ['true', 'anemometer', 'estimator']


def _case(speed, law, wind, seed, rms, del_nm=1.0e6, status='completed'):
    case = Case(2, False, 'corrected', law, 0.01, mean_speed=speed, seed=seed,
                wind_measurement=wind, column=f'{law}/{wind}')
    case.status = status
    case.metrics = {'rms_error_capped_reference_after_transient': rms,
                    'rms_error_capped_reference': rms + 0.01,
                    'loads_after_transient': {'mean_power_W': 2.0e6,
                                              'tower_base_del_Nm': del_nm},
                    'time_at_torque_limit_s': 5.0, 'time_at_max_pitch_s': 0.0}
    return case


@pytest.fixture
def cases():
    out = []
    for i, wind in enumerate(MODES):
        out += [_case(8.0, 'smc', wind, 1, 0.3 - 0.1 * i, del_nm=1.0e6),
                _case(8.0, 'smc', wind, 2, 0.2 - 0.05 * i, del_nm=2.0e6)]
        out.append(_case(14.0, 'pi', wind, 1, 0.13))
    out.append(_case(14.0, 'pi', 'estimator', 2, 9.9, status='failed'))
    return out


def test_wind_table_puts_each_wind_side_by_side_over_the_seeds(cases):
    head, body = wind_table(cases, MODES, 10.0)
    assert head[:3] == ['V m/s', 'law', 'runs ok']
    assert head[3:6] == ['RMS e t>10s rad/s: true', 'RMS e t>10s rad/s: anem',
                         'RMS e t>10s rad/s: esti']
    smc = body[0]
    assert smc[:3] == ['8', 'SMC', '2/2/2']
    assert smc[3:6] == ['0.2500', '0.1750', '0.1000']          # mean over seeds 1 and 2
    tower = head.index('tower DEL MN m: true')
    # combined by damage, m = 4: not the mean 1.5 MN m
    assert smc[tower] == f'{((1.0 ** 4 + 2.0 ** 4) / 2) ** 0.25:.3f}'
    pi = body[1]
    assert pi[:3] == ['14', 'PI', '1/1/1']                     # the failed run left out
    assert pi[5] == '0.1300'


def test_a_wind_without_a_completed_run_is_a_dash(cases):
    cases = [c for c in cases if not (c.controller == 'pi' and c.wind_measurement == 'anemometer')]
    head, body = wind_table(cases, MODES, 10.0)
    assert body[1][2] == '1/0/1' and body[1][4] == '-'


def test_seed_table_gives_every_run(cases):
    head, body = seed_table(cases, MODES)
    assert head == ['V m/s', 'law'] + [f'seed {s}: {w}' for s in (1, 2)
                                       for w in ('true', 'anem', 'esti')]
    assert body[0] == ['8', 'SMC', '0.3000', '0.2000', '0.1000', '0.2000', '0.1500', '0.1000']
    assert body[1][2:] == ['0.1300', '0.1300', '0.1300', '-', '-', '-']   # seed 2 failed

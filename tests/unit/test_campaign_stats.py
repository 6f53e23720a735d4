"""Campaign statistics: Weibull bins, AEP, lifetime DELs, seeds combined (hand-checked)."""

import math

import numpy as np
import pytest

from vswt_analysis import campaign_stats as cs


def test_rayleigh_scale_and_cdf_by_hand():
    # k = 2: C = 2 V_ave / sqrt(pi); F(C) = 1 - 1/e
    assert cs.weibull_scale(10.0) == pytest.approx(20.0 / math.sqrt(math.pi), rel=1e-14)
    assert cs.weibull_cdf(cs.weibull_scale(8.5), 8.5) == pytest.approx(1.0 - math.exp(-1.0))
    assert cs.weibull_cdf(0.0, 7.5) == 0.0
    assert cs.weibull_cdf(-3.0, 7.5) == 0.0
    # the distribution's mean is V_ave: integral of 1 - F from 0 to infinity
    v = np.linspace(0.0, 200.0, 400001)
    assert np.trapezoid(1.0 - cs.weibull_cdf(v, 8.5), v) == pytest.approx(8.5, rel=1e-6)


def test_bin_probabilities_sum_to_one_over_all_speeds():
    edges = np.concatenate([[0.0], np.arange(0.5, 60.0, 1.0)])
    p = cs.bin_probabilities(edges, cs.CLASS_MEAN_SPEED_MPS['I'])
    assert np.all(p > 0.0)
    assert p.sum() == pytest.approx(1.0, abs=1e-9)
    # and the coverage of a few bins is F(last edge) - F(first edge)
    e = cs.bin_edges([8.0, 11.0, 14.0, 18.0])
    assert e.tolist() == [6.5, 9.5, 12.5, 16.0, 20.0]
    p = cs.bin_probabilities(e, 10.0)
    c = 20.0 / math.sqrt(math.pi)
    assert p.sum() == pytest.approx(math.exp(-(6.5 / c) ** 2) - math.exp(-(20.0 / c) ** 2))


def test_bin_edges_single_speed_outer_edges_and_errors():
    assert cs.bin_edges([12.0]).tolist() == [11.0, 13.0]
    assert cs.bin_edges([5.0, 15.0], lower=3.0, upper=25.0).tolist() == [3.0, 10.0, 25.0]
    assert cs.bin_edges([0.5, 3.0]).tolist()[0] == 0.0        # never below zero
    for bad in ([], [8.0, 8.0], [9.0, 8.0], [-1.0]):
        with pytest.raises(ValueError):
            cs.bin_edges(bad)
    with pytest.raises(ValueError):
        cs.bin_edges([5.0, 15.0], lower=6.0)


def test_aep_of_a_constant_power_curve():
    e = cs.bin_edges([8.0, 11.0, 14.0])
    p = cs.bin_probabilities(e, 8.5)
    power = 2.0e6
    aep = cs.annual_energy_kwh(p, [power] * 3)
    assert aep == pytest.approx(power / 1000.0 * 8766.0 * p.sum(), rel=1e-14)
    # a bin without data counts as nothing; no data at all is NaN
    assert cs.annual_energy_kwh(p, [power, np.nan, power]) == pytest.approx(
        power / 1000.0 * 8766.0 * (p[0] + p[2]), rel=1e-14)
    assert math.isnan(cs.annual_energy_kwh(p, [np.nan] * 3))
    with pytest.raises(ValueError):
        cs.annual_energy_kwh(p, [power])


def test_combine_dels_is_damage_mean():
    assert cs.combine_dels([2.0, 2.0, 2.0], 4.0) == pytest.approx(2.0)
    # (mean of 1 and 16) ^ (1/4) for DELs 1 and 2 at m = 4
    assert cs.combine_dels([1.0, 2.0], 4.0) == pytest.approx(8.5 ** 0.25)
    assert cs.combine_dels([1.0, np.nan], 4.0) == 1.0
    assert math.isnan(cs.combine_dels([np.nan], 4.0))
    assert cs.combine_dels([0.0, 0.0], 4.0) == 0.0
    big = cs.combine_dels([3e7, 2e7], 10.0)            # no overflow at a steep exponent
    assert 2e7 < big < 3e7


def test_lifetime_del_of_one_bin():
    m = 4.0
    # one bin seen all the time, reference = the lifetime's own 1 Hz cycles: the bin's DEL
    assert cs.lifetime_del([1.0], [5.0e6], m, reference_cycles=None) == pytest.approx(5.0e6)
    # referenced to 1e7 cycles: scaled by (20 years of 1 Hz / 1e7)^(1/m)
    cycles = 20.0 * 8766.0 * 3600.0
    assert cs.lifetime_del([1.0], [5.0e6], m) == pytest.approx(
        5.0e6 * (cycles / 1e7) ** 0.25, rel=1e-12)
    # a bin seen a quarter of the time: damage / 4, DEL * (1/4)^(1/m)
    assert cs.lifetime_del([0.25], [5.0e6], m, reference_cycles=None) == pytest.approx(
        5.0e6 * 0.25 ** 0.25)
    # two bins: damage-weighted; a bin without data is left out
    got = cs.lifetime_del([0.5, 0.5], [1.0, 2.0], m, reference_cycles=None)
    assert got == pytest.approx((0.5 * 1.0 + 0.5 * 16.0) ** 0.25)
    assert cs.lifetime_del([0.5, 0.5], [1.0, np.nan], m, reference_cycles=None) == \
        pytest.approx(0.5 ** 0.25)
    assert math.isnan(cs.lifetime_del([1.0], [np.nan], m))
    with pytest.raises(ValueError):
        cs.lifetime_del([1.0], [1.0], 0.0)


def test_channel_stats_combined_equal_the_stats_of_the_union():
    rng = np.random.default_rng(3)
    parts = [rng.normal(1.2e6, 3e5, n) for n in (600, 600, 250)]
    combined = cs.combine_channel_stats([cs.channel_summary(x) for x in parts])
    union = cs.channel_summary(np.concatenate(parts))
    for key in ('mean', 'std', 'min', 'max'):
        assert combined[key] == pytest.approx(union[key], rel=1e-12), key
    assert combined['samples'] == 1450
    empty = cs.channel_summary([])
    assert empty['samples'] == 0 and math.isnan(empty['mean'])
    assert cs.combine_channel_stats([empty, cs.channel_summary(parts[0])])['mean'] == \
        pytest.approx(np.mean(parts[0]))
    assert math.isnan(cs.combine_channel_stats([empty])['std'])

"""Our DELs and AEP against pCrunch, the field's post-processor, on series of our own runs.

pCrunch (``FatigueParams.compute_del``) and :mod:`vswt_analysis.loads` compute a DEL by
the same formula, ``(sum_i n_i S_i^m / N_eq) ** (1/m)`` with N_eq the elapsed time at
1 Hz, but count the cycles differently:

1. pCrunch classifies the signal into 256 load classes (fatpack's ``find_reversals``,
   ``k=256``) before it finds the reversals; we count the raw samples;
2. it closes the residue (the residue concatenated with itself, counted again: full
   cycles); we count the residue's ranges as half cycles (ASTM E1049-85);
3. it bins the ranges into 100 bins and takes each bin's centre as its range.

Each step is checked here on its own: the formula exactly, the counting exactly on the
same reversals with the same residue rule, and the binning within the bound it implies.
pCrunch's AEP is reproduced exactly by our energy sum with its conventions (probabilities
of the pdf at each case's mean speed, normalised; 8760 h), and the difference to our
convention (the Weibull CDF over the bin edges, 8766 h) is measured.
"""

from pathlib import Path

import fatpack
import numpy as np
import pytest
import rainflow
import yaml
from pCrunch.fatigue import FatigueParams

from vswt_analysis import campaign_stats as cs
from vswt_analysis.loads import (
    cycles_del,
    damage_equivalent_load,
    shaft_torque,
    tower_base_moment,
)
from vswt_common.turbine import load_turbine_parameters

pytestmark = pytest.mark.slow        # two 120 s core-engine runs

ROOT = Path(__file__).resolve().parents[2]
HORIZON_S = 120.0
M = 4.0
PCRUNCH_BINS = 100          # pCrunch's default rainflow_bins
PCRUNCH_CLASSES = 256       # the k of its fatpack.find_rainflow_ranges call


@pytest.fixture(scope='module')
def turbine():
    return load_turbine_parameters(ROOT / 'config' / 'turbine.yaml')


@pytest.fixture(scope='module')
def series(tmp_path_factory, turbine):
    """Tower-base moment and shaft torque of two turbulent core-engine runs (PI, ROSCO)."""
    import os
    os.chdir(ROOT)
    from vswt_bringup.engine_check import record_core
    from vswt_common.config import find_config
    out = {}
    for controller, speed, seed in (('pi', 14.0, 3), ('rosco', 18.0, 5)):
        extra = tmp_path_factory.mktemp(controller) / 'case.yaml'
        extra.write_text(yaml.safe_dump({
            'clock': {'ros__parameters': {'horizon': HORIZON_S}},
            'wind': {'ros__parameters': {'turbulence.mean_speed': speed,
                                         'turbulence.seed': seed}}}))
        files = [str(p) for p in sorted((ROOT / 'config' / 'variants' / 'corrected').glob(
            f'{controller}*.yaml'))]
        code, message, rec, period_ns = record_core(
            find_config('scenarios/turbulent.yaml'), controller, files + [str(extra)], 'true')
        assert code == 0, message
        s = rec.series(None, period_ns)['/truth/plant_state']
        t = np.asarray(s.time)
        keep = t > 10.0
        out[f'{controller} tower'] = (t[keep], tower_base_moment(
            np.asarray(s['tower_displacement'])[keep], turbine))
        out[f'{controller} shaft'] = (t[keep], shaft_torque(
            np.asarray(s['shaft_twist'])[keep], np.asarray(s['rotor_speed'])[keep],
            np.asarray(s['generator_speed'])[keep], turbine))
    return out


def _pcrunch_del(x, elapsed):
    return float(FatigueParams(slope=M).compute_del(x, elapsed, rainflow_bins=PCRUNCH_BINS))


def test_the_del_formula_and_equivalent_cycles_are_pcrunchs(series):
    for name, (t, x) in series.items():
        elapsed = float(t[-1] - t[0])
        fp = FatigueParams(slope=M)
        counts, ranges = fp.get_rainflow_counts(x, PCRUNCH_BINS)
        ours = cycles_del(ranges, counts, M, elapsed)
        assert ours == pytest.approx(_pcrunch_del(x, elapsed), rel=1e-12), name


def test_the_counting_is_fatpacks_on_the_same_reversals_but_the_residue_rule(series):
    """On pCrunch's class reversals our full cycles are fatpack's; the residue is the rest.

    Our half cycles are the ranges between successive reversals of fatpack's residue;
    fatpack closes that residue into full cycles of its own (its second pass). So
    pCrunch's unbinned ranges are our full cycles plus that closed residue, exactly.
    """
    for name, (_t, x) in series.items():
        reversals, _ = fatpack.find_reversals(x, PCRUNCH_CLASSES)
        cycles, residue = fatpack.find_rainflow_cycles(reversals)
        ours = [(rng, count) for rng, _mean, count, _i0, _i1
                in rainflow.extract_cycles(reversals.tolist())]
        full = np.sort([r for r, c in ours if c == 1.0])
        half = np.sort([r for r, c in ours if c == 0.5])
        tol = 1e-9 * np.ptp(x)
        np.testing.assert_allclose(full, np.sort(np.abs(cycles[:, 1] - cycles[:, 0])),
                                   rtol=0, atol=tol, err_msg=name)
        np.testing.assert_allclose(half, np.sort(np.abs(np.diff(residue))), rtol=0, atol=tol,
                                   err_msg=name)
        closed, _ = fatpack.find_rainflow_cycles(fatpack.concatenate_reversals(residue,
                                                                               residue))
        closed_ranges = np.abs(closed[:, 1] - closed[:, 0])
        np.testing.assert_allclose(np.sort(np.concatenate([full, closed_ranges])),
                                   np.sort(fatpack.find_rainflow_ranges(x, k=PCRUNCH_CLASSES)),
                                   rtol=0, atol=tol, err_msg=name)


def test_binning_moves_the_del_within_its_bound_and_the_total_difference_is_reported(series):
    """|DEL_binned - DEL_unbinned| <= half a bin width x (sum n / N_eq)^(1/m) (Minkowski).

    Then the whole difference of ours against pCrunch's default, which the three steps
    make, is printed beside each series (``-s``; docs/loads.md quotes it). It is not
    bounded here: closing the residue weighs as much as the record's few largest swings,
    which a short record may hold in its residue alone.
    """
    for name, (t, x) in series.items():
        elapsed = float(t[-1] - t[0])
        ranges = fatpack.find_rainflow_ranges(x, k=PCRUNCH_CLASSES)
        unbinned = cycles_del(ranges, np.ones_like(ranges), M, elapsed)
        binned = _pcrunch_del(x, elapsed)
        half_bin = 0.5 * np.max(ranges) / PCRUNCH_BINS
        bound = half_bin * (ranges.size / elapsed) ** (1.0 / M)
        assert abs(binned - unbinned) <= bound, name
        ours = damage_equivalent_load(x, M, elapsed)
        print(f'{name}: DEL ours {ours:.6g}, pCrunch {binned:.6g} '
              f'({(binned / ours - 1) * 100:+.2f} %: classes + closed residue '
              f'{(unbinned / ours - 1) * 100:+.2f} %, bins {(binned / unbinned - 1) * 100:+.2f} %)')


def test_aep_is_pcrunchs_with_its_conventions(series):
    """pCrunch's weighted AEP = 8760 h x sum p_i P_i with p_i the normalised pdf."""
    from pCrunch import AeroelasticOutput, Crunch
    speeds = np.arange(4.0, 25.0, 2.0)
    rng = np.random.default_rng(7)
    outputs, mean_power = [], []
    for v in speeds:
        t = np.arange(0.0, 600.0, 0.5)
        p = 5e6 * min(1.0, (v / 11.4) ** 3) * (1 + 0.05 * rng.standard_normal(t.size))
        outputs.append(AeroelasticOutput({'Time': t, 'GenPwr': p / 1e3,
                                          'Wind1VelX': np.full(t.size, v)}))
        mean_power.append(float(np.trapezoid(p, t) / (t[-1] - t[0])))
    crunch = Crunch(outputs)
    crunch.set_probability_wind_distribution(speeds.tolist(), 10.0, weibull_k=2.0)
    theirs_kwh, _ = crunch.compute_aep('GenPwr')
    scale = cs.weibull_scale(10.0, 2.0)
    pdf = (2.0 / scale) * (speeds / scale) * np.exp(-(speeds / scale) ** 2)
    ours_kwh = cs.annual_energy_kwh(pdf / pdf.sum(), mean_power, hours_per_year=8760.0)
    assert ours_kwh == pytest.approx(theirs_kwh, rel=1e-9)
    # Our convention: each bin's mass from the Weibull CDF over its edges, not normalised
    # (the hours outside the outer edges produce nothing), and 8766 h a year. pCrunch's
    # normalised pdf at the bin centres puts the whole year inside the bins.
    edges = cs.bin_edges(speeds.tolist(), None, None)
    masses = cs.bin_probabilities(edges, 10.0, 2.0)
    coverage = float(masses.sum())
    ours_cdf = cs.annual_energy_kwh(masses, mean_power)
    same_year = cs.annual_energy_kwh(masses / coverage, mean_power, hours_per_year=8760.0)
    print(f'AEP: pCrunch {theirs_kwh / 1e3:.1f} MWh, ours {ours_cdf / 1e3:.1f} MWh '
          f'({(ours_cdf / theirs_kwh - 1) * 100:+.2f} %): coverage {coverage:.4f} of the year '
          f'in {edges[0]:g}..{edges[-1]:g} m/s, 8766/8760 h, and CDF masses against the '
          f'sampled pdf {(same_year / theirs_kwh - 1) * 100:+.2f} %')
    assert ours_cdf == pytest.approx(same_year * coverage * 8766.0 / 8760.0, rel=1e-12)
    # masses and the sampled pdf differ by the curvature of the pdf over 2 m/s bins only
    assert abs(same_year / theirs_kwh - 1) < 0.01

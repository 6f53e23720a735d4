"""Campaign statistics: seeds combined per speed bin, Weibull AEP and lifetime DELs.

The post-processing of an IEC 61400-1 DLC 1.2-style campaign (every controller at every
mean wind speed bin, several turbulence seeds per bin), after NREL's pCrunch
(``Crunch.set_probability_turbine_class``, ``compute_aep``, ``compute_total_fatigue``),
with two differences written out below: the bin probabilities are integrals of the
Weibull distribution over the bins (pCrunch samples the density at each case's speed and
rescales the samples to sum to one), and DELs are combined by damage, not averaged.

Wind distribution (IEC 61400-1 ed. 3, 6.3.1): the hub-height 10-minute mean speed of a
wind turbine class follows a Rayleigh distribution, the Weibull distribution with shape
k = 2, whose mean is the class's annual mean speed V_ave = 0.2 V_ref (10, 8.5 and 7.5 m/s
for classes I, II and III)::

    F(V) = 1 - exp(-(V / C)^k),   C = V_ave / Gamma(1 + 1/k)   (C = 2 V_ave / sqrt(pi), k = 2)

Method of bins: the campaign's mean speeds V_b are bin centres; the edges are the
midpoints between neighbours, and the outer edges lie half a neighbour spacing beyond the
first and last speed (or at cut-in and cut-out when given). The probability of bin b is
``p_b = F(hi_b) - F(lo_b)``, and ``coverage = sum_b p_b`` is the share of the year the bins
represent (the rest, e.g. below cut-in, counts as no energy and no damage).

* AEP = sum_b p_b P_b H, with P_b the bin's mean electrical power over its seeds and
  H = 8766 h (365.25 days) per year: a turbine producing P in every bin gives P H coverage.
* Fatigue. A DEL at the Woehler exponent m with N_eq = T f_eq equivalent cycles carries
  the damage sum ``sum n_i S_i^m = DEL^m T f_eq``. Seeds of equal duration T combine into
  the bin's DEL_b = (mean_seeds DEL^m)^(1/m). Over a lifetime of L years, bin b is seen for
  p_b L H 3600 s, so the damage-equivalent load over N_ref reference cycles is::

      DEL_life = (sum_b p_b DEL_b^m L H 3600 f_eq / N_ref)^(1/m)

  With N_ref = L H 3600 f_eq (the lifetime's 1 Hz cycles) and one bin of p = 1 it is the
  bin's DEL; by default N_ref = 1e7 cycles, the usual reference count of an S-N curve.

Per bin the channel statistics over the seeds (every seed of one bin has the same
duration, so every sample weighs the same): the mean of the seeds' means, the pooled
standard deviation ``sqrt(mean(std^2 + (mean_seed - mean)^2))``, the largest maximum and the
smallest minimum.

Nothing here imports ROS; the inputs are plain numbers.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ['CLASS_MEAN_SPEED_MPS', 'HOURS_PER_YEAR', 'REFERENCE_CYCLES', 'LIFETIME_YEARS',
           'weibull_scale', 'weibull_cdf', 'bin_edges', 'bin_probabilities',
           'annual_energy_kwh', 'combine_dels', 'lifetime_del', 'channel_summary',
           'combine_channel_stats']

#: IEC 61400-1 annual mean wind speed V_ave = 0.2 V_ref of wind turbine classes I, II, III.
CLASS_MEAN_SPEED_MPS = {'I': 10.0, 'II': 8.5, 'III': 7.5}
#: Hours in a year of 365.25 days.
HOURS_PER_YEAR = 8766.0
#: Design life [years] of IEC 61400-1.
LIFETIME_YEARS = 20.0
#: Reference number of cycles of a lifetime DEL.
REFERENCE_CYCLES = 1e7


def weibull_scale(mean_speed: float, shape: float = 2.0) -> float:
    """Weibull scale C [m/s] of the distribution with the given mean and shape k.

    ``C = V_ave / Gamma(1 + 1/k)``; for k = 2 (Rayleigh) ``C = 2 V_ave / sqrt(pi)``.

    Raises
    ------
    ValueError
        If the mean or the shape is not a positive finite number.
    """
    v, k = float(mean_speed), float(shape)
    if not (math.isfinite(v) and v > 0.0 and math.isfinite(k) and k > 0.0):
        raise ValueError(f'the Weibull mean ({v!r} m/s) and shape ({k!r}) must be positive')
    return v / math.gamma(1.0 + 1.0 / k)


def weibull_cdf(speed, mean_speed: float, shape: float = 2.0) -> np.ndarray:
    """Probability that the 10-minute mean speed is below ``speed`` [m/s].

    ``F(V) = 1 - exp(-(V / C)^k)`` for V >= 0 (0 below), C from :func:`weibull_scale`.
    """
    c = weibull_scale(mean_speed, shape)
    v = np.maximum(np.asarray(speed, dtype=float), 0.0)
    return 1.0 - np.exp(-((v / c) ** float(shape)))


def bin_edges(speeds: Sequence[float], lower: float | None = None,
              upper: float | None = None) -> np.ndarray:
    """Edges of the speed bins centred on ``speeds`` (method of bins) [m/s].

    Parameters
    ----------
    speeds : sequence of float
        Bin centres, strictly increasing, > 0.
    lower, upper : float, optional
        Outer edges (e.g. cut-in and cut-out). Default: half the spacing to the
        neighbour beyond the first and last centre (1 m/s each side for a single speed).

    Returns
    -------
    ndarray
        ``len(speeds) + 1`` edges, increasing; the inner ones are the midpoints.

    Raises
    ------
    ValueError
        If the speeds are empty or do not increase, or an outer edge lies on the wrong
        side of its centre.
    """
    v = np.asarray(speeds, dtype=float)
    if v.ndim != 1 or v.size == 0 or not np.all(np.isfinite(v)) or np.any(v <= 0.0):
        raise ValueError('the bin speeds must be a non-empty list of positive numbers')
    if np.any(np.diff(v) <= 0.0):
        raise ValueError(f'the bin speeds must increase strictly, got {v.tolist()}')
    mids = (v[1:] + v[:-1]) / 2.0
    first_half = (v[1] - v[0]) / 2.0 if v.size > 1 else 1.0
    last_half = (v[-1] - v[-2]) / 2.0 if v.size > 1 else 1.0
    lo = max(0.0, v[0] - first_half) if lower is None else float(lower)
    hi = v[-1] + last_half if upper is None else float(upper)
    if not lo < v[0] or not hi > v[-1]:
        raise ValueError(f'the outer bin edges ({lo:g}, {hi:g} m/s) must lie outside the '
                         f'speeds {v[0]:g}-{v[-1]:g} m/s')
    return np.concatenate([[lo], mids, [hi]])


def bin_probabilities(edges, mean_speed: float, shape: float = 2.0) -> np.ndarray:
    """Probability of each bin ``[edges[i], edges[i+1])``: ``F(hi) - F(lo)``.

    Their sum is the coverage of the bins (1 for edges from 0 to infinity).
    """
    e = np.asarray(edges, dtype=float)
    if e.ndim != 1 or e.size < 2 or np.any(np.diff(e) <= 0.0):
        raise ValueError('bin edges must be an increasing list of at least two numbers')
    return np.diff(weibull_cdf(e, mean_speed, shape))


def annual_energy_kwh(probabilities, mean_power_w,
                      hours_per_year: float = HOURS_PER_YEAR) -> float:
    """AEP [kWh] = sum_b p_b P_b H / 1000.

    Parameters
    ----------
    probabilities : array_like
        p_b of the bins (:func:`bin_probabilities`).
    mean_power_w : array_like
        P_b, mean electrical power of each bin [W]; NaN marks a bin without data.
    hours_per_year : float
        H (default 8766 h).

    Returns
    -------
    float
        AEP over the bins with data [kWh]; NaN if no bin has data.
    """
    p = np.asarray(probabilities, dtype=float)
    power = np.asarray(mean_power_w, dtype=float)
    if p.shape != power.shape:
        raise ValueError(f'{p.size} bin probabilities for {power.size} powers')
    ok = np.isfinite(power)
    if not ok.any():
        return math.nan
    return float(np.sum(p[ok] * power[ok]) * hours_per_year / 1000.0)


def combine_dels(dels, wohler_exponent: float) -> float:
    """DEL of several series of equal duration: ``(mean DEL_i^m)^(1/m)``.

    The damage sums add; NaNs (series without a figure) are left out; NaN if none is left.
    """
    m = float(wohler_exponent)
    if not (math.isfinite(m) and m > 0.0):
        raise ValueError(f'the Woehler exponent must be a positive number, got {m!r}')
    d = np.asarray(dels, dtype=float)
    d = d[np.isfinite(d)]
    if not d.size:
        return math.nan
    top = float(np.max(d))
    if top == 0.0:
        return 0.0
    return top * float(np.mean((d / top) ** m)) ** (1.0 / m)


def lifetime_del(probabilities, bin_dels, wohler_exponent: float,
                 lifetime_years: float = LIFETIME_YEARS,
                 reference_cycles: float | None = REFERENCE_CYCLES,
                 equivalent_frequency_hz: float = 1.0,
                 hours_per_year: float = HOURS_PER_YEAR) -> float:
    """Lifetime damage-equivalent load over the wind distribution.

    ``DEL_life = (sum_b p_b DEL_b^m L H 3600 f_eq / N_ref)^(1/m)``.

    Parameters
    ----------
    probabilities : array_like
        p_b of the bins.
    bin_dels : array_like
        DEL_b of each bin at ``equivalent_frequency_hz`` cycles per second (the seeds
        combined by :func:`combine_dels`); NaN marks a bin without data (left out).
    wohler_exponent : float
        m.
    lifetime_years : float
        L (default 20).
    reference_cycles : float or None
        N_ref (default 1e7); None: the lifetime's own cycles L H 3600 f_eq.
    equivalent_frequency_hz : float
        f_eq of the bin DELs (default 1 Hz, as :func:`vswt_analysis.loads.load_metrics`).
    hours_per_year : float
        H (default 8766 h).

    Returns
    -------
    float
        DEL_life [unit of the DELs]; NaN if no bin has data.
    """
    p = np.asarray(probabilities, dtype=float)
    d = np.asarray(bin_dels, dtype=float)
    if p.shape != d.shape:
        raise ValueError(f'{p.size} bin probabilities for {d.size} DELs')
    m = float(wohler_exponent)
    if not (math.isfinite(m) and m > 0.0):
        raise ValueError(f'the Woehler exponent must be a positive number, got {m!r}')
    ok = np.isfinite(d)
    if not ok.any():
        return math.nan
    seconds = float(lifetime_years) * hours_per_year * 3600.0
    life_cycles = seconds * float(equivalent_frequency_hz)
    n_ref = life_cycles if reference_cycles is None else float(reference_cycles)
    top = float(np.max(d[ok]))
    if top == 0.0:
        return 0.0
    damage = float(np.sum(p[ok] * (d[ok] / top) ** m))
    return top * (damage * life_cycles / n_ref) ** (1.0 / m)


def channel_summary(values) -> dict[str, float]:
    """``mean``, ``std`` (population), ``min``, ``max`` and ``samples`` of one channel.

    NaN statistics (and 0 samples) for an empty series.
    """
    x = np.asarray(values, dtype=float)
    if not x.size:
        return {'mean': math.nan, 'std': math.nan, 'min': math.nan, 'max': math.nan,
                'samples': 0}
    return {'mean': float(np.mean(x)), 'std': float(np.std(x)), 'min': float(np.min(x)),
            'max': float(np.max(x)), 'samples': int(x.size)}


def combine_channel_stats(stats: Sequence[Mapping[str, float]]) -> dict[str, float]:
    """Statistics of the union of several series from theirs (:func:`channel_summary`).

    Weighted by sample count: the pooled mean, the pooled population standard deviation
    ``sqrt(sum w (std^2 + (mean - mean_pooled)^2))``, the largest maximum, the smallest
    minimum. Entries without samples are left out; NaNs if none is left.
    """
    good = [s for s in stats if s.get('samples', 0) and math.isfinite(s['mean'])]
    if not good:
        return channel_summary([])
    w = np.array([s['samples'] for s in good], dtype=float)
    w = w / w.sum()
    means = np.array([s['mean'] for s in good], dtype=float)
    stds = np.array([s['std'] for s in good], dtype=float)
    mean = float(np.sum(w * means))
    var = float(np.sum(w * (stds ** 2 + (means - mean) ** 2)))
    return {'mean': mean, 'std': math.sqrt(var),
            'min': float(min(s['min'] for s in good)),
            'max': float(max(s['max'] for s in good)),
            'samples': int(sum(s['samples'] for s in good))}

"""Structural loads and actuator effort of a run, from its recorded time series.

The figures turbine engineers judge a controller by, beside its tracking error:

* fatigue: the damage-equivalent load (DEL) of the tower-base fore-aft bending moment
  and of the low-speed shaft torque, from rainflow counting (ASTM E1049-85, the
  ``rainflow`` package) and the Palmgren-Miner sum;
* extremes: the largest |moment| and |torque| of the run;
* actuator effort: pitch travel and the RMS rate of the generator torque;
* production: energy and mean electrical power;
* time spent at the actuator limits.

Load models (the plant of :mod:`vswt_plant.model` has one tower mode and a two-mass
drive train, so the loads are reconstructed from its states):

* tower-base fore-aft bending moment ``M_tb = K_t xi H`` [N m]: the quasi-static moment
  of the tower spring force K_t xi applied at hub height H. In steady state it equals the
  thrust moment F_t H. A one-mode lumped tower has no mode shape, no distributed inertia
  and no nacelle weight offset, so neither the inertial share of the real base moment nor
  higher tower modes are in it; it is a consistent measure for comparing controllers on
  this plant, not a design load.
* low-speed shaft torque ``T_s = K_s delta + D_s (omega_r - omega_g / N_g)`` [N m]:
  exactly the torque the plant's drive train transmits (eqs 7-12: J_r d(omega_r)/dt =
  T_r - T_s and J_g d(omega_g)/dt = T_s / N_g - T_g, with d(delta)/dt = omega_r -
  omega_g / N_g).

Damage-equivalent load, with rainflow ranges S_i and counts n_i (1 per full cycle, 0.5
per half cycle of the residue), Woehler (S-N) exponent m and N_eq equivalent cycles::

    DEL = (sum_i n_i S_i^m / N_eq) ** (1 / m)

By default N_eq is the number of 1 Hz cycles in the series, N_eq = duration [s] x 1 Hz,
so DELs of runs of different lengths compare. m = 4 for both loads: a welded steel tower
and a forged steel low-speed shaft, the value wind turbine load studies commonly take for
steel members (m = 10 is the usual value for glass-fibre composite blades; gear teeth and
bearings are judged on contact stresses with exponents of their own, not on the lumped
shaft torque). Both m and N_eq are parameters; docs/loads.md gives the reasons.

Conventions for every function here:

* the time series are sampled on the control grid; the step ``dt`` is the median
  difference of the stamps, and integrals are rectangle sums ``sum(x) dt`` over the
  samples (each sample stands for one step, as the run's horizon ``N dt`` does);
* an empty input, or one too short for the figure (fewer than two samples for a rate, a
  DEL or anything needing ``dt``), gives NaN, as a bag without the topic does: the report
  shows it as n/a and writes null. Inputs of different lengths, non-increasing stamps or
  a non-positive m or N_eq raise :class:`ValueError`; a non-finite sample makes the
  figure that uses it NaN.

Nothing here imports rclpy; :func:`load_metrics` takes the dict of series of
:func:`vswt_analysis.series.load_run` (anything with ``.time`` [s] and ``[field]``);
:func:`sample_period` and :func:`time_at_limits` are :mod:`vswt_analysis.metrics`'s.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import rainflow

from vswt_common import topics

from .metrics import (
    check_same_length,
    sample_period,
    time_at_limits,
)

#: P_e above this multiple of the nominal power counts as time above rated power (a
#: constraint of the tuner, docs/tuning.md): the generator and converter's usual
#: short-term overload margin.
OVERPOWER_FACTOR = 1.1

__all__ = ['OVERPOWER_FACTOR', 'TOWER_WOHLER_EXPONENT', 'SHAFT_WOHLER_EXPONENT',
           'EQUIVALENT_FREQUENCY_HZ',
           'LOAD_COLUMNS', 'tower_base_moment', 'shaft_torque', 'rainflow_cycles',
           'damage_equivalent_load', 'cycles_del', 'sample_period', 'pitch_travel', 'rate_rms',
           'energy', 'time_at_limits', 'load_metrics']

#: Woehler exponent of the tower-base moment (welded steel).
TOWER_WOHLER_EXPONENT = 4.0
#: Woehler exponent of the low-speed shaft torque (forged steel shaft).
SHAFT_WOHLER_EXPONENT = 4.0
#: Frequency of the equivalent cycles: N_eq = duration x this [Hz].
EQUIVALENT_FREQUENCY_HZ = 1.0
JOULES_PER_KWH = 3.6e6

#: The key figures for a comparison table, in order: (key of :func:`load_metrics`,
#: column header, digits after the decimal point).
LOAD_COLUMNS: tuple[tuple[str, str, int], ...] = (
    ('tower_base_del_Nm', 'tower DEL N m', 0),
    ('shaft_del_Nm', 'shaft DEL N m', 0),
    ('pitch_travel_deg', 'pitch travel deg', 2),
    ('torque_rate_rms_Nm_per_s', 'RMS dTg/dt N m/s', 1),
    ('energy_kWh', 'energy kWh', 3),
    ('mean_power_W', 'mean P_e W', 0),
)


# ------------------------------------------------------------------------------- models
def tower_base_moment(tower_displacement, turbine) -> np.ndarray:
    """Tower-base fore-aft bending moment ``M_tb = K_t xi H``.

    Parameters
    ----------
    tower_displacement : array_like
        Tower-top fore-aft displacement xi, state x4 [m].
    turbine : TurbineParameters
        Supplies ``tower_stiffness`` K_t [N/m] and ``hub_height`` H [m].

    Returns
    -------
    ndarray
        M_tb [N m], the moment of the tower spring force at hub height (see the module
        notes for what a one-mode tower leaves out).

    """
    xi = np.asarray(tower_displacement, dtype=float)
    return turbine.tower_stiffness * xi * turbine.hub_height


def shaft_torque(shaft_twist, rotor_speed, generator_speed, turbine) -> np.ndarray:
    """Low-speed shaft torque ``T_s = K_s delta + D_s (omega_r - omega_g / N_g)``.

    Parameters
    ----------
    shaft_twist : array_like
        delta, state x3 [rad] (d(delta)/dt = omega_r - omega_g / N_g).
    rotor_speed, generator_speed : array_like
        omega_r and omega_g, states x1 and x2 [rad/s].
    turbine : TurbineParameters
        Supplies ``shaft_stiffness`` K_s, ``shaft_damping`` D_s and ``gear_ratio`` N_g.

    Returns
    -------
    ndarray
        T_s [N m], the torque the plant's shaft transmits from rotor to gearbox.

    """
    delta = np.asarray(shaft_twist, dtype=float)
    wr = np.asarray(rotor_speed, dtype=float)
    wg = np.asarray(generator_speed, dtype=float)
    check_same_length(delta, wr, wg)
    return (turbine.shaft_stiffness * delta
            + turbine.shaft_damping * (wr - wg / turbine.gear_ratio))


# ------------------------------------------------------------------------------ fatigue
def rainflow_cycles(signal) -> tuple[np.ndarray, np.ndarray]:
    """Rainflow ranges and counts of a load signal (ASTM E1049-85, ``rainflow``).

    Parameters
    ----------
    signal : array_like, 1-D
        Load samples; only the reversals matter.

    Returns
    -------
    ranges : ndarray
        Range S_i of each counted cycle [unit of the signal].
    counts : ndarray
        n_i: 1.0 for a full cycle, 0.5 for a half cycle of the residue.

    Raises
    ------
    ValueError
        If `signal` is not 1-D or holds a non-finite sample.

    """
    x = np.asarray(signal, dtype=float)
    if x.ndim != 1:
        raise ValueError(f'a load signal must be 1-D, got shape {x.shape}')
    if not np.all(np.isfinite(x)):
        raise ValueError('a load signal with non-finite samples cannot be rainflow-counted')
    if x.size == 2:       # rainflow 3.2.0 drops the last point of a two-sample series
        return np.array([abs(x[1] - x[0])]), np.array([0.5])
    cycles = [(rng, count) for rng, _mean, count, _i0, _i1
              in rainflow.extract_cycles(x.tolist())]
    if not cycles:
        return np.zeros(0), np.zeros(0)
    arr = np.array(cycles, dtype=float)
    return arr[:, 0], arr[:, 1]


def damage_equivalent_load(signal, wohler_exponent: float, equivalent_cycles: float
                           ) -> float:
    """Damage-equivalent load ``(sum_i n_i S_i^m / N_eq) ** (1/m)``.

    Parameters
    ----------
    signal : array_like, 1-D
        Load samples (e.g. :func:`tower_base_moment`).
    wohler_exponent : float
        m > 0, the inverse slope of the S-N curve (4 for steel).
    equivalent_cycles : float
        N_eq > 0, the number of constant-range cycles that would do the same damage
        (usually duration x 1 Hz).

    Returns
    -------
    float
        DEL [unit of the signal]; 0.0 for a constant signal; NaN for fewer than two
        samples or a non-finite sample.

    Raises
    ------
    ValueError
        If m or N_eq is not a positive finite number.

    """
    m, n_eq = float(wohler_exponent), float(equivalent_cycles)
    if not (math.isfinite(m) and m > 0.0):
        raise ValueError(f'the Woehler exponent must be a positive number, got {m!r}')
    if not (math.isfinite(n_eq) and n_eq > 0.0):
        raise ValueError(f'the number of equivalent cycles must be positive, got {n_eq!r}')
    x = np.asarray(signal, dtype=float)
    if x.size < 2 or not np.all(np.isfinite(x)):
        return math.nan
    ranges, counts = rainflow_cycles(x)
    return cycles_del(ranges, counts, m, n_eq)


def cycles_del(ranges, counts, wohler_exponent: float, equivalent_cycles: float) -> float:
    """Damage-equivalent load of counted cycles: ``(sum_i n_i S_i^m / N_eq) ** (1/m)``.

    The arithmetic of :func:`damage_equivalent_load` once the cycles are counted, so
    cycles counted another way (e.g. pCrunch's binned fatpack counts) give their DEL by
    the same formula.

    Parameters
    ----------
    ranges, counts : array_like
        S_i and n_i of each cycle (or bin).
    wohler_exponent : float
        m > 0.
    equivalent_cycles : float
        N_eq > 0.

    Returns
    -------
    float
        DEL [unit of the ranges]; 0.0 without cycles or with only zero ranges.
    """
    s = np.asarray(ranges, dtype=float)
    n = np.asarray(counts, dtype=float)
    m, n_eq = float(wohler_exponent), float(equivalent_cycles)
    if not s.size:
        return 0.0
    # Scaled by the largest range: S^m of a moment of 1e7 N m with m = 10 overflows.
    top = float(np.max(s))
    if top == 0.0:
        return 0.0
    return top * float(np.sum(n * (s / top) ** m) / n_eq) ** (1.0 / m)


# ------------------------------------------------------------------- actuators, energy


def pitch_travel(time, pitch_rate_deg, period: float | None = None) -> float:
    """Pitch travel ``integral |theta_dot| dt`` [deg], rectangle sum on the grid.

    Parameters
    ----------
    time : array_like
        Stamps [s].
    pitch_rate_deg : array_like
        theta_dot [deg/s], the plant's state x7 (the actual pitch rate, not the
        difference of the commands).
    period : float, optional
        The step dt [s] (default: :func:`sample_period` of `time`).

    Returns
    -------
    float
        ``sum |theta_dot_k| dt`` [deg]; NaN below two samples.

    """
    t = np.asarray(time, dtype=float)
    rate = np.asarray(pitch_rate_deg, dtype=float)
    check_same_length(t, rate)
    dt = sample_period(t) if period is None else float(period)
    return float(np.sum(np.abs(rate)) * dt) if math.isfinite(dt) else math.nan


def rate_rms(time, signal) -> float:
    """RMS of the finite-difference rate ``diff(x) / diff(t)`` [unit of x per s].

    Used for the generator torque rate dT_g/dt: of the plant's state x8 (the torque the
    generator produces) and of the commanded T_g,ref. NaN below two samples.

    """
    t = np.asarray(time, dtype=float)
    x = np.asarray(signal, dtype=float)
    check_same_length(t, x)
    if t.size < 2:
        return math.nan
    sample_period(t)                                    # checks the stamps
    rate = np.diff(x) / np.diff(t)
    return float(np.sqrt(np.mean(rate * rate)))


def energy(time, power, period: float | None = None) -> float:
    """Energy ``integral P dt`` [J], rectangle sum ``sum P_k dt`` (NaN below 2 samples).

    With this sum, energy = mean power x N dt exactly; `period` is dt [s] (default:
    :func:`sample_period` of `time`).

    """
    t = np.asarray(time, dtype=float)
    p = np.asarray(power, dtype=float)
    check_same_length(t, p)
    dt = sample_period(t) if period is None else float(period)
    return float(np.sum(p) * dt) if math.isfinite(dt) else math.nan


# ------------------------------------------------------------------------------ the run


def _window(s, names, after):
    """(time, {name: values}) of the samples of series `s` with t > after."""
    if s is None:
        return None
    try:
        t = np.asarray(s.time, dtype=float)
        values = {n: np.asarray(s[n], dtype=float) for n in names}
    except KeyError:
        return None
    if after is not None:
        keep = t > after
        t = t[keep]
        values = {n: v[keep] for n, v in values.items()}
    return t, values


def load_metrics(series: Mapping[str, Any], turbine, *, after: float | None = None,
                 tower_wohler_exponent: float = TOWER_WOHLER_EXPONENT,
                 shaft_wohler_exponent: float = SHAFT_WOHLER_EXPONENT,
                 equivalent_frequency_hz: float = EQUIVALENT_FREQUENCY_HZ
                 ) -> dict[str, float]:
    """Return the loads, actuator effort, energy and time at limits of a decoded run.

    Parameters
    ----------
    series : mapping
        Topic -> series (``.time`` [s] and ``[field]``), as returned by
        ``vswt_analysis.series.load_run(...).series``.
        Uses ``/truth/plant_state`` (states, ``electrical_power``) and ``/command``.
    turbine : TurbineParameters
    after : float or None
        None: the whole run. A time [s]: only the samples with ``t > after`` (the start-up
        transient excluded; the project's standard is whole run and after 10 s).
    tower_wohler_exponent, shaft_wohler_exponent : float
        m of the two DELs (default 4 and 4).
    equivalent_frequency_hz : float
        N_eq = duration x this (default 1 Hz).

    Returns
    -------
    dict
        Flat, keys suffixed with their unit, NaN where the run lacks the data:

        * ``samples``: plant samples in the window; ``duration_s`` = samples x dt;
          ``equivalent_cycles`` = N_eq;
        * ``tower_base_del_Nm``, ``tower_base_moment_max_abs_Nm`` (M_tb = K_t xi H);
        * ``shaft_del_Nm``, ``shaft_torque_max_abs_Nm``
          (T_s = K_s delta + D_s (omega_r - omega_g / N_g));
        * ``tower_del_wohler_exponent``, ``shaft_del_wohler_exponent``: the m used;
        * ``pitch_travel_deg``: sum |x7| dt (true pitch rate);
          ``pitch_ref_travel_deg``: sum |delta theta_ref| of the commands;
        * ``torque_rate_rms_Nm_per_s``: RMS dT_g/dt of the true x8;
          ``torque_ref_rate_rms_Nm_per_s``: of the commanded T_g,ref;
        * ``energy_kWh`` = sum P_e dt / 3.6e6, ``mean_power_W`` = mean P_e (true eq. 16);
        * ``time_at_torque_limit_s``, ``time_at_max_pitch_s``, ``time_at_min_pitch_s``;
        * ``time_above_rated_power_s``: time with P_e > :data:`OVERPOWER_FACTOR` x
          ``nominal_power`` (true eq. 16).

    """
    nan = math.nan
    out: dict[str, float] = dict.fromkeys(
        ('samples', 'duration_s', 'equivalent_cycles', 'tower_base_del_Nm',
         'tower_base_moment_max_abs_Nm', 'shaft_del_Nm', 'shaft_torque_max_abs_Nm'), nan)
    out['tower_del_wohler_exponent'] = float(tower_wohler_exponent)
    out['shaft_del_wohler_exponent'] = float(shaft_wohler_exponent)
    out.update(dict.fromkeys(
        ('pitch_travel_deg', 'pitch_ref_travel_deg', 'torque_rate_rms_Nm_per_s',
         'torque_ref_rate_rms_Nm_per_s', 'energy_kWh', 'mean_power_W',
         'time_at_torque_limit_s', 'time_at_max_pitch_s', 'time_at_min_pitch_s',
         'time_above_rated_power_s'), nan))

    plant_series = series.get(topics.PLANT_STATE)
    plant = _window(plant_series, ('rotor_speed', 'generator_speed', 'shaft_twist',
                                   'tower_displacement', 'pitch_rate_deg',
                                   'generator_torque', 'electrical_power'), after)
    if plant is not None:
        assert plant_series is not None       # _window gives None for None
        t, v = plant
        # dt of the whole series: one sample left after `after` still has its step.
        dt = sample_period(plant_series.time)
        n = int(t.size)
        duration = n * dt
        out['samples'] = n
        out['duration_s'] = duration
        if n >= 2 and math.isfinite(dt):
            n_eq = duration * float(equivalent_frequency_hz)
            out['equivalent_cycles'] = n_eq
            moment = tower_base_moment(v['tower_displacement'], turbine)
            torque = shaft_torque(v['shaft_twist'], v['rotor_speed'], v['generator_speed'],
                                  turbine)
            out['tower_base_del_Nm'] = damage_equivalent_load(moment, tower_wohler_exponent,
                                                              n_eq)
            out['tower_base_moment_max_abs_Nm'] = float(np.max(np.abs(moment)))
            out['shaft_del_Nm'] = damage_equivalent_load(torque, shaft_wohler_exponent, n_eq)
            out['shaft_torque_max_abs_Nm'] = float(np.max(np.abs(torque)))
            out['pitch_travel_deg'] = pitch_travel(t, v['pitch_rate_deg'], period=dt)
            out['torque_rate_rms_Nm_per_s'] = rate_rms(t, v['generator_torque'])
            out['energy_kWh'] = energy(t, v['electrical_power'], period=dt) / JOULES_PER_KWH
            out['mean_power_W'] = float(np.mean(v['electrical_power']))
            out['time_above_rated_power_s'] = float(np.count_nonzero(
                v['electrical_power'] > OVERPOWER_FACTOR * turbine.nominal_power)) * dt

    cmd_series = series.get(topics.COMMAND)
    cmd = _window(cmd_series, ('pitch_ref_deg', 'generator_torque_ref'), after)
    if cmd is not None and cmd[0].size:
        assert cmd_series is not None
        t, v = cmd
        dt = sample_period(cmd_series.time)
        out.update(time_at_limits(t, v['generator_torque_ref'], v['pitch_ref_deg'], turbine,
                                  period=dt))
        if t.size >= 2:
            out['pitch_ref_travel_deg'] = float(np.sum(np.abs(np.diff(v['pitch_ref_deg']))))
            out['torque_ref_rate_rms_Nm_per_s'] = rate_rms(t, v['generator_torque_ref'])
    return out

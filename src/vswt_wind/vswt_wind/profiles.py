"""Hub-height wind speed profiles v_w(t).

Each profile is a small frozen dataclass, callable as ``profile(t) -> float``
(wind speed in m/s at time t in s) and built from a parameter mapping with
``from_parameters(mapping)``.  :func:`make_profile` picks the profile by name:

==========  ==================================================  =====================
name        parameters                                          v_w(t)
==========  ==================================================  =====================
constant    speed                                               speed
step        initial_speed, final_speed, step_time               initial before, final
                                                                from step_time on
ramp        start_speed, end_speed, start_time, end_time        linear between the
                                                                times, held outside
sinusoid    mean, amplitude, frequency [rad/s], phase [rad]     mean + amplitude
                                                                sin(frequency t + phase)
csv         file (header ``time,wind_speed``)                   linear interpolation,
                                                                held beyond the ends
turbulence  mean_speed, turbulence_class, seed, duration,       IEC 61400-1 ed.3 NTM
            time_step, hub_height                               Kaimal series, seeded,
                                                                periodic in duration
eog         mean_speed, wind_class, turbulence_class,           IEC 61400-1 ed.3
            rotor_diameter, hub_height, start_time,             6.3.2.2 extreme
            gust_duration                                       operating gust
hh          file (OpenFAST/InflowWind uniform wind ``.hh``)     hub speed + gust speed,
                                                                linear, held beyond ends
bts         file (TurbSim binary full field ``.bts``)           u at the grid point
                                                                nearest the hub, linear,
                                                                held beyond the ends
==========  ==================================================  =====================

``profile(t)`` is the hub point's wind; ``profile.rotor_effective(t)`` the wind averaged
over the rotor disk (docs/rotor_wind.md), which differs only for ``turbulence`` and ``bts``
built with the turbine's ``rotor_radius`` (``make_profile(name, mapping, rotor_radius=R)``);
every other profile is uniform over the disk and gives the same value.

The paper's profiles are ``sinusoid`` with (mean, amplitude, frequency) =
(7, 4, 0.1) for Region II and (18, 7, 0.1) for Region III.  No profile may
produce a negative wind speed.  The formulas, parameters and file formats of
the realistic profiles (``turbulence``, ``eog``, ``hh``, ``bts``) are described
in docs/wind.md.

Evaluation per step
-------------------
The profiles that are more than a formula evaluate ``profile(t)`` with a compiled kernel
(:func:`vswt_common.jit.kernel`) on float64 copies of their samples:
:func:`interpolate_samples` for ``csv``, ``hh`` and ``bts`` and :func:`periodic_sample` for
``turbulence``; the formulas (``constant``, ``step``, ``ramp``, ``sinusoid``, ``eog``) stay
plain Python. Reading and checking the parameters and files is plain Python too.

"""

import math
import struct
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from vswt_common.jit import kernel

__all__ = ['ConstantWind', 'StepWind', 'RampWind', 'SinusoidWind', 'CsvWind',
           'TurbulentWind', 'ExtremeOperatingGust', 'HhWind', 'BtsWind',
           'TURBULENCE_CLASSES', 'WIND_CLASSES', 'MAX_TURBULENCE_SAMPLES',
           'MIN_TURBULENCE_DURATION', 'ntm_sigma', 'turbulence_scale_parameter',
           'kaimal_spectrum', 'ntm_series', 'ntm_rotor_series',
           'PROFILES', 'make_profile', 'interpolate_samples', 'periodic_sample']


def _number(cls_name, key, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise ValueError(f'{cls_name}.{key} = {value!r} is invalid: must be a finite number')
    return float(value)


def _speed(cls_name, key, value):
    value = _number(cls_name, key, value)
    if value < 0.0:
        raise ValueError(f'{cls_name}.{key} = {value:g} is invalid: a wind speed must be '
                         '>= 0 [m/s]')
    return value


def _scenario_fields(cls):
    """Return the fields of ``cls`` a scenario gives (not :attr:`_Profile.context`'s)."""
    return tuple(f.name for f in fields(cls) if f.name not in cls.context)


def _check_keys(cls, mapping):
    """Raise ValueError for unknown or missing keys of ``cls``'s parameters."""
    if not hasattr(mapping, 'keys'):
        raise ValueError(f'{cls.name} wind profile parameters must be a mapping, '
                         f'got {type(mapping).__name__}')
    known = _scenario_fields(cls)
    unknown = sorted(str(k) for k in mapping if k not in known)
    if unknown:
        raise ValueError(f"unknown parameter(s) {', '.join(unknown)} for the '{cls.name}' "
                         f"wind profile; its parameters are: {', '.join(known)}")
    missing = [k for k in known if k not in mapping]
    if missing:
        raise ValueError(f"missing parameter(s) {', '.join(missing)} for the '{cls.name}' "
                         f"wind profile; its parameters are: {', '.join(known)}")


class _Profile:
    """Common constructor from a parameter mapping, and the rotor-effective wind.

    A profile is the longitudinal wind at the hub point, ``profile(t)``. Its
    :meth:`rotor_effective` is the wind averaged over the rotor disk
    (docs/rotor_wind.md): the same value for a profile that is uniform over the disk
    (``uniform = True``: every profile but ``turbulence`` and ``bts``).
    """

    name = ''
    #: The wind is the same at every point of the rotor disk.
    uniform = True
    #: Fields that come from the turbine, not from the scenario's profile parameters.
    context: tuple[str, ...] = ()

    @classmethod
    def from_parameters(cls, mapping, **context):
        """Build the profile from a mapping holding exactly its parameters.

        Parameters
        ----------
        mapping : mapping
            The profile's parameters.
        **context
            Values of :attr:`context` fields (``rotor_radius``); others are ignored.

        Raises
        ------
        ValueError
            For unknown or missing keys, non-numbers and negative speeds.

        """
        _check_keys(cls, mapping)
        kwargs = {k: mapping[k] for k in _scenario_fields(cls)}
        kwargs.update({k: v for k, v in context.items() if k in cls.context})
        return cls(**kwargs)    # every subclass is a dataclass of these fields

    def __call__(self, t):
        """Return the hub-point wind speed [m/s] at time ``t`` [s]."""
        raise NotImplementedError

    def rotor_effective(self, t):
        """Return the rotor-effective wind speed [m/s] at time ``t`` [s].

        The disk mean of the longitudinal wind (docs/rotor_wind.md); for a uniform
        profile the hub-point value itself.
        """
        return self(t)


@dataclass(frozen=True)
class ConstantWind(_Profile):
    """Constant wind v_w(t) = speed [m/s]."""

    speed: float
    name = 'constant'

    def __post_init__(self):
        object.__setattr__(self, 'speed', _speed(self.name, 'speed', self.speed))

    def __call__(self, t):
        """Return the wind speed [m/s] at time ``t`` [s]."""
        return self.speed


@dataclass(frozen=True)
class StepWind(_Profile):
    """Step from `initial_speed` to `final_speed` [m/s] at `step_time` [s].

    The value at ``t == step_time`` is `final_speed`.

    """

    initial_speed: float
    final_speed: float
    step_time: float
    name = 'step'

    def __post_init__(self):
        for key in ('initial_speed', 'final_speed'):
            object.__setattr__(self, key, _speed(self.name, key, getattr(self, key)))
        object.__setattr__(self, 'step_time', _number(self.name, 'step_time', self.step_time))

    def __call__(self, t):
        """Return the wind speed [m/s] at time ``t`` [s]."""
        return self.final_speed if t >= self.step_time else self.initial_speed


@dataclass(frozen=True)
class RampWind(_Profile):
    """Linear ramp from `start_speed` at `start_time` to `end_speed` at `end_time`.

    Held at `start_speed` before `start_time` and at `end_speed` after
    `end_time`; `end_time` must be > `start_time`.

    """

    start_speed: float
    end_speed: float
    start_time: float
    end_time: float
    name = 'ramp'

    def __post_init__(self):
        for key in ('start_speed', 'end_speed'):
            object.__setattr__(self, key, _speed(self.name, key, getattr(self, key)))
        for key in ('start_time', 'end_time'):
            object.__setattr__(self, key, _number(self.name, key, getattr(self, key)))
        if not self.end_time > self.start_time:
            raise ValueError(f'ramp.end_time = {self.end_time:g} is invalid: must be > '
                             f'ramp.start_time ({self.start_time:g}) [s]')

    def __call__(self, t):
        """Return the wind speed [m/s] at time ``t`` [s]."""
        if t <= self.start_time:
            return self.start_speed
        if t >= self.end_time:
            return self.end_speed
        frac = (t - self.start_time) / (self.end_time - self.start_time)
        return self.start_speed + frac * (self.end_speed - self.start_speed)


@dataclass(frozen=True)
class SinusoidWind(_Profile):
    """v_w(t) = mean + amplitude sin(frequency t + phase).

    `frequency` is angular [rad/s] and `phase` in [rad], as in the paper's
    4 sin(0.1 t) + 7.  ``mean - |amplitude|`` must be >= 0.

    """

    mean: float
    amplitude: float
    frequency: float
    phase: float
    name = 'sinusoid'

    def __post_init__(self):
        for key in ('mean', 'amplitude', 'frequency', 'phase'):
            object.__setattr__(self, key, _number(self.name, key, getattr(self, key)))
        if self.mean - abs(self.amplitude) < 0.0:
            raise ValueError(
                f'sinusoid.mean = {self.mean:g} with sinusoid.amplitude = {self.amplitude:g} '
                'is invalid: the wind speed would become negative (need mean >= |amplitude|)')

    def __call__(self, t):
        """Return the wind speed [m/s] at time ``t`` [s]."""
        return self.mean + self.amplitude * math.sin(self.frequency * t + self.phase)


@dataclass(frozen=True)
class CsvWind(_Profile):
    """Wind time series read from a CSV file.

    The file has a header line ``time,wind_speed`` then one ``t,v`` row per
    sample (s, m/s), times strictly increasing, speeds finite and >= 0.  The
    profile interpolates linearly and holds the first/last value beyond the
    ends.  A relative `file` is taken relative to the working directory.

    Attributes
    ----------
    file : str
        Path of the CSV file.
    times, speeds : tuple of float
        The samples (read on construction).

    """

    file: str
    name = 'csv'
    if TYPE_CHECKING:   # set by __post_init__, not constructor arguments
        times: tuple[float, ...] = field(init=False)
        speeds: tuple[float, ...] = field(init=False)
        _times: np.ndarray = field(init=False)
        _speeds: np.ndarray = field(init=False)

    def __post_init__(self):
        if not isinstance(self.file, (str, Path)) or not str(self.file):
            raise ValueError(f'csv.file = {self.file!r} is invalid: must name a CSV file')
        times, speeds = _read_csv(Path(self.file))
        object.__setattr__(self, 'file', str(self.file))
        object.__setattr__(self, 'times', times)
        object.__setattr__(self, 'speeds', speeds)
        _sample_arrays(self)

    def __call__(self, t):
        """Return the wind speed [m/s] at time ``t`` [s]."""
        return interpolate_samples(self._times, self._speeds, float(t))


@kernel
def interpolate_samples(times, speeds, t):
    """Linear interpolation in samples, holding the first/last value beyond the ends (kernel).

    Parameters
    ----------
    times : ndarray
        Sample times [s], strictly increasing (at least one).
    speeds : ndarray
        Wind speeds [m/s] at `times`.
    t : float
        Time [s].

    Returns
    -------
    float
        ``speeds[i-1] + (t - t_{i-1}) / (t_i - t_{i-1}) (speeds[i] - speeds[i-1])`` with i
        the first sample after `t` (``bisect_right``); NaN for a NaN `t`.

    """
    n = times.size
    if t <= times[0]:
        return float(speeds[0])     # float(): a Python float when run interpreted too
    if t >= times[n - 1]:
        return float(speeds[n - 1])
    lo = 0
    hi = n
    while lo < hi:                      # bisect.bisect_right(times, t)
        mid = (lo + hi) // 2
        if t < times[mid]:
            hi = mid
        else:
            lo = mid + 1
    if lo >= n:                         # only a NaN t gets here
        return math.nan
    t0 = times[lo - 1]
    t1 = times[lo]
    return float(speeds[lo - 1] + (t - t0) / (t1 - t0) * (speeds[lo] - speeds[lo - 1]))


def _sample_arrays(profile):
    """Keep float64 copies of a profile's ``times`` and ``speeds`` for the kernel."""
    object.__setattr__(profile, '_times', np.array(profile.times, dtype=float))
    object.__setattr__(profile, '_speeds', np.array(profile.speeds, dtype=float))


def _read_csv(path):
    """Read and check ``time,wind_speed`` samples; errors name the file and line."""
    try:
        lines = path.read_text(encoding='utf-8').splitlines()
    except OSError as exc:
        raise ValueError(f'{path}: cannot read wind CSV file: {exc.strerror or exc}') from exc
    rows = [(n, line) for n, line in enumerate(lines, start=1) if line.strip()]
    if not rows:
        raise ValueError(f'{path}: empty wind CSV file; expected a header line '
                         '"time,wind_speed"')
    header = [c.strip().lower() for c in rows[0][1].lstrip('\ufeff').split(',')]
    if header != ['time', 'wind_speed']:
        raise ValueError(f'{path}:{rows[0][0]}: bad header {rows[0][1]!r}; expected '
                         '"time,wind_speed"')
    times: list[float] = []
    speeds: list[float] = []
    for n, line in rows[1:]:
        cells = [c.strip() for c in line.split(',')]
        if len(cells) != 2:
            raise ValueError(f'{path}:{n}: expected 2 values "time,wind_speed", got {line!r}')
        try:
            t, v = float(cells[0]), float(cells[1])
        except ValueError:
            raise ValueError(f'{path}:{n}: not numbers: {line!r}') from None
        if not (math.isfinite(t) and math.isfinite(v)):
            raise ValueError(f'{path}:{n}: time and wind speed must be finite (no NaN/inf), '
                             f'got {line!r}')
        if v < 0.0:
            raise ValueError(f'{path}:{n}: wind speed {v:g} is negative')
        if times and not t > times[-1]:
            raise ValueError(f'{path}:{n}: time {t:g} is not greater than the previous '
                             f'time {times[-1]:g}; times must be strictly increasing')
        times.append(t)
        speeds.append(v)
    if not times:
        raise ValueError(f'{path}: no samples after the header')
    return tuple(times), tuple(speeds)


# --------------------------------------------------------------------------------------
# IEC 61400-1 ed.3 wind models (docs/wind.md)

#: I_ref of the turbulence categories (IEC 61400-1 ed.3, Table 1).
TURBULENCE_CLASSES = {'A': 0.16, 'B': 0.14, 'C': 0.12}

#: V_ref [m/s] of the wind turbine classes (IEC 61400-1 ed.3, Table 1).
WIND_CLASSES = {'I': 50.0, 'II': 42.5, 'III': 37.5}

#: Largest number of samples a turbulence series may have (80 MB of float64).
MAX_TURBULENCE_SAMPLES = 10_000_000

#: Shortest turbulence series [s]: sigma_1 is the standard deviation over 10 min.
MIN_TURBULENCE_DURATION = 600.0

#: max of sin(3 pi x) (1 - cos(2 pi x)) over 0 <= x <= 1 (at x = 0.2341 and 0.7659): the
#: extreme operating gust's dips are 0.37 * 0.72449 * V_gust below V_hub.
_EOG_DIP_FACTOR = 0.7244860247


def ntm_sigma(mean_speed, turbulence_class):
    """sigma_1 = I_ref (0.75 V_hub + 5.6) [m/s]: normal turbulence model, eq. (11)."""
    return TURBULENCE_CLASSES[turbulence_class] * (0.75 * mean_speed + 5.6)


def turbulence_scale_parameter(hub_height):
    """Lambda_1 = 0.7 min(z_hub, 60 m) [m], eq. (5)."""
    return 0.7 * min(hub_height, 60.0)


def kaimal_spectrum(f, sigma, mean_speed, length_scale):
    """One-sided Kaimal spectrum of the longitudinal component [m^2/s] (Annex B).

    S(f) = 4 sigma^2 L/V / (1 + 6 f L/V)^(5/3), f in Hz; integrates to sigma^2 over
    0 <= f < inf.  `length_scale` is L_1 = 8.1 Lambda_1.
    """
    tau = length_scale / mean_speed
    return 4.0 * sigma ** 2 * tau / (1.0 + 6.0 * np.asarray(f, dtype=float) * tau) ** (5.0 / 3.0)


_NO_RADIUS = ('the {name} profile was built without rotor_radius, so it has no '
              'rotor-effective wind; build it with make_profile(..., rotor_radius=R)')


def _rotor_radius(cls_name, value):
    """None, or a rotor radius R > 0 [m]."""
    return None if value is None else _positive(cls_name, 'rotor_radius', value, 'm')


def _positive(cls_name, key, value, unit):
    value = _number(cls_name, key, value)
    if not value > 0.0:
        raise ValueError(f'{cls_name}.{key} = {value:g} is invalid: must be > 0 [{unit}]')
    return value


def _choice(cls_name, key, value, choices):
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f'{cls_name}.{key} = {value!r} is invalid: must be one of '
                         + ', '.join(repr(c) for c in choices))
    return value


def _file_name(cls_name, value, what):
    if not isinstance(value, (str, Path)) or not str(value):
        raise ValueError(f'{cls_name}.file = {value!r} is invalid: must name {what}')
    return str(value)


def _ntm_coefficients(n, time_step, mean_speed, sigma, length_scale, rng):
    """Frequencies and one-sided Fourier coefficients of the hub-point NTM series."""
    freqs = np.arange(n // 2 + 1) / (n * time_step)
    amplitude = np.sqrt(2.0 * kaimal_spectrum(freqs, sigma, mean_speed, length_scale)
                        * freqs[1])
    amplitude[0] = 0.0
    if n % 2 == 0:
        amplitude[-1] = 0.0
    phase = rng.uniform(0.0, 2.0 * np.pi, freqs.size)
    return freqs, 0.5 * n * amplitude * np.exp(1j * phase)


def ntm_series(n, time_step, mean_speed, sigma, length_scale, seed):
    """`n` samples, `time_step` apart, of hub-height longitudinal NTM wind [m/s].

    Fourier synthesis with deterministic amplitudes and random phases: bin k
    (f_k = k / (n time_step), 0 < k < n/2) gets amplitude sqrt(2 S(f_k) df) and a
    phase drawn uniformly in [0, 2 pi) by ``numpy.random.default_rng(seed)``; the mean
    and the Nyquist bins are zero.  The fluctuation is then scaled so that the
    series' standard deviation is exactly `sigma` (the bins of a 600 s record hold
    91 % of the Kaimal variance at 11.4 m/s, the rest lies below 1/600 Hz), and
    `mean_speed` is added.  The series is periodic with period n time_step.

    Returns
    -------
    series : numpy.ndarray
        The speeds, clipped at 0 m/s.
    clipped : int
        How many samples were below 0 before clipping (0 unless the mean speed is
        small against sigma).
    """
    hub, clipped, _, _ = ntm_rotor_series(n, time_step, mean_speed, sigma, length_scale,
                                          seed, None)
    return hub, clipped


def ntm_rotor_series(n, time_step, mean_speed, sigma, length_scale, seed, rotor_radius):
    """Return the hub-point NTM series of :func:`ntm_series` and the rotor-effective one.

    The rotor-effective series is the disk mean of the same field
    (:func:`vswt_wind.rotor.rotor_effective_from_hub`: IEC exponential coherence with
    L_c = `length_scale` = 8.1 Lambda_1 over a disk of radius `rotor_radius`), its second
    phases drawn by the same generator after the hub's, and scaled by the hub's factor
    sigma / std(hub fluctuation), so the hub series is the one of :func:`ntm_series`
    bit for bit and the ratio of the two variances is the coherence's.

    Returns
    -------
    hub : numpy.ndarray
        The hub-point speeds, clipped at 0 m/s.
    hub_clipped : int
        Hub samples that were below 0.
    rotor : numpy.ndarray or None
        The rotor-effective speeds, clipped at 0 m/s (None without `rotor_radius`).
    rotor_clipped : int
        Rotor-effective samples that were below 0.
    """
    rng = np.random.default_rng(seed)
    freqs, coefficients = _ntm_coefficients(n, time_step, mean_speed, sigma, length_scale,
                                            rng)
    fluctuation = np.fft.irfft(coefficients, n=n)
    scale = sigma / fluctuation.std()
    fluctuation *= scale
    series = mean_speed + fluctuation
    clipped = int(np.count_nonzero(series < 0.0))
    hub = np.maximum(series, 0.0)
    if rotor_radius is None:
        return hub, clipped, None, 0
    from .rotor import rotor_effective_from_hub
    disk = rotor_effective_from_hub(coefficients, freqs, mean_speed, length_scale,
                                    rotor_radius, rng)
    rotor = mean_speed + np.fft.irfft(disk, n=n) * scale
    rotor_clipped = int(np.count_nonzero(rotor < 0.0))
    return hub, clipped, np.maximum(rotor, 0.0), rotor_clipped


@kernel
def periodic_sample(samples, time_step, t):
    """Linear interpolation in a periodic series, sample k at t = k time_step (kernel).

    Parameters
    ----------
    samples : ndarray
        The series over one period (n = ``samples.size`` samples).
    time_step : float
        Sample spacing [s].
    t : float
        Time [s], any sign: position = (t / time_step) mod n.

    Returns
    -------
    float
        ``s[i] + frac (s[(i + 1) mod n] - s[i])`` with i = int(position), frac =
        position - i; NaN for a NaN or infinite `t`.

    """
    n = samples.size
    position = (t / time_step) % n
    if not position >= 0.0:     # a NaN or infinite t
        return math.nan
    i = int(position)
    frac = position - i
    if i >= n:                  # a tiny negative t whose position rounds up to n: s[0]
        i -= n
    v0 = samples[i]
    return float(v0 + frac * (samples[(i + 1) % n] - v0))


@dataclass(frozen=True)
class TurbulentWind(_Profile):
    """IEC 61400-1 ed.3 normal turbulence model (NTM) at hub height, Kaimal spectrum.

    sigma_1 = I_ref (0.75 mean_speed + 5.6) with I_ref = 0.16/0.14/0.12 for
    `turbulence_class` A/B/C; L_1 = 8.1 Lambda_1, Lambda_1 = 0.7 min(hub_height, 60 m).
    The series (`duration` >= 600 s at `time_step` s, see :func:`ntm_series`) is
    generated once from `seed` and has mean `mean_speed` and standard deviation
    sigma_1 exactly (before clipping at 0 m/s); a shorter run uses its start.
    Between samples the profile interpolates linearly; it is periodic in `duration`
    (the synthesis is periodic, so the wrap is continuous).

    With `rotor_radius` (the turbine's R, config/turbine.yaml) it also holds the
    rotor-effective series, the disk mean of the same field (:func:`ntm_rotor_series`,
    docs/rotor_wind.md), returned by :meth:`rotor_effective`.

    Attributes
    ----------
    sigma : float
        sigma_1 [m/s].
    length_scale : float
        L_1 [m] (also the coherence scale L_c = 8.1 Lambda_1).
    samples : numpy.ndarray
        The read-only hub-point series, sample k at t = k time_step.
    clipped : int
        Samples that were negative and set to 0 m/s.
    rotor_samples : numpy.ndarray or None
        The read-only rotor-effective series (None without `rotor_radius`).
    rotor_clipped : int
        Its samples that were negative and set to 0 m/s.
    """

    mean_speed: float
    turbulence_class: str
    seed: int
    duration: float
    time_step: float
    hub_height: float
    rotor_radius: float | None = field(default=None, kw_only=True)
    name = 'turbulence'
    uniform = False
    context = ('rotor_radius',)
    if TYPE_CHECKING:   # set by __post_init__, not constructor arguments
        sigma: float = field(init=False)
        length_scale: float = field(init=False)
        samples: np.ndarray = field(init=False)
        clipped: int = field(init=False)
        rotor_samples: np.ndarray | None = field(init=False)
        rotor_clipped: int = field(init=False)
        _n: int = field(init=False)

    def __post_init__(self):
        name = self.name
        object.__setattr__(self, 'mean_speed',
                           _positive(name, 'mean_speed', self.mean_speed, 'm/s'))
        _choice(name, 'turbulence_class', self.turbulence_class, tuple(TURBULENCE_CLASSES))
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f'{name}.seed = {self.seed!r} is invalid: must be an integer '
                             '>= 0')
        for key, unit in (('duration', 's'), ('time_step', 's'), ('hub_height', 'm')):
            object.__setattr__(self, key, _positive(name, key, getattr(self, key), unit))
        if self.duration < MIN_TURBULENCE_DURATION:
            raise ValueError(f'{name}.duration = {self.duration:g} is invalid: must be >= '
                             f'{MIN_TURBULENCE_DURATION:g} [s] (sigma_1 is a 10-min value); '
                             'a shorter run uses the start of the series')
        n = round(self.duration / self.time_step)
        if abs(n * self.time_step - self.duration) > 1e-9 * self.duration:
            raise ValueError(f'{name}.duration = {self.duration:g} is invalid: must be a '
                             f'whole multiple of {name}.time_step = {self.time_step:g} [s]')
        if not 4 <= n <= MAX_TURBULENCE_SAMPLES:
            raise ValueError(f'{name}.duration / {name}.time_step = {n} samples is invalid: '
                             f'must be 4 to {MAX_TURBULENCE_SAMPLES}; change duration or '
                             'time_step')
        radius = _rotor_radius(name, self.rotor_radius)
        object.__setattr__(self, 'rotor_radius', radius)
        sigma = ntm_sigma(self.mean_speed, self.turbulence_class)
        length_scale = 8.1 * turbulence_scale_parameter(self.hub_height)
        samples, clipped, rotor, rotor_clipped = ntm_rotor_series(
            n, self.time_step, self.mean_speed, sigma, length_scale, self.seed, radius)
        samples.flags.writeable = False
        if rotor is not None:
            rotor.flags.writeable = False
        for key, value in (('sigma', sigma), ('length_scale', length_scale),
                           ('samples', samples), ('clipped', clipped),
                           ('rotor_samples', rotor), ('rotor_clipped', rotor_clipped),
                           ('_n', n)):
            object.__setattr__(self, key, value)

    def __call__(self, t):
        """Return the hub-point wind speed [m/s] at time ``t`` [s] (:func:`periodic_sample`)."""
        return periodic_sample(self.samples, self.time_step, float(t))

    def rotor_effective(self, t):
        """Return the rotor-effective wind speed [m/s] at time ``t`` [s] (the disk mean).

        Raises
        ------
        ValueError
            If the profile was built without `rotor_radius`.
        """
        if self.rotor_samples is None:
            raise ValueError(_NO_RADIUS.format(name=self.name))
        return periodic_sample(self.rotor_samples, self.time_step, float(t))


@dataclass(frozen=True)
class ExtremeOperatingGust(_Profile):
    """IEC 61400-1 ed.3 6.3.2.2 extreme operating gust (EOG) at hub height.

    V_gust = min(1.35 (V_e1 - V_hub), 3.3 sigma_1 / (1 + 0.1 D / Lambda_1)) with
    V_e1 = 0.8 V_e50, V_e50 = 1.4 V_ref (V_ref of `wind_class`), sigma_1 of the NTM
    for `turbulence_class` and Lambda_1 = 0.7 min(hub_height, 60 m); then, with
    t' = t - start_time and T = gust_duration,

        V(t) = V_hub - 0.37 V_gust sin(3 pi t'/T) (1 - cos(2 pi t'/T))  for 0 <= t' <= T

    and V_hub otherwise.  The peak V_hub + 0.74 V_gust is at t' = T/2, the dips
    V_hub - 0.268 V_gust at t' = 0.234 T and 0.766 T.

    Attributes
    ----------
    sigma, lambda_1, v_e1, gust_speed : float
        sigma_1 [m/s], Lambda_1 [m], V_e1 [m/s] and V_gust [m/s].
    """

    mean_speed: float
    wind_class: str
    turbulence_class: str
    rotor_diameter: float
    hub_height: float
    start_time: float
    gust_duration: float
    name = 'eog'
    if TYPE_CHECKING:   # set by __post_init__, not constructor arguments
        sigma: float = field(init=False)
        lambda_1: float = field(init=False)
        v_e1: float = field(init=False)
        gust_speed: float = field(init=False)

    def __post_init__(self):
        name = self.name
        object.__setattr__(self, 'mean_speed', _speed(name, 'mean_speed', self.mean_speed))
        _choice(name, 'wind_class', self.wind_class, tuple(WIND_CLASSES))
        _choice(name, 'turbulence_class', self.turbulence_class, tuple(TURBULENCE_CLASSES))
        for key, unit in (('rotor_diameter', 'm'), ('hub_height', 'm'),
                          ('gust_duration', 's')):
            object.__setattr__(self, key, _positive(name, key, getattr(self, key), unit))
        object.__setattr__(self, 'start_time', _number(name, 'start_time', self.start_time))
        v_e1 = 0.8 * 1.4 * WIND_CLASSES[self.wind_class]
        if not self.mean_speed < v_e1:
            raise ValueError(f'{name}.mean_speed = {self.mean_speed:g} is invalid: must be '
                             f'< V_e1 = {v_e1:g} m/s of wind class {self.wind_class}')
        sigma = ntm_sigma(self.mean_speed, self.turbulence_class)
        lambda_1 = turbulence_scale_parameter(self.hub_height)
        gust = min(1.35 * (v_e1 - self.mean_speed),
                   3.3 * sigma / (1.0 + 0.1 * self.rotor_diameter / lambda_1))
        if self.mean_speed - 0.37 * _EOG_DIP_FACTOR * gust < 0.0:
            raise ValueError(f'{name}.mean_speed = {self.mean_speed:g} is invalid: the gust '
                             f'(V_gust = {gust:.3g} m/s) would make the wind speed negative; '
                             'raise it')
        for key, value in (('sigma', sigma), ('lambda_1', lambda_1), ('v_e1', v_e1),
                           ('gust_speed', gust)):
            object.__setattr__(self, key, value)

    def __call__(self, t):
        """Return the wind speed [m/s] at time ``t`` [s]."""
        tp = t - self.start_time
        period = self.gust_duration
        if not 0.0 <= tp <= period:
            return self.mean_speed
        return self.mean_speed - 0.37 * self.gust_speed * math.sin(3.0 * math.pi * tp / period) \
            * (1.0 - math.cos(2.0 * math.pi * tp / period))


# --------------------------------------------------------------------------------------
# Wind files of OpenFAST/InflowWind and TurbSim (docs/wind.md)

@dataclass(frozen=True)
class HhWind(_Profile):
    """Hub-height wind from an OpenFAST/InflowWind uniform wind file (``.hh``).

    Rows of 8 (or, InflowWind 3, 9) numbers separated by blanks or commas: time [s],
    horizontal speed [m/s], direction [deg], vertical speed [m/s], horizontal shear,
    power-law vertical shear, linear vertical shear [-], gust speed [m/s] (and upflow
    angle [deg]); lines starting with ``!`` or ``#`` and blank lines are skipped.
    The profile is the horizontal speed at the hub, speed + gust speed as in
    InflowWind (the shears vanish at the hub); direction, vertical speed, shears
    and upflow are ignored (the plant has no yaw and a single hub-height wind).
    Times strictly increasing; linear interpolation, held beyond the ends.

    Attributes
    ----------
    file : str
        Path of the file.
    times, speeds : tuple of float
        The hub-height samples (read on construction).
    """

    file: str
    name = 'hh'
    if TYPE_CHECKING:   # set by __post_init__, not constructor arguments
        times: tuple[float, ...] = field(init=False)
        speeds: tuple[float, ...] = field(init=False)
        _times: np.ndarray = field(init=False)
        _speeds: np.ndarray = field(init=False)

    def __post_init__(self):
        object.__setattr__(self, 'file', _file_name(self.name, self.file,
                                                    'an InflowWind .hh file'))
        times, speeds = _read_hh(Path(self.file))
        object.__setattr__(self, 'times', times)
        object.__setattr__(self, 'speeds', speeds)
        _sample_arrays(self)

    def __call__(self, t):
        """Return the wind speed [m/s] at time ``t`` [s]."""
        return interpolate_samples(self._times, self._speeds, float(t))


def _read_hh(path):
    """Read and check an InflowWind uniform wind file; errors name the file and line."""
    try:
        lines = path.read_text(encoding='utf-8', errors='replace').splitlines()
    except OSError as exc:
        raise ValueError(f'{path}: cannot read .hh wind file: {exc.strerror or exc}') from exc
    times: list[float] = []
    speeds: list[float] = []
    for n, line in enumerate(lines, start=1):
        text = line.strip().lstrip('\ufeff')
        if not text or text[0] in '!#':
            continue
        cells = text.replace(',', ' ').split()
        if len(cells) not in (8, 9):
            raise ValueError(f'{path}:{n}: expected 8 columns (time, speed, direction, '
                             'vertical speed, horizontal shear, vertical shear, linear '
                             f'vertical shear, gust speed), got {len(cells)}: {line!r}')
        try:
            values = [float(c) for c in cells]
        except ValueError:
            raise ValueError(f'{path}:{n}: not numbers: {line!r}') from None
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f'{path}:{n}: values must be finite (no NaN/inf), got {line!r}')
        t, v = values[0], values[1] + values[7]
        if v < 0.0:
            raise ValueError(f'{path}:{n}: hub wind speed (speed + gust speed) {v:g} is '
                             'negative')
        if times and not t > times[-1]:
            raise ValueError(f'{path}:{n}: time {t:g} is not greater than the previous '
                             f'time {times[-1]:g}; times must be strictly increasing')
        times.append(t)
        speeds.append(v)
    if not times:
        raise ValueError(f'{path}: no data rows in the .hh wind file (only comments or '
                         'blank lines)')
    return tuple(times), tuple(speeds)


#: Header of a TurbSim .bts file up to the description: ID, nz, ny, n_tower, nt,
#: dz, dy, dt, u_hub, z_hub, z_bottom, then (slope, offset) of u, v and w, then its length.
_BTS_HEADER = struct.Struct('<h4l6f6fl')


@dataclass(frozen=True)
class BtsWind(_Profile):
    """Hub-height wind from a TurbSim binary full-field file (``.bts``).

    The profile is the longitudinal component u at the grid point nearest the hub
    (y = 0, z = the file's hub height), i.e. the grid centre of a TurbSim grid with
    odd numbers of points; tower points, v and w are not used.  Sample k is at
    t = k dt; linear interpolation, held beyond the ends.  See docs/wind.md for the
    format.

    With `rotor_radius` (the turbine's R) :meth:`rotor_effective` is the plain mean of u
    over the grid points inside the rotor disk, ``y^2 + (z - z_hub)^2 <= R^2``
    (docs/rotor_wind.md); each grid point stands for the same area dy dz.

    Attributes
    ----------
    file : str
        Path of the file.
    times, speeds : tuple of float
        The hub-point samples (read on construction).
    hub_y, hub_z : float
        Position of the grid point used [m] (y lateral from the grid centre).
    hub_height : float
        Hub height stored in the file [m].
    rotor_speeds : tuple of float or None
        The disk-mean samples (None without `rotor_radius`).
    disk_points : int
        Grid points inside the rotor disk (0 without `rotor_radius`).
    """

    file: str
    rotor_radius: float | None = field(default=None, kw_only=True)
    name = 'bts'
    uniform = False
    context = ('rotor_radius',)
    if TYPE_CHECKING:   # set by __post_init__, not constructor arguments
        times: tuple[float, ...] = field(init=False)
        speeds: tuple[float, ...] = field(init=False)
        _times: np.ndarray = field(init=False)
        _speeds: np.ndarray = field(init=False)
        _rotor_speeds: np.ndarray | None = field(init=False)
        hub_y: float = field(init=False)
        hub_z: float = field(init=False)
        hub_height: float = field(init=False)
        rotor_speeds: tuple[float, ...] | None = field(init=False)
        disk_points: int = field(init=False)

    def __post_init__(self):
        object.__setattr__(self, 'file', _file_name(self.name, self.file,
                                                    'a TurbSim .bts file'))
        radius = _rotor_radius(self.name, self.rotor_radius)
        object.__setattr__(self, 'rotor_radius', radius)
        for key, value in _read_bts_hub(Path(self.file), radius).items():
            object.__setattr__(self, key, value)
        _sample_arrays(self)
        object.__setattr__(self, '_rotor_speeds', None if self.rotor_speeds is None
                           else np.array(self.rotor_speeds, dtype=float))

    def __call__(self, t):
        """Return the hub-point wind speed [m/s] at time ``t`` [s]."""
        return interpolate_samples(self._times, self._speeds, float(t))

    def rotor_effective(self, t):
        """Return the disk mean of u [m/s] at time ``t`` [s].

        Raises
        ------
        ValueError
            If the profile was built without `rotor_radius`.
        """
        if self._rotor_speeds is None:
            raise ValueError(_NO_RADIUS.format(name=self.name))
        return interpolate_samples(self._times, self._rotor_speeds, float(t))


def _read_bts_hub(path, rotor_radius=None):
    """Return the u series at the grid point nearest the hub of a .bts file, and where it is.

    With `rotor_radius`, also the plain mean of u over the grid points inside the disk
    of that radius around (y, z) = (0, z_hub) (``rotor_speeds``, ``disk_points``).
    """
    try:
        with open(path, 'rb') as stream:
            head = stream.read(_BTS_HEADER.size)
            size = path.stat().st_size
    except OSError as exc:
        raise ValueError(f'{path}: cannot read .bts wind file: {exc.strerror or exc}') from exc
    if len(head) < _BTS_HEADER.size:
        raise ValueError(f'{path}: too short for a TurbSim .bts header ({size} bytes)')
    (ident, nz, ny, n_tower, nt, dz, dy, dt, _u_hub, z_hub, z_bottom,
     u_slope, u_offset, _vs, _vo, _ws, _wo, n_char) = _BTS_HEADER.unpack(head)
    if ident not in (7, 8):
        raise ValueError(f'{path}: not a TurbSim .bts file (file ID {ident}, expected 7 '
                         'periodic or 8 non-periodic)')
    if nz < 1 or ny < 1 or n_tower < 0 or nt < 1 or n_char < 0:
        raise ValueError(f'{path}: bad .bts header: nz={nz}, ny={ny}, n_tower={n_tower}, '
                         f'nt={nt}, description length {n_char}')
    values = (dz, dy, dt, z_hub, z_bottom, u_slope, u_offset)
    if not all(math.isfinite(v) for v in values) or not dt > 0.0 or u_slope == 0.0:
        raise ValueError(f'{path}: bad .bts header: dt={dt:g} must be > 0 and the u '
                         f'scaling {u_slope:g} non-zero and finite')
    per_step = 3 * (ny * nz + n_tower)
    data_offset = _BTS_HEADER.size + n_char
    expected = data_offset + 2 * per_step * nt
    if size != expected:
        raise ValueError(f'{path}: {size} bytes, expected {expected} for a {ny} x {nz} '
                         f'grid, {n_tower} tower points and {nt} time steps (truncated or '
                         'not a .bts file)')
    # Grid: y_j = (j - (ny - 1)/2) dy, z_i = z_bottom + i dz; nearest point to (0, z_hub).
    iy = (ny - 1) // 2
    iz = min(range(nz), key=lambda i: (abs(z_bottom + i * dz - z_hub), i))
    raw = np.memmap(path, dtype='<i2', mode='r', offset=data_offset, shape=(nt, per_step))
    u = (raw[:, 3 * (iy + ny * iz)].astype(float) - u_offset) / u_slope
    rotor_speeds, disk_points = None, 0
    if rotor_radius is not None:
        ys = (np.arange(ny) - (ny - 1) / 2) * dy
        zs = z_bottom + np.arange(nz) * dz - z_hub
        inside = [3 * (j + ny * i) for i in range(nz) for j in range(ny)
                  if ys[j] ** 2 + zs[i] ** 2 <= rotor_radius ** 2]
        if not inside:
            raise ValueError(f'{path}: no grid point lies within the rotor radius '
                             f'{rotor_radius:g} m of the hub (dy = {dy:g} m, dz = {dz:g} m); '
                             'use a finer grid or wind.plant_wind: hub_point')
        columns = (raw[:, inside].astype(float) - u_offset) / u_slope
        disk = columns.mean(axis=1)
        if np.any(disk < 0.0):
            k = int(np.argmax(disk < 0.0))
            raise ValueError(f'{path}: disk-mean u = {disk[k]:g} m/s at sample {k} is '
                             'negative')
        rotor_speeds, disk_points = tuple(disk.tolist()), len(inside)
    del raw
    # dt is single precision in the file; take the shortest decimal that rounds to it.
    dt = float(np.format_float_positional(np.float32(dt), unique=True))
    if np.any(u < 0.0):
        k = int(np.argmax(u < 0.0))
        raise ValueError(f'{path}: hub-point u = {u[k]:g} m/s at t = {k * dt:g} s is '
                         'negative')
    return {'times': tuple(k * dt for k in range(nt)), 'speeds': tuple(u.tolist()),
            'hub_y': (iy - (ny - 1) / 2) * dy, 'hub_z': z_bottom + iz * dz,
            'hub_height': z_hub, 'rotor_speeds': rotor_speeds, 'disk_points': disk_points}


#: Profile classes by name.
PROFILES = {cls.name: cls for cls in (ConstantWind, StepWind, RampWind, SinusoidWind, CsvWind,
                                      TurbulentWind, ExtremeOperatingGust, HhWind, BtsWind)}


def make_profile(name, mapping, rotor_radius=None):
    """Build the wind profile `name` from its parameters.

    Parameters
    ----------
    name : str
        One of :data:`PROFILES`: ``constant``, ``step``, ``ramp``,
        ``sinusoid``, ``csv``, ``turbulence``, ``eog``, ``hh``, ``bts``.
    mapping : mapping
        Exactly the parameters of that profile (see the module table).
    rotor_radius : float, optional
        The turbine's rotor radius R [m] (``turbine.rotor_radius``): ``turbulence`` and
        ``bts`` then also give the rotor-effective wind (``profile.rotor_effective(t)``).

    Returns
    -------
    callable
        ``profile(t) -> float`` [m/s].

    Raises
    ------
    ValueError
        For an unknown profile name (the message lists the known ones),
        unknown or missing parameters, non-numbers or negative wind speeds.

    """
    try:
        cls = PROFILES[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown wind profile {name!r}; known profiles are: "
                         f"{', '.join(PROFILES)}") from None
    return cls.from_parameters(mapping, rotor_radius=rotor_radius)

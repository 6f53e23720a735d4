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
==========  ==================================================  =====================

The paper's profiles are ``sinusoid`` with (mean, amplitude, frequency) =
(7, 4, 0.1) for Region II and (18, 7, 0.1) for Region III.  No profile may
produce a negative wind speed.

"""

import bisect
import math
from dataclasses import dataclass, fields
from pathlib import Path

__all__ = ['ConstantWind', 'StepWind', 'RampWind', 'SinusoidWind', 'CsvWind',
           'PROFILES', 'make_profile']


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


def _check_keys(cls, mapping):
    """Raise ValueError for unknown or missing keys of ``cls``'s parameters."""
    if not hasattr(mapping, 'keys'):
        raise ValueError(f'{cls.name} wind profile parameters must be a mapping, '
                         f'got {type(mapping).__name__}')
    known = tuple(f.name for f in fields(cls))
    unknown = sorted(str(k) for k in mapping if k not in known)
    if unknown:
        raise ValueError(f"unknown parameter(s) {', '.join(unknown)} for the '{cls.name}' "
                         f"wind profile; its parameters are: {', '.join(known)}")
    missing = [k for k in known if k not in mapping]
    if missing:
        raise ValueError(f"missing parameter(s) {', '.join(missing)} for the '{cls.name}' "
                         f"wind profile; its parameters are: {', '.join(known)}")


class _Profile:
    """Common constructor from a parameter mapping."""

    name = ''

    @classmethod
    def from_parameters(cls, mapping):
        """Build the profile from a mapping holding exactly its parameters.

        Raises
        ------
        ValueError
            For unknown or missing keys, non-numbers and negative speeds.

        """
        _check_keys(cls, mapping)
        return cls(**{f.name: mapping[f.name] for f in fields(cls)})


@dataclass(frozen=True)
class ConstantWind(_Profile):
    """Constant wind v_w(t) = speed [m/s]."""

    speed: float
    name = 'constant'

    def __post_init__(self):
        object.__setattr__(self, 'speed', _speed(self.name, 'speed', self.speed))

    def __call__(self, t):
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

    def __post_init__(self):
        if not isinstance(self.file, (str, Path)) or not str(self.file):
            raise ValueError(f'csv.file = {self.file!r} is invalid: must name a CSV file')
        times, speeds = _read_csv(Path(self.file))
        object.__setattr__(self, 'file', str(self.file))
        object.__setattr__(self, 'times', times)
        object.__setattr__(self, 'speeds', speeds)

    def __call__(self, t):
        times, speeds = self.times, self.speeds
        if t <= times[0]:
            return speeds[0]
        if t >= times[-1]:
            return speeds[-1]
        i = bisect.bisect_right(times, t)
        t0, t1 = times[i - 1], times[i]
        return speeds[i - 1] + (t - t0) / (t1 - t0) * (speeds[i] - speeds[i - 1])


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
    times, speeds = [], []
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


#: Profile classes by name.
PROFILES = {cls.name: cls for cls in (ConstantWind, StepWind, RampWind, SinusoidWind, CsvWind)}


def make_profile(name, mapping):
    """Build the wind profile `name` from its parameters.

    Parameters
    ----------
    name : str
        One of :data:`PROFILES`: ``constant``, ``step``, ``ramp``,
        ``sinusoid``, ``csv``.
    mapping : mapping
        Exactly the parameters of that profile (see the module table).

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
    return cls.from_parameters(mapping)

r"""Nacelle anemometer: the wind a turbine measures behind its own rotor.

A cup anemometer on the nacelle roof sits in the rotor's near wake, moves with the tower top,
lags the wind (cup inertia) and is read at a finite rate with noise.  This module turns the
plant's wind into that reading, ROS-free.  The model, its sources and its defaults are in
docs/wind_measurement.md; in order:

1. **Relative wind.**  The sensor moves with the nacelle, so it sees the relative wind
   v_w^r = v_w - d(xi)/dt of eq. (14) (the caller passes it).
2. **Wake deficit (actuator disc).**  Momentum theory for an actuator disc with axial
   induction factor a gives the power and thrust coefficients C_P = 4a(1-a)^2 and
   C_T = 4a(1-a).  On the axis of a uniformly loaded disc, the vortex-cylinder model gives
   the axial velocity a distance x downstream of the rotor plane (Medici et al. 2011, Wind
   Energy 14:691-697, their eq. for the upstream side, x < 0; Branlard 2017, *Wind Turbine
   Aerodynamics and Vorticity-Based Methods*, Springer, ch. 17):

   .. math::

       v_{nacelle} = v_w^r \left(1 - k(x)\, a\right), \qquad
       k(x) = 1 + \frac{x}{\sqrt{R^2 + x^2}},

   k = 1 in the rotor plane, 2 in the far wake.  The induction comes from the rotor's
   operating point (lambda of eq. 4 and theta): with ``induction_from: power_coefficient``
   (default) a solves C_P(lambda, theta) = 4a(1-a)^2 with C_P of eq. (3), i.e. the momentum
   thrust C_T = 4a(1-a) that goes with the rotor's power; with ``induction_from:
   thrust_coefficient`` a solves C_t = 4a(1-a) with the C_t = C_p / lambda of eq. (6).
   Eq. (6) is the torque coefficient of a real rotor (0.06 at the optimum, where momentum
   theory has 0.73 for the same power), so that choice gives a deficit of 1.6 %, against
   26 % with the default; docs/wind_measurement.md compares them.  C_P <= 0 gives a = 0;
   C_T >= 1 gives a = 1/2 (momentum theory's end; no Glauert correction).
3. **Cup lag.**  A cup anemometer is a first-order system in distance: its time constant is
   its distance constant l_0 over the wind speed, tau = l_0 / v (Kristensen & Frost Hansen
   2002, Risø-R-1320).  Over one control period T, with the waked wind u held,
   y(t + T) = u + (y(t) - u) exp(-T / tau(u)), tau(u) = l_0 / max(u, min_speed).
4. **Sampling and noise.**  The lagged value is read every 1 / ``sample_rate`` s (a whole
   number of control periods), a seeded Gaussian error of standard deviation ``noise_std``
   is added, and the reading is held until the next sample (zero-order hold).  A reading
   below 0 m/s is set to 0 (a cup does not turn backwards).

A step is one call of the compiled kernel ``_anemometer_step`` (numba, see
:mod:`vswt_common.jit`) on the sensor's float64 buffer; the reading error is drawn in
Python from the seeded ``numpy.random.default_rng`` (the same stream as before), only at
sample instants.

The sensor value at step k depends on the waked wind of the steps before it (its lag state
at t_k); at step 0 the sensor is settled at the first waked wind.
"""

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from vswt_common.jit import kernel
from vswt_common.parameters import param

from .aero import MIN_RELATIVE_WIND, power_coefficient_scalar

__all__ = ['AnemometerParameters', 'NacelleAnemometer', 'INDUCTION_SOURCES',
           'induction_from_power', 'induction_from_thrust', 'wake_factor',
           'load_anemometer_parameters']

#: Values of ``induction_from``.
INDUCTION_SOURCES = ('power_coefficient', 'thrust_coefficient')

_BETZ_POWER = 16.0 / 27.0


@dataclass(frozen=True)
class AnemometerParameters:
    """Parameters of the nacelle anemometer (values: config/wind_measurement.yaml).

    Each field is a ROS parameter ``anemometer.<field>`` of the ``anemometer`` node, its
    doc, unit and range given by :func:`~vswt_common.parameters.param` (the one
    definition); all are required, so the file is their only source. Read them with
    :func:`load_anemometer_parameters`, which checks them as the launcher does.
    """

    PARAM_PREFIX: ClassVar[str] = 'anemometer.'

    distance_downstream: float = param(
        None, 'x, distance of the cups behind the rotor plane (wake deficit k(x) a v, '
        'k = 1 + x / sqrt(R^2 + x^2))', unit='m', minimum=0.0, kind='float')
    induction_from: str = param(
        None, 'rotor coefficient that sets the axial induction a: eq. (3) C_P = 4a(1-a)^2, '
        'or eq. (6) C_t = 4a(1-a)', choices=INDUCTION_SOURCES, kind='str')
    distance_constant: float = param(
        None, 'cup distance constant l_0: lag time constant tau = l_0 / v', unit='m',
        minimum=0.0, exclusive_minimum=True, kind='float')
    min_speed: float = param(
        None, 'speed below which tau stays l_0 / min_speed', unit='m/s', minimum=0.0,
        exclusive_minimum=True, kind='float')
    noise_std: float = param(
        None, 'standard deviation of the Gaussian reading error', unit='m/s', minimum=0.0,
        kind='float')
    sample_rate: float = param(
        None, 'readings per second, held in between (1 / sample_rate a whole number of '
        'control periods)', unit='Hz', minimum=0.0, exclusive_minimum=True, kind='float')
    seed: int = param(
        None, 'seed of numpy.random.default_rng for the reading error', minimum=0, kind='int')


def load_anemometer_parameters(path=None, overrides=None):
    """Read :class:`AnemometerParameters` from config/wind_measurement.yaml.

    Parameters
    ----------
    path : str or os.PathLike, optional
        The parameter file (default: the repository's or the installed one).
    overrides : mapping, optional
        Values that replace the file's, by field name.

    Raises
    ------
    vswt_common.config.ConfigError
        A value is missing, unknown or out of range: one line naming the file, the key and
        the allowed range, as the launcher says it.

    """
    from vswt_common.wind_measurement import load_settings
    return load_settings(AnemometerParameters, 'anemometer', path, overrides)


def induction_from_power(power_coefficient_value):
    """Axial induction a with 4a(1-a)^2 = C_P on 0 <= a <= 1/3 (actuator disc).

    Parameters
    ----------
    power_coefficient_value : float
        C_P [-]; <= 0 gives 0, >= 16/27 (Betz) gives 1/3.

    Returns
    -------
    float
        a [-].

    """
    return _induction_from_power(float(power_coefficient_value), _SQUARE)


def induction_from_thrust(thrust_coefficient_value):
    """Axial induction a = (1 - sqrt(1 - C_T)) / 2, the root of C_T = 4a(1-a) below 1/2.

    Parameters
    ----------
    thrust_coefficient_value : float
        C_T [-]; <= 0 gives 0, >= 1 gives 1/2.

    Returns
    -------
    float
        a [-].

    """
    return _induction_from_thrust(float(thrust_coefficient_value))


#: The exponent 2 of (1 - a)^2, an argument of the kernels so that they call pow at run
#: time, as CPython's ``**`` does (a constant exponent would become a multiplication).
_SQUARE = 2.0


@kernel(inline='always')
def _induction_from_power(cp, square):
    """Kernel of :func:`induction_from_power` (``square`` = 2.0, see _SQUARE)."""
    if not cp > 0.0:
        return 0.0
    if cp >= _BETZ_POWER:
        return 1.0 / 3.0
    lo, hi = 0.0, 1.0 / 3.0            # 4a(1-a)^2 increases on [0, 1/3]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if 4.0 * mid * (1.0 - mid) ** square < cp:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@kernel(inline='always')
def _induction_from_thrust(ct):
    """Kernel of :func:`induction_from_thrust`."""
    if not ct > 0.0:
        return 0.0
    if ct >= 1.0:
        return 0.5
    return 0.5 * (1.0 - math.sqrt(1.0 - ct))


# The sensor's float64 buffer, one array handed to the kernel: the parameters (built once
# by NacelleAnemometer), then the state: lag state, last reading, started flag.
(_RADIUS, _WAKE, _FROM_THRUST, _DISTANCE_CONSTANT, _MIN_SPEED, _PERIOD, _MIN_WIND,
 _EXPONENT) = range(8)
_PARAMS_SIZE = 8
_LAGGED, _READING, _STARTED = _PARAMS_SIZE, _PARAMS_SIZE + 1, _PARAMS_SIZE + 2
_BUFFER_SIZE = _PARAMS_SIZE + 3


@kernel(inline='always')
def _induction(prm, relative_wind, rotor_speed, pitch_deg):
    """Axial induction a at this operating point (NacelleAnemometer.induction)."""
    v = relative_wind
    if not v > prm[_MIN_WIND]:
        return 0.0
    lam = rotor_speed * prm[_RADIUS] / v                                     # eq. (4)
    if prm[_FROM_THRUST] == 0.0:
        return _induction_from_power(power_coefficient_scalar(lam, pitch_deg), prm[_EXPONENT])
    if not lam > 0.0:
        return 0.0
    return _induction_from_thrust(power_coefficient_scalar(lam, pitch_deg) / lam)  # eq. (6)


@kernel(inline='always')
def _waked_wind(prm, relative_wind, rotor_speed, pitch_deg):
    """v_w^r (1 - k a), floored at 0 (NacelleAnemometer.waked_wind)."""
    a = _induction(prm, relative_wind, rotor_speed, pitch_deg)
    u = relative_wind * (1.0 - prm[_WAKE] * a)
    return 0.0 if u < 0.0 else u         # max(u, 0.0), as Python's max


@kernel(inline='always')
def _time_constant(prm, speed):
    """tau = l_0 / max(speed, min_speed) (NacelleAnemometer.time_constant)."""
    floor = prm[_MIN_SPEED]
    return prm[_DISTANCE_CONSTANT] / (floor if floor > speed else speed)


@kernel
def _anemometer_step(buf, relative_wind, rotor_speed, pitch_deg, sample, noise):
    """One control period of the sensor in place; return the reading (NacelleAnemometer.step).

    ``buf`` is the sensor's buffer (layout above); ``sample``: this step is a sample
    instant, read the lag state plus ``noise``.
    """
    u = _waked_wind(buf[:_PARAMS_SIZE], relative_wind, rotor_speed, pitch_deg)
    if buf[_STARTED] == 0.0:
        buf[_LAGGED] = u                  # settled at the start
        buf[_STARTED] = 1.0
    if sample:
        r = buf[_LAGGED] + noise
        buf[_READING] = 0.0 if r < 0.0 else r
    decay = math.exp(-buf[_PERIOD] / _time_constant(buf[:_PARAMS_SIZE], u))
    buf[_LAGGED] = u + (buf[_LAGGED] - u) * decay
    return buf[_READING]


def wake_factor(distance_downstream, rotor_radius):
    """k(x) = 1 + x / sqrt(R^2 + x^2): the deficit on a uniform disc's axis is k a v.

    Parameters
    ----------
    distance_downstream : float
        x [m] behind the rotor plane.
    rotor_radius : float
        R [m].

    Returns
    -------
    float
        k [-], 1 at the rotor plane, -> 2 far downstream.

    """
    x = float(distance_downstream)
    return 1.0 + x / math.hypot(rotor_radius, x)


#: The kernel of :meth:`NacelleAnemometer.step` on :attr:`NacelleAnemometer.buffer` (the
#: core engine's compiled loop calls it as the sensor does).
anemometer_step = _anemometer_step


class NacelleAnemometer:
    """The nacelle anemometer, stepped once per control period.

    Parameters
    ----------
    anemometer : AnemometerParameters
    turbine : TurbineParameters
        Supplies R (eqs 3-6).
    period : float
        Control period T [s]; 1 / sample_rate must be a whole multiple of it.

    Attributes
    ----------
    wake_factor : float
        k(x) of the module notes.
    every : int
        Control periods per reading.
    lagged : float or None
        The cup's lag state y at the current step [m/s] (None before the first step).
    reading : float
        The last published reading [m/s].

    """

    def __init__(self, anemometer, turbine, period):
        if not period > 0.0:
            raise ValueError(f'period = {period!r} must be > 0 [s]')
        self.params = anemometer
        self.turbine = turbine
        self.period = float(period)
        ratio = 1.0 / (anemometer.sample_rate * self.period)
        every = int(round(ratio))
        if every < 1 or abs(every - ratio) > 1e-9 * ratio:
            raise ValueError(f'anemometer.sample_rate = {anemometer.sample_rate:g} Hz is '
                             f'invalid: 1 / sample_rate must be a whole number of control '
                             f'periods ({self.period:g} s); use e.g. '
                             f'{1.0 / (max(every, 1) * self.period):g} Hz')
        self.every = every
        self.wake_factor = wake_factor(anemometer.distance_downstream, turbine.rotor_radius)
        self._rng = np.random.default_rng(anemometer.seed)
        self._noise_std = float(anemometer.noise_std)
        self._buf = np.zeros(_BUFFER_SIZE)
        self._params = prm = self._buf[:_PARAMS_SIZE]
        prm[_RADIUS], prm[_WAKE] = turbine.rotor_radius, self.wake_factor
        prm[_FROM_THRUST] = anemometer.induction_from != 'power_coefficient'
        prm[_DISTANCE_CONSTANT] = anemometer.distance_constant
        prm[_MIN_SPEED], prm[_PERIOD] = anemometer.min_speed, self.period
        prm[_MIN_WIND], prm[_EXPONENT] = MIN_RELATIVE_WIND, _SQUARE
        self._steps = 0

    @property
    def buffer(self) -> np.ndarray:
        """Buffer :func:`anemometer_step` advances in place: the sensor's own, not a copy."""
        return self._buf

    @property
    def steps_taken(self) -> int:
        """Steps taken so far (a step whose count is a multiple of :attr:`every` samples)."""
        return self._steps

    @steps_taken.setter
    def steps_taken(self, value: int) -> None:
        self._steps = int(value)

    def noise_of_samples(self, count: int) -> np.ndarray:
        """Draw the noise of the next ``count`` samples, as :meth:`step` draws it one by one.

        Zeros, and nothing drawn, without noise (``noise_std: 0``).
        """
        if self._noise_std > 0.0:
            return np.asarray(self._rng.normal(0.0, self._noise_std, size=count), dtype=float)
        return np.zeros(count)

    @property
    def lagged(self):
        """The cup's lag state y at the current step [m/s] (None before the first step)."""
        return float(self._buf[_LAGGED]) if self._buf[_STARTED] else None

    @lagged.setter
    def lagged(self, value):
        self._buf[_STARTED] = value is not None
        self._buf[_LAGGED] = 0.0 if value is None else float(value)

    @property
    def reading(self):
        """The last published reading [m/s]."""
        return float(self._buf[_READING])

    @reading.setter
    def reading(self, value):
        self._buf[_READING] = float(value)

    def induction(self, relative_wind, rotor_speed, pitch_deg):
        """Axial induction a at this operating point (module notes, step 2)."""
        return _induction(self._params, float(relative_wind), float(rotor_speed),
                          float(pitch_deg))

    def waked_wind(self, relative_wind, rotor_speed, pitch_deg):
        """Return the wind at the cups, v_w^r (1 - k a) [m/s], before lag, sampling, noise.

        Parameters
        ----------
        relative_wind : float
            v_w^r = v_w - d(xi)/dt [m/s], eq. (14).
        rotor_speed : float
            omega_r [rad/s].
        pitch_deg : float
            theta [deg].

        """
        return _waked_wind(self._params, float(relative_wind), float(rotor_speed),
                           float(pitch_deg))

    def time_constant(self, speed):
        """tau = l_0 / max(speed, min_speed) [s]."""
        return _time_constant(self._params, float(speed))

    def step(self, relative_wind, rotor_speed, pitch_deg):
        """Advance one control period and return the reading at this step [m/s].

        The reading is the lag state at this step (plus noise) if this step is a sample
        instant, else the previous reading; the lag then advances over the period with
        this step's waked wind held.
        """
        sample = self._steps % self.every == 0
        noise = (float(self._rng.normal(0.0, self._noise_std))
                 if sample and self._noise_std > 0.0 else 0.0)
        reading = _anemometer_step(self._buf, float(relative_wind), float(rotor_speed),
                                   float(pitch_deg), sample, noise)
        self._steps += 1
        return reading

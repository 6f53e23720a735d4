"""The PI pitch comparator (85): law, limits and anti-windup, sign and unit of its gains."""

import math

import numpy as np
import pytest

from vswt_controller.pi import KI_PAPER, KP_PAPER, PiController, PiParameters
from vswt_controller.qft import LtiFilter
from vswt_plant.aero import aerodynamic_torque
from vswt_plant.integrate import PlantSimulator
from vswt_plant.model import TurbineModel

T = 0.01
NEG = 'reference_minus_measured'


def test_printed_gains_are_the_defaults():
    p = PiParameters()
    assert (p.kp, p.ki) == (KP_PAPER, KI_PAPER) == (-1.024, -1.01)
    assert p.error == 'measured_minus_reference'     # e1 = omega_r - omega_rated, eq. (85)
    assert p.output_units == 'deg' and p.error_side == 'rotor'


def test_law_inside_the_limits(params):
    """theta_k = K_p e_k + K_i T sum_{j<k} e_j while 0 < theta < 25 deg."""
    c = PiController(params, T, PiParameters(error=NEG))
    rng = np.random.default_rng(3)
    speeds = params.rated_rotor_speed + 0.5 + 0.1 * rng.uniform(-1.0, 1.0, 300)   # overspeed
    integral = 0.0
    for w in speeds:
        e = params.rated_rotor_speed - w
        want = -1.024 * e + -1.01 * integral
        assert 0.0 < want < 25.0
        assert c.pitch_demand(w) == pytest.approx(want, rel=1e-12)
        integral += T * e
    assert c.integral == pytest.approx(integral, rel=1e-12)


@pytest.mark.parametrize('units, scale', [('deg', 1.0), ('rad', 180.0 / math.pi)])
def test_rad_output_is_scaled_to_degrees(params, units, scale):
    c = PiController(params, T, PiParameters(error=NEG, output_units=units))
    w = params.rated_rotor_speed + 0.003
    assert c.pitch_demand(w) == pytest.approx(1.024 * 0.003 * scale, rel=1e-9)


@pytest.mark.parametrize('anti_windup', ['clamp', 'none'])
def test_equals_the_scipy_filter_of_kp_plus_ki_over_s(params, anti_windup):
    """The PI is the LTI filter (K_p s + K_i)/s: same realisation, same clamping."""
    c = PiController(params, T, PiParameters(error=NEG, anti_windup=anti_windup))
    f = LtiFilter([-1.024, -1.01], [1.0, 0.0], T, lower=0.0, upper=25.0,
                  anti_windup=anti_windup)
    rng = np.random.default_rng(5)
    t = np.arange(6000) * T
    speeds = 1.26 + 3.0 * np.sin(0.05 * t) + 0.1 * rng.standard_normal(t.size)
    a = np.array([c.pitch_demand(w) for w in speeds])
    b = np.array([f.step(1.26 - w) for w in speeds])
    assert np.any(a == 25.0) and np.any(a == 0.0) and np.any((a > 0) & (a < 25))
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)


def test_saturation_and_anti_windup(params):
    clamp = PiController(params, T, PiParameters(error=NEG, anti_windup='clamp'))
    free = PiController(params, T, PiParameters(error=NEG, anti_windup='none'))
    over = params.rated_rotor_speed + 1.0
    for _ in range(6000):                 # 60 s of a 1 rad/s overspeed
        for c in (clamp, free):
            assert params.min_pitch_deg <= c.pitch_demand(over) <= params.max_pitch_deg
    assert clamp.saturated and free.saturated
    assert free.integral == pytest.approx(-60.0, rel=1e-9)       # wound up
    assert clamp.integral > -25.0                                # held near the limit
    # the speed drops just below rated: the clamped law leaves 25 deg at once, the wound
    # up one stays there until its integral has unwound
    under = params.rated_rotor_speed - 0.01
    assert clamp.pitch_demand(under) < params.max_pitch_deg
    steps = 0
    while free.pitch_demand(under) >= params.max_pitch_deg:
        steps += 1
    assert steps * T > 100.0


def test_parameters_validate(params):
    with pytest.raises(ValueError, match='error'):
        PiParameters(error='minus')
    with pytest.raises(ValueError, match='kp'):
        PiParameters(kp=float('nan'))
    with pytest.raises(ValueError, match='unknown'):
        PiParameters.from_mapping({'kd': 1.0})
    with pytest.raises(ValueError, match='period'):
        PiController(params, 0.0)


def test_more_pitch_means_less_torque_over_region3(params):
    """Sign evidence: dT_r/dtheta < 0 at the rated speed for every Region III wind and pitch."""
    for v in np.linspace(10.75, 25.0, 30):
        th = np.linspace(0.0, 25.0, 101)
        tr = aerodynamic_torque(params.rated_rotor_speed, v, th, params.rotor_radius,
                                params.air_density, params.min_rotor_speed_for_aero)
        assert np.all(np.diff(tr) < 0.0), v


def test_signs_of_e1_with_the_printed_gains(params):
    """An overspeed: e1 = omega_r - omega_rated lowers theta_ref, its negative raises it."""
    over = params.rated_rotor_speed + 0.1
    lit = PiController(params, T, PiParameters())
    assert lit.pitch_demand(over) == params.min_pitch_deg          # -0.1024 deg, clipped
    assert lit.last_unsaturated_deg == pytest.approx(-0.1024)
    cor = PiController(params, T, PiParameters(error=NEG))
    assert cor.pitch_demand(over) == pytest.approx(0.1024)
    assert PiController(params, T).step(over)[1] == pytest.approx(40680.17, abs=0.01)


def test_holdable_wind_range(params):
    """At 1.26 rad/s the rated torque is reachable within 0-25 deg for 10.75-21.0 m/s only."""
    from vswt_plant.model import holdable_wind_range
    lo, hi = holdable_wind_range(params)
    assert lo == pytest.approx(10.75, abs=0.01)
    assert hi == pytest.approx(21.0, abs=0.02)
    model = TurbineModel(params)
    for v in (lo + 0.01, 18.0, hi - 0.01):
        x, _ = model.steady_state(v, pitch_deg=None)
        assert params.min_pitch_deg <= x[5] <= params.max_pitch_deg
    for v in (lo - 0.05, hi + 0.05):
        with pytest.raises(ValueError, match='no pitch'):
            model.steady_state(v, pitch_deg=None)


def _closed_loop(params, pi, horizon=60.0):
    """Region III of the paper, in process: wind 7 sin(0.1 t) + 18, x0 = [1.26, 0, ...]."""
    sim = PlantSimulator(TurbineModel(params), [1.26, 0, 0, 0, 0, 0, 0, 0])
    c = PiController(params, T, pi)
    n = int(round(horizon / T))
    speeds = np.empty(n)
    for k in range(n):
        v = 7 * math.sin(0.1 * k * T) + 18
        speeds[k] = sim.state[0]
        sim.advance(c.step(speeds[k]), v, T)
    return speeds


@pytest.mark.slow
def test_closed_loop_sign_and_unit(params):
    """Both signs and both units in process, on the paper's Region III scenario.

    The printed sign runs away in either unit; the negative-feedback sign read in degrees is
    too slow to hold the speed; read in radians it holds it (the wind above 21 m/s, where no
    pitch within 25 deg can, excepted).
    """
    for units in ('deg', 'rad'):
        w = _closed_loop(params, PiParameters(output_units=units))
        assert w.max() > 2.5                                        # runaway
    w_deg = _closed_loop(params, PiParameters(error=NEG, output_units='deg'))
    w_rad = _closed_loop(params, PiParameters(error=NEG, output_units='rad'))
    assert w_deg.max() > 2.5
    assert w_rad.max() < 1.9
    assert np.sqrt(np.mean((w_rad - 1.26) ** 2)) < np.sqrt(np.mean((w_deg - 1.26) ** 2)) / 2

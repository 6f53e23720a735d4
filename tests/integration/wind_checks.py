"""The wind a run recorded, against the wind its scenario or manifest names (no ROS).

Importable by the test modules (``from wind_checks import ...``). A turbulent run's
``/truth/wind`` is the IEC NTM series of :class:`vswt_wind.profiles.TurbulentWind`
generated from the mean speed, class and seed its case names: the test regenerates that
series in process and compares the recorded values with it bit for bit, so a wrong seed,
a wrong mean speed or a wind that is not turbulent at all fails. The regenerated
record's mean is the named mean speed (the synthesis makes it so); a short run's own mean
is not (a 20 s stretch of turbulence at 14 m/s may average 12 or 16 m/s).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[2]
TURBULENT = ROOT / 'config' / 'scenarios' / 'turbulent.yaml'


def recorded_wind(bag_dir, topic: str = '/truth/wind',
                  field: str = 'hub_wind_speed') -> tuple[np.ndarray, np.ndarray]:
    """Return (header stamps [ns], wind speed [m/s]) of ``topic``'s ``field`` in the bag.

    ``/truth/wind``'s ``hub_wind_speed`` is the hub point's wind, the profile's own series;
    its ``wind_speed`` the wind the plant feels (rotor-effective by default).
    """
    from vswt_analysis.series import load_series
    series = load_series(bag_dir, {topic: {field: 1}})[topic]
    return np.asarray(series.stamps, dtype=np.int64), np.asarray(series.values[field])


def turbulent_profile(mean_speed: float, seed: int, turbulence_class: str = 'B'):
    """Return the turbulent scenario's wind profile with ``mean_speed``, ``seed`` and class."""
    from vswt_wind.profiles import make_profile
    data = yaml.safe_load(TURBULENT.read_text())
    mapping = dict(data['wind']['ros__parameters']['turbulence'])
    mapping.update(mean_speed=float(mean_speed), seed=int(seed),
                   turbulence_class=turbulence_class)
    return make_profile('turbulence', mapping)


def expected_wind(stamps_ns, mean_speed: float, seed: int, turbulence_class: str = 'B'):
    """Return v_w at each stamp as the wind node computes it (``profile(stamp * 1e-9)``)."""
    profile = turbulent_profile(mean_speed, seed, turbulence_class)
    return np.array([float(profile(int(s) * 1e-9)) for s in stamps_ns])


def assert_seeded_turbulence(bag_dir, mean_speed: float, seed: int,
                             turbulence_class: str = 'B', what: str = '') -> np.ndarray:
    """Assert the bag's ``/truth/wind`` hub point is the NTM series of ``mean_speed``, ``seed``.

    Returns the recorded speeds. Also checks that the regenerated record has the mean
    speed named (over its whole duration) and that the neighbouring seed's series would
    not have passed (the comparison tells seeds apart).
    """
    stamps, speeds = recorded_wind(bag_dir)
    assert stamps.size > 0, f'{what}: no /truth/wind in {bag_dir}'
    want = expected_wind(stamps, mean_speed, seed, turbulence_class)
    bad = np.flatnonzero(speeds != want)
    assert bad.size == 0, (f'{what}: /truth/wind is not the {mean_speed:g} m/s, seed {seed} '
                           f'turbulence at {bad.size} of {stamps.size} steps (first at '
                           f't = {stamps[bad[0]] * 1e-9:g} s: {speeds[bad[0]]!r} against '
                           f'{want[bad[0]]!r})')
    record = turbulent_profile(mean_speed, seed, turbulence_class).samples
    assert abs(float(np.mean(record)) - mean_speed) < 1e-9 * mean_speed, what
    other = expected_wind(stamps, mean_speed, seed + 1, turbulence_class)
    assert np.max(np.abs(other - speeds)) > 0.1, f'{what}: seed {seed + 1} gives the same wind'
    return speeds


def in_process_measurements(mean_speed: float, seed: int, horizon_s: float,
                            period_ns: int = 10_000_000) -> dict[str, np.ndarray]:
    """Run tools/wind_measurement_study.py's loop on the turbulent scenario's wind, ROS-free.

    The plant of config/turbine.yaml from the turbulent scenario's initial state under the
    corrected PI law of eq. (85) (the study's law above the rated wind), with the wind-speed
    estimator and the nacelle anemometer of config/wind_measurement.yaml beside the loop,
    never fed back: the study's figures of docs/wind_measurement.md, for this wind and
    horizon. Returns ``time`` [s], the true wind ``v`` and the two measurements
    ``estimator`` and ``anemometer`` [m/s], one value per step. The wind is sampled at
    ``stamp * 1e-9`` as the wind node samples it, so ``v`` is the graph's /truth/wind.
    """
    period_s = period_ns * 1e-9
    from vswt_common.turbine import load_turbine_parameters
    from vswt_controller.pi import PiController, PiParameters
    from vswt_observers.wind_estimator import WindSpeedEstimator, load_wind_estimator_parameters
    from vswt_plant.anemometer import NacelleAnemometer, load_anemometer_parameters
    from vswt_plant.integrate import PlantSimulator
    from vswt_plant.model import TurbineModel
    params = load_turbine_parameters()
    scenario = yaml.safe_load(TURBULENT.read_text())
    pi_file = ROOT / 'config' / 'variants' / 'corrected' / 'pi.yaml'
    law = PiController(params, period_s, PiParameters.from_mapping(
        yaml.safe_load(pi_file.read_text())['pi']['ros__parameters']))
    sim = PlantSimulator(TurbineModel(params),
                         scenario['plant']['ros__parameters']['initial_state'])
    estimator = WindSpeedEstimator(load_wind_estimator_parameters(), params, period_s)
    anemometer = NacelleAnemometer(load_anemometer_parameters(), params, period_s)
    wind = turbulent_profile(mean_speed, seed)
    n = int(round(horizon_s / period_s))
    out = np.empty((n, 4))
    u = None
    for k in range(n):
        t = k * period_ns * 1e-9
        x = sim.state
        v = float(wind(t))
        v_hat = estimator.step(x[0]) if u is None else estimator.step(x[0], *u)
        reading = anemometer.step(v - float(x[4]), x[0], x[5])    # relative wind, eq. (14)
        u = tuple(float(c) for c in law.step(float(x[0])))
        out[k] = t, v, v_hat, reading
        sim.advance(u, v, period_s)
    return dict(zip(('time', 'v', 'estimator', 'anemometer'), out.T, strict=False))


def assert_wind_is_the_anemometers(bag_dir, period_s: float = 0.01,
                                   what: str = '') -> np.ndarray:
    """Assert the bag's /wind is the nacelle anemometer's reading of its /truth/plant_state.

    The ROS-free :class:`vswt_plant.anemometer.NacelleAnemometer` of
    config/wind_measurement.yaml, stepped with each recorded state's relative wind, rotor
    speed and pitch (what the anemometer node reads for step t_k), must give the recorded
    /wind bit for bit. ``period_s`` is the run's control period (the scenario's
    ``control_period``). Returns the readings.
    """
    from vswt_analysis.series import load_series
    from vswt_common.turbine import load_turbine_parameters
    from vswt_plant.anemometer import NacelleAnemometer, load_anemometer_parameters
    fields = {'relative_wind_speed': 1, 'rotor_speed': 1, 'pitch_deg': 1}
    series = load_series(bag_dir, {'/truth/plant_state': fields, '/wind': {'wind_speed': 1}})
    state, wind = series['/truth/plant_state'], series['/wind']
    sensor = NacelleAnemometer(load_anemometer_parameters(), load_turbine_parameters(),
                               period_s)
    n = min(len(state.stamps), len(wind.stamps))
    np.testing.assert_array_equal(wind.stamps[:n], state.stamps[:n])
    readings = np.array([sensor.step(*(float(state.values[f][k]) for f in fields))
                         for k in range(n)])
    bad = np.flatnonzero(readings != wind.values['wind_speed'][:n])
    assert bad.size == 0, (f'{what}: /wind is not the anemometer reading at {bad.size} of '
                           f'{n} steps (first at t = {wind.stamps[bad[0]] * 1e-9:g} s)')
    return readings

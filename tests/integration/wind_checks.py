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


def recorded_wind(bag_dir, topic: str = '/truth/wind') -> tuple[np.ndarray, np.ndarray]:
    """Return (header stamps [ns], wind speed [m/s]) of ``topic`` in the bag."""
    from vswt_analysis.series import load_series
    series = load_series(bag_dir, {topic: {'wind_speed': 1}})[topic]
    return np.asarray(series.stamps, dtype=np.int64), np.asarray(series.values['wind_speed'])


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
    """Assert the bag's ``/truth/wind`` is the NTM series of ``mean_speed`` and ``seed``.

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

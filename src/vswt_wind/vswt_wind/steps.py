"""The per-step work of the wind node, without ROS (shared with the core engine)."""

from __future__ import annotations

from vswt_common.config import ConfigError, sub_mapping

from .profiles import make_profile


def profile_from_setup(setup, rotor_radius=None):
    """Return the wind profile named by the node's ``profile`` parameter.

    `rotor_radius` [m] (the turbine's R) gives ``turbulence`` and ``bts`` their
    rotor-effective wind.
    """
    name = setup.values['profile']
    try:
        return make_profile(name, sub_mapping(setup.values, name), rotor_radius=rotor_radius)
    except ValueError as exc:
        raise ConfigError(f'wind.{name}: {exc}') from None


class WindStep:
    """The true wind of each step: what the plant feels, and the hub point's.

    With ``plant_wind: rotor_effective`` (the default) the plant feels the disk mean of
    the wind over the rotor of radius ``turbine.rotor_radius`` (docs/rotor_wind.md), with
    ``hub_point`` the hub point's wind, as before the rotor-effective wind existed. The
    hub point's wind is published beside it (``Wind.hub_wind_speed``): the nacelle
    anemometer sees it. Uniform profiles (all but ``turbulence`` and ``bts``) give the
    same value for both.

    Parameters
    ----------
    setup : NodeSetup
        The wind node's validated parameters (and the turbine's).

    Attributes
    ----------
    publish_control_wind : bool
        Whether the same values also go to the control side's ``/wind`` (the scenario's
        ``wind_measurement: true``).
    rotor_effective : bool
        Whether the plant feels the rotor-effective wind.
    """

    def __init__(self, setup):
        self.rotor_effective = setup.values['plant_wind'] == 'rotor_effective'
        radius = setup.turbine.rotor_radius if self.rotor_effective else None
        self.profile = profile_from_setup(setup, radius)
        self._disk = self.rotor_effective and not self.profile.uniform
        self.publish_control_wind = bool(setup.values['publish_control_wind'])

    def speeds(self, stamp_ns: int) -> tuple[float, float]:
        """Return (v_w the plant feels, v_w at the hub point) [m/s] at step ``stamp_ns``."""
        t = stamp_ns * 1e-9
        hub = float(self.profile(t))
        if not self._disk:
            return hub, hub
        return float(self.profile.rotor_effective(t)), hub

    def speed(self, stamp_ns: int) -> float:
        """Return the v_w the plant feels [m/s] at the step stamped ``stamp_ns``."""
        return self.speeds(stamp_ns)[0]

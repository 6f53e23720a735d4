"""The per-step work of the wind node, without ROS (shared with the core engine)."""

from __future__ import annotations

from vswt_common.config import ConfigError, sub_mapping

from .profiles import make_profile


def profile_from_setup(setup):
    """Return the wind profile named by the node's ``profile`` parameter."""
    name = setup.values['profile']
    try:
        return make_profile(name, sub_mapping(setup.values, name))
    except ValueError as exc:
        raise ConfigError(f'wind.{name}: {exc}') from None


class WindStep:
    """The true wind v_w(t_k) of each step from the scenario's profile.

    Parameters
    ----------
    setup : NodeSetup
        The wind node's validated parameters.

    Attributes
    ----------
    publish_control_wind : bool
        Whether the same value also goes to the control side's ``/wind`` (the scenario's
        ``wind_measurement: true``).
    """

    def __init__(self, setup):
        self.profile = profile_from_setup(setup)
        self.publish_control_wind = bool(setup.values['publish_control_wind'])

    def speed(self, stamp_ns: int) -> float:
        """Return v_w [m/s] at the step stamped ``stamp_ns``."""
        return float(self.profile(stamp_ns * 1e-9))

"""Simulation time on the step grid: integer nanoseconds (no ROS)."""

from __future__ import annotations

from .config import ConfigError

NS_PER_S = 1_000_000_000


def period_to_ns(period_s: float) -> int:
    """Control period in integer nanoseconds (the step grid is exact in ns)."""
    ns = int(round(period_s * NS_PER_S))
    if ns <= 0:
        raise ConfigError(f'control_period = {period_s!r} s is below 1 ns; use a positive period')
    return ns

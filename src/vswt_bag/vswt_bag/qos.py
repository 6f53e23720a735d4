"""Offered QoS profiles: rclpy profiles to rosbag2's YAML text and back."""

from __future__ import annotations

import dataclasses
import datetime
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import yaml

from .metadata import load_yaml_text

# --------------------------------------------------------------------------------------------
# QoS profiles (rosbag2_storage qos.cpp, metadata version 9)
# --------------------------------------------------------------------------------------------

# rmw enum values (rmw/types.h, Jazzy) -> strings of rmw/qos_string_conversions.c; rosbag2
# writes "unknown" for the UNKNOWN values. rclpy's policy enums carry the same integer values.
_HISTORY = {0: 'system_default', 1: 'keep_last', 2: 'keep_all', 3: 'unknown'}
_RELIABILITY = {
    0: 'system_default',
    1: 'reliable',
    2: 'best_effort',
    3: 'unknown',
    4: 'best_available',
}
_DURABILITY = {
    0: 'system_default',
    1: 'transient_local',
    2: 'volatile',
    3: 'unknown',
    4: 'best_available',
}
_LIVELINESS = {
    0: 'system_default',
    1: 'automatic',
    3: 'manual_by_topic',
    4: 'unknown',
    5: 'best_available',
}
_QOS_KEYS = (
    'history',
    'depth',
    'reliability',
    'durability',
    'deadline',
    'lifespan',
    'liveliness',
    'liveliness_lease_duration',
    'avoid_ros_namespace_conventions',
)


def _policy(value: Any, table: Mapping[int, str], field: str) -> str:
    names = set(table.values())
    if isinstance(value, str):
        s = value.strip().lower()
        if s in names:
            return s
    elif isinstance(value, bool):
        pass
    elif isinstance(value, int):  # plain int or IntEnum (rclpy policies)
        if value in table:
            return table[value]
    else:
        v = getattr(value, 'value', None)
        if isinstance(v, int) and not isinstance(v, bool) and v in table:
            return table[v]
        name = getattr(value, 'name', None)
        if isinstance(name, str) and name.lower() in names:
            return name.lower()
    raise ValueError(
        f'QoS {field} {value!r} is not one of {sorted(names)} (or their rmw integer values)'
    )


def _duration_ns(value: Any, field: str) -> int:
    if isinstance(value, bool):
        raise ValueError(f'QoS {field} {value!r} is not a duration')
    if isinstance(value, int):
        ns = value
    elif isinstance(value, Mapping):
        try:
            ns = int(value['sec']) * 10**9 + int(value['nsec'])
        except (KeyError, TypeError, ValueError):
            raise ValueError(f'QoS {field} {value!r} is not a {{sec, nsec}} mapping') from None
    elif isinstance(value, datetime.timedelta):
        ns = (value.days * 86400 + value.seconds) * 10**9 + value.microseconds * 1000
    elif isinstance(getattr(value, 'nanoseconds', None), int):  # rclpy.duration.Duration
        ns = value.nanoseconds
    elif hasattr(value, 'sec') and hasattr(value, 'nsec'):  # rmw_time_t-like
        ns = int(value.sec) * 10**9 + int(value.nsec)
    else:
        raise ValueError(
            f'QoS {field} {value!r} is not a duration (int ns, {{sec, nsec}}, .nanoseconds)'
        )
    if ns < 0:
        raise ValueError(f'QoS {field} {value!r} is negative')
    return ns


@dataclasses.dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile as rosbag2 stores it.

    Policies are the rmw strings (``keep_last``, ``reliable``, ``transient_local``, ...);
    durations are integer nanoseconds (0 = unspecified, :data:`DURATION_INFINITE_NS` =
    infinite). The defaults are rclpy's ``QoSProfile(depth=10)``.
    """

    history: str = 'keep_last'
    depth: int = 10
    reliability: str = 'reliable'
    durability: str = 'volatile'
    deadline: int = 0
    lifespan: int = 0
    liveliness: str = 'system_default'
    liveliness_lease_duration: int = 0
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, 'history', _policy(self.history, _HISTORY, 'history'))
        object.__setattr__(
            self, 'reliability', _policy(self.reliability, _RELIABILITY, 'reliability')
        )
        object.__setattr__(self, 'durability', _policy(self.durability, _DURABILITY, 'durability'))
        object.__setattr__(self, 'liveliness', _policy(self.liveliness, _LIVELINESS, 'liveliness'))
        for f in ('deadline', 'lifespan', 'liveliness_lease_duration'):
            object.__setattr__(self, f, _duration_ns(getattr(self, f), f))
        if isinstance(self.depth, bool) or not isinstance(self.depth, int) or self.depth < 0:
            raise ValueError(f'QoS depth {self.depth!r} is not a non-negative integer')
        if not isinstance(self.avoid_ros_namespace_conventions, bool):
            raise ValueError(
                f'QoS avoid_ros_namespace_conventions {self.avoid_ros_namespace_conventions!r} is '
                'not a bool'
            )

    @classmethod
    def from_any(cls, obj: Any) -> QosProfile:
        """Build a profile from a QosProfile, a mapping, or an rclpy-like QoSProfile.

        The mapping holds (a subset of) the nine keys; an rclpy-QoSProfile-like object is
        converted by :func:`qos_profile_from_rclpy`.
        """
        if isinstance(obj, QosProfile):
            return obj
        if isinstance(obj, Mapping):
            unknown = set(obj) - set(_QOS_KEYS)
            if unknown:
                raise ValueError(f'unknown QoS keys {sorted(map(str, unknown))}; '
                                 f'known: {list(_QOS_KEYS)}')
            return cls(**dict(obj))
        return qos_profile_from_rclpy(obj)

    def to_dict(self) -> dict[str, Any]:
        """Return the rosbag2 version 9 mapping (policies as strings, durations {sec, nsec})."""

        def dur(ns: int) -> dict[str, int]:
            return {'sec': ns // 10**9, 'nsec': ns % 10**9}

        return {
            'history': self.history,
            'depth': self.depth,
            'reliability': self.reliability,
            'durability': self.durability,
            'deadline': dur(self.deadline),
            'lifespan': dur(self.lifespan),
            'liveliness': self.liveliness,
            'liveliness_lease_duration': dur(self.liveliness_lease_duration),
            'avoid_ros_namespace_conventions': self.avoid_ros_namespace_conventions,
        }


def qos_profile_from_rclpy(qos: Any) -> QosProfile:
    """Convert an rclpy ``QoSProfile`` (or alike) without importing rclpy.

    Anything with the same attribute names works: policies may be enums (``.value`` /
    ``.name``), ints or strings, durations objects with ``.nanoseconds`` (rclpy Duration),
    ints (ns) or ``{sec, nsec}``.
    """
    try:
        values = {k: getattr(qos, k) for k in _QOS_KEYS}
    except AttributeError as exc:
        raise ValueError(f'{qos!r} is not QoSProfile-like: {exc}') from None
    values['depth'] = int(values['depth'])
    values['avoid_ros_namespace_conventions'] = bool(values['avoid_ros_namespace_conventions'])
    return QosProfile(**values)


def qos_profiles_yaml(profiles: Iterable[Any]) -> str:
    """Return the ``offered_qos_profiles`` text rosbag2 Jazzy writes into channel metadata.

    ``profiles`` holds :class:`QosProfile` objects, plain dicts with the keys history, depth,
    reliability, durability, deadline, lifespan, liveliness, liveliness_lease_duration,
    avoid_ros_namespace_conventions (durations as int ns or {sec, nsec}), or rclpy QoSProfile-
    like objects. The text is byte for byte yaml-cpp's ``YAML::Dump`` of the version-9
    sequence: block style, two-space indents, no trailing newline, ``[]`` when empty.
    """
    items = [QosProfile.from_any(p).to_dict() for p in profiles]
    if not items:
        return '[]'
    lines: list[str] = []
    for d in items:
        first = True
        for key in _QOS_KEYS:
            lead = '- ' if first else '  '
            first = False
            value = d[key]
            if isinstance(value, dict):
                lines.append(f'{lead}{key}:')
                lines.append(f'    sec: {value["sec"]}')
                lines.append(f'    nsec: {value["nsec"]}')
            elif isinstance(value, bool):
                lines.append(f'{lead}{key}: {"true" if value else "false"}')
            else:
                lines.append(f'{lead}{key}: {value}')
    return '\n'.join(lines)


def parse_qos_profiles_yaml(text: str | Sequence[Any]) -> list[QosProfile]:
    """Parse ``offered_qos_profiles`` as found in channel metadata or metadata.yaml.

    Version 9 strings or versions 4-8 integers; a YAML text or an already loaded sequence.
    """
    if isinstance(text, str):
        if not text.strip():
            return []
        try:
            data = load_yaml_text(text)
        except yaml.YAMLError as exc:
            raise ValueError(f'offered_qos_profiles is not valid YAML: {exc}') from None
    else:
        data = text
    if data is None:
        return []
    if not isinstance(data, list):
        raise ValueError(f'offered_qos_profiles is not a YAML sequence: {data!r}')
    return [QosProfile.from_any(item) for item in data]



"""Tests of vswt_bag: QoS profiles of the metadata (rosbag2 v9 text, v8 integers, rclpy)."""

from __future__ import annotations

import pytest
import yaml

from vswt_bag import (
    DURATION_INFINITE_NS,
    QosProfile,
    parse_qos_profiles_yaml,
    qos_profile_from_rclpy,
    qos_profiles_yaml,
)

# ---------------------------------------------------------------------------------------------
# QoS
# ---------------------------------------------------------------------------------------------

EXPECTED_QOS_YAML = (
    '- history: keep_last\n'
    '  depth: 10\n'
    '  reliability: reliable\n'
    '  durability: transient_local\n'
    '  deadline:\n'
    '    sec: 9223372036\n'
    '    nsec: 854775807\n'
    '  lifespan:\n'
    '    sec: 1\n'
    '    nsec: 500000000\n'
    '  liveliness: automatic\n'
    '  liveliness_lease_duration:\n'
    '    sec: 0\n'
    '    nsec: 0\n'
    '  avoid_ros_namespace_conventions: false\n'
    '- history: unknown\n'
    '  depth: 0\n'
    '  reliability: best_effort\n'
    '  durability: volatile\n'
    '  deadline:\n'
    '    sec: 0\n'
    '    nsec: 0\n'
    '  lifespan:\n'
    '    sec: 0\n'
    '    nsec: 0\n'
    '  liveliness: system_default\n'
    '  liveliness_lease_duration:\n'
    '    sec: 0\n'
    '    nsec: 0\n'
    '  avoid_ros_namespace_conventions: true'
)
QOS_DICTS = [
    {
        'history': 'keep_last',
        'depth': 10,
        'reliability': 'reliable',
        'durability': 'transient_local',
        'deadline': DURATION_INFINITE_NS,
        'lifespan': {'sec': 1, 'nsec': 500_000_000},
        'liveliness': 'automatic',
        'liveliness_lease_duration': 0,
        'avoid_ros_namespace_conventions': False,
    },
    {
        'history': 'UNKNOWN',
        'depth': 0,
        'reliability': 2,
        'durability': 'volatile',
        'deadline': 0,
        'lifespan': 0,
        'liveliness': 0,
        'liveliness_lease_duration': {'sec': 0, 'nsec': 0},
        'avoid_ros_namespace_conventions': True,
    },
]


def test_qos_profiles_yaml_is_the_rosbag2_v9_text():
    assert qos_profiles_yaml(QOS_DICTS) == EXPECTED_QOS_YAML
    assert qos_profiles_yaml([]) == '[]'
    loaded = yaml.safe_load(EXPECTED_QOS_YAML)
    assert loaded[0]['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
    assert parse_qos_profiles_yaml(EXPECTED_QOS_YAML) == [
        QosProfile.from_any(d) for d in QOS_DICTS
    ]


def test_qos_v8_integer_text_parses_to_the_same_profiles():
    v8 = (
        '- history: 1\n  depth: 10\n  reliability: 1\n  durability: 1\n'
        '  deadline:\n    sec: 9223372036\n    nsec: 854775807\n'
        '  lifespan:\n    sec: 1\n    nsec: 500000000\n  liveliness: 1\n'
        '  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n'
        '  avoid_ros_namespace_conventions: false'
    )
    assert (
        qos_profiles_yaml(parse_qos_profiles_yaml(v8))
        == EXPECTED_QOS_YAML.split('\n- history: unknown')[0]
    )


class _Enum:
    """Stands in for an rclpy policy enum member (IntEnum: .name and .value)."""

    def __init__(self, name, value):
        self.name, self.value = name, value


class _NameOnly:
    def __init__(self, name):
        self.name = name


class _Duration:
    def __init__(self, ns):
        self.nanoseconds = ns


class _RclpyLikeQoS:
    history = _Enum('KEEP_LAST', 1)
    depth = 10
    reliability = _Enum('RELIABLE', 1)
    durability = _NameOnly('TRANSIENT_LOCAL')
    deadline = _Duration(DURATION_INFINITE_NS)
    lifespan = _Duration(1_500_000_000)
    liveliness = _Enum('AUTOMATIC', 1)
    liveliness_lease_duration = _Duration(0)
    avoid_ros_namespace_conventions = False


def test_qos_from_rclpy_like_object():
    p = qos_profile_from_rclpy(_RclpyLikeQoS())
    assert p == QosProfile.from_any(QOS_DICTS[0])
    assert qos_profiles_yaml([_RclpyLikeQoS(), QOS_DICTS[1]]) == EXPECTED_QOS_YAML


@pytest.mark.parametrize(
    'bad',
    [
        {'history': 'keep_most'},
        {'reliability': 9},
        {'deadline': -1},
        {'depth': -3},
        {'colour': 'red'},
    ],
)
def test_qos_rejects_bad_values(bad):
    with pytest.raises(ValueError):
        qos_profiles_yaml([bad])

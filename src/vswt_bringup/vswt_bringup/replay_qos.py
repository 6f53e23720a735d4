"""The QoS and message classes the replay player publishes with, from a bag's records.

:func:`publisher_qos` adapts the QoS offers recorded in a bag as rosbag2's player does;
:func:`import_type` finds the installed message class of a recorded type name.
"""

from __future__ import annotations

from collections.abc import Sequence

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

import vswt_bag as bagmod
from vswt_common import topics

#: Depth of the replay publishers' history (rosbag2 uses 10): a paced replay into a slow
#: subscriber, and a late-joining transient-local one, lose nothing within it.
HISTORY_DEPTH = topics.STEP_HISTORY_DEPTH

_RELIABILITY = {'reliable': ReliabilityPolicy.RELIABLE,
                'best_effort': ReliabilityPolicy.BEST_EFFORT,
                'system_default': ReliabilityPolicy.SYSTEM_DEFAULT,
                'best_available': ReliabilityPolicy.BEST_AVAILABLE}
_DURABILITY = {'transient_local': DurabilityPolicy.TRANSIENT_LOCAL,
               'volatile': DurabilityPolicy.VOLATILE,
               'system_default': DurabilityPolicy.SYSTEM_DEFAULT,
               'best_available': DurabilityPolicy.BEST_AVAILABLE}
_LIVELINESS = {'automatic': LivelinessPolicy.AUTOMATIC,
               'manual_by_topic': LivelinessPolicy.MANUAL_BY_TOPIC,
               'system_default': LivelinessPolicy.SYSTEM_DEFAULT,
               'best_available': LivelinessPolicy.BEST_AVAILABLE}


def _finite(ns: int) -> bool:
    return 0 < ns < bagmod.DURATION_INFINITE_NS


def publisher_qos(offers: Sequence[bagmod.QosProfile]) -> QoSProfile:
    """Return the QoS to republish with, adapted from the recorded offers as rosbag2 does.

    If every offer agrees on the policies that decide compatibility (reliability,
    durability, deadline, liveliness and its lease), that profile is offered again;
    otherwise rosbag2's default (reliable, volatile). History is keep-last
    :data:`HISTORY_DEPTH` (the recorded offers say "unknown": DDS does not announce it),
    or keep-all when recorded so. Infinite or unset durations stay unset.
    """
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=HISTORY_DEPTH,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
    if not offers:
        return qos
    first = offers[0]
    key = (first.reliability, first.durability, first.deadline, first.liveliness,
           first.liveliness_lease_duration)
    if any((o.reliability, o.durability, o.deadline, o.liveliness,
            o.liveliness_lease_duration) != key for o in offers[1:]):
        return qos
    if first.history == 'keep_all':
        qos.history = HistoryPolicy.KEEP_ALL
    elif first.history == 'keep_last' and first.depth > 0:
        qos.depth = max(first.depth, HISTORY_DEPTH)
    qos.reliability = _RELIABILITY.get(first.reliability, ReliabilityPolicy.RELIABLE)
    qos.durability = _DURABILITY.get(first.durability, DurabilityPolicy.VOLATILE)
    if first.liveliness in _LIVELINESS:
        qos.liveliness = _LIVELINESS[first.liveliness]
    if _finite(first.liveliness_lease_duration):
        qos.liveliness_lease_duration = Duration(nanoseconds=first.liveliness_lease_duration)
    if _finite(first.deadline):
        qos.deadline = Duration(nanoseconds=first.deadline)
    if _finite(first.lifespan):
        qos.lifespan = Duration(nanoseconds=first.lifespan)
    return qos


def import_type(type_name: str) -> type:
    """``pkg/msg/Type`` -> the installed Python message class (ImportError if absent)."""
    pkg, kind, name = type_name.split('/')
    module = __import__(f'{pkg}.{kind}', fromlist=[name])
    return getattr(module, name)

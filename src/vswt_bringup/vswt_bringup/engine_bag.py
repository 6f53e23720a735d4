"""The core engine's bag (``vswt run --engine core --bag``): what a graph run records.

The same topics (``/clock`` and every step topic of the run), message types, definitions,
stamps and CDR payloads as the recorder writes for a graph run, through
:class:`vswt_bag.BagWriter`. Every type the engine records has a fixed size, so each topic's
messages are serialized at once, column by column (:class:`vswt_bag.fixed_cdr.FixedLayout`,
the bytes of mcap-ros2-support's encoder); a type that is not of fixed size would go through
that encoder message by message. Log times are the simulation stamps (a graph's recorder
logs wall-clock receive times). ROS-free.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vswt_common import topics
from vswt_common.simtime import NS_PER_S

#: Topic -> message type of what the engine records.
TYPES = {
    topics.CLOCK: 'rosgraph_msgs/msg/Clock',
    topics.TRUE_WIND: 'vswt_interfaces/msg/Wind',
    topics.WIND: 'vswt_interfaces/msg/Wind',
    topics.ROTOR_SPEED: 'vswt_interfaces/msg/RotorSpeed',
    topics.COMMAND: 'vswt_interfaces/msg/Command',
    topics.PLANT_STATE: 'vswt_interfaces/msg/PlantState',
    topics.STATE_ESTIMATE: 'vswt_interfaces/msg/StateEstimate',
    topics.DISTURBANCE_ESTIMATE: 'vswt_interfaces/msg/DisturbanceEstimate',
}


#: The fields of the engine's messages that are bools (recorded as 0.0 / 1.0).
BOOL_FIELDS = frozenset({'command_saturated'})


def write_bag(bag_dir: str, recording, setups: dict, controller: str,
              compression: str = 'zstd') -> int:
    """Write ``recording`` (:class:`vswt_bringup.engine.Recording`) as a bag; return its count."""
    from vswt_bag import BagWriter, QosProfile, message_definition, qos_profiles_yaml
    qos = qos_profiles_yaml([QosProfile(depth=topics.STEP_HISTORY_DEPTH,
                                        durability='transient_local')])
    n_steps = max((recording.count(t) for t in recording.topics()), default=0)
    period_ns = round(setups['clock'].values['control_period'] * NS_PER_S)
    count = 0
    with BagWriter(bag_dir, compression=compression) as writer:
        for topic, type_name in TYPES.items():
            n = n_steps if topic == topics.CLOCK else recording.count(topic)
            if not n:
                continue
            text = message_definition(type_name)
            channel = writer.add_topic(topic, type_name, text, qos)
            encoded = payloads(topic, type_name, text, recording, controller, period_ns, n)
            for k, data in enumerate(encoded):
                writer.write(channel, k * period_ns, data)
                count += 1
    return count


def payloads(topic: str, type_name: str, text: str, recording, controller: str,
             period_ns: int, count: int):
    """Yield the CDR payload of each of the ``count`` messages of ``topic`` in ``recording``.

    Each payload is padded to 4 bytes, as rmw sends it; ``/clock`` has a message a step.
    """
    from vswt_bag.fixed_cdr import FixedLayout

    from .engine import FIELDS_OF
    names = FIELDS_OF.get(topic, ())
    strings = {'header.frame_id': ''}
    if topic == topics.COMMAND:
        strings['controller'] = controller
    try:
        layout = FixedLayout(type_name, text, strings)
    except ValueError:
        return payloads_one_by_one(topic, type_name, text, recording, controller, period_ns,
                                   count)
    n = count
    stamps = np.arange(n, dtype=np.int64) * period_ns
    prefix = 'clock.' if topic == topics.CLOCK else 'header.stamp.'
    columns: dict[str, Any] = {prefix + 'sec': stamps // NS_PER_S,
                               prefix + 'nanosec': stamps % NS_PER_S}
    for name in names:
        columns[name] = recording.column(topic, name)
    buf = layout.encode(n, columns)
    return (row.tobytes() for row in buf)


def payloads_one_by_one(topic: str, type_name: str, text: str, recording, controller: str,
                        period_ns: int, count: int):
    """As :func:`payloads`, one message at a time through mcap-ros2-support's encoder."""
    from mcap_ros2._dynamic import serialize_dynamic

    from .engine import FIELDS_OF
    encode = serialize_dynamic(type_name, text)[type_name]
    names = FIELDS_OF.get(topic, ())
    columns = [recording.column(topic, name).tolist() for name in names]
    for name, col in zip(names, columns, strict=True):
        if name in BOOL_FIELDS:
            col[:] = [bool(v) for v in col]
    for k in range(count):
        stamp_ns = k * period_ns
        stamp = {'sec': stamp_ns // NS_PER_S, 'nanosec': stamp_ns % NS_PER_S}
        msg: dict[str, Any]
        if topic == topics.CLOCK:
            msg = {'clock': stamp}
        else:
            msg = {'header': {'stamp': stamp, 'frame_id': ''},
                   **{name: col[k] for name, col in zip(names, columns, strict=True)}}
            if topic == topics.COMMAND:
                msg['controller'] = controller
        data = bytes(encode(msg))
        yield data + b'\0' * (-len(data) % 4)

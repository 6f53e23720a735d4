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


def write_bag(bag_dir: str, recording, setups: dict, controller: str,
              compression: str = 'zstd') -> int:
    """Write ``recording`` (:class:`vswt_bringup.engine.Recording`) as a bag; return its count."""
    from vswt_bag import BagWriter, QosProfile, message_definition, qos_profiles_yaml
    qos = qos_profiles_yaml([QosProfile(depth=topics.STEP_HISTORY_DEPTH,
                                        durability='transient_local')])
    n_steps = max((len(r) for r in recording.rows.values()), default=0)
    period_ns = round(setups['clock'].values['control_period'] * NS_PER_S)
    count = 0
    with BagWriter(bag_dir, compression=compression) as writer:
        rows = dict(recording.rows)
        rows[topics.CLOCK] = [()] * n_steps
        for topic, type_name in TYPES.items():
            if not rows.get(topic):
                continue
            text = message_definition(type_name)
            channel = writer.add_topic(topic, type_name, text, qos)
            encoded = payloads(topic, type_name, text, rows[topic], controller, period_ns)
            for k, data in enumerate(encoded):
                writer.write(channel, k * period_ns, data)
                count += 1
    return count


def payloads(topic: str, type_name: str, text: str, rows: list, controller: str,
              period_ns: int):
    """Yield the CDR payload of each message of ``topic`` (padded to 4 bytes, as rmw sends it)."""
    from vswt_bag.fixed_cdr import FixedLayout

    from .engine import FIELDS_OF
    names = FIELDS_OF.get(topic, ())
    strings = {'header.frame_id': ''}
    if topic == topics.COMMAND:
        strings['controller'] = controller
    try:
        layout = FixedLayout(type_name, text, strings)
    except ValueError:
        return payloads_one_by_one(topic, type_name, text, rows, controller, period_ns)
    n = len(rows)
    stamps = np.arange(n, dtype=np.int64) * period_ns
    prefix = 'clock.' if topic == topics.CLOCK else 'header.stamp.'
    columns: dict[str, Any] = {prefix + 'sec': stamps // NS_PER_S,
                               prefix + 'nanosec': stamps % NS_PER_S}
    for i, name in enumerate(names):
        columns[name] = [r[i] for r in rows]
    buf = layout.encode(n, columns)
    return (row.tobytes() for row in buf)


def payloads_one_by_one(topic: str, type_name: str, text: str, rows: list, controller: str,
                         period_ns: int):
    """As :func:`payloads`, one message at a time through mcap-ros2-support's encoder."""
    from mcap_ros2._dynamic import serialize_dynamic

    from .engine import FIELDS_OF
    encode = serialize_dynamic(type_name, text)[type_name]
    names = FIELDS_OF.get(topic, ())
    for k, row in enumerate(rows):
        stamp_ns = k * period_ns
        stamp = {'sec': stamp_ns // NS_PER_S, 'nanosec': stamp_ns % NS_PER_S}
        msg: dict[str, Any]
        if topic == topics.CLOCK:
            msg = {'clock': stamp}
        else:
            msg = {'header': {'stamp': stamp, 'frame_id': ''},
                   **dict(zip(names, row, strict=False))}
            if topic == topics.COMMAND:
                msg['controller'] = controller
        data = bytes(encode(msg))
        yield data + b'\0' * (-len(data) % 4)

"""The core engine's bag (``vswt run --engine core --bag``): what a graph run records.

The same topics (``/clock`` and every step topic of the run), message types, definitions,
stamps and CDR payloads as the recorder writes for a graph run, through
:class:`vswt_bag.BagWriter`; messages are serialized with mcap-ros2-support's encoder from
the bag's own message definitions. Log times are the simulation stamps (a graph's
recorder logs wall-clock receive times). ROS-free.
"""

from __future__ import annotations

from typing import Any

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


def _encoder(type_name: str):
    from mcap_ros2._dynamic import serialize_dynamic

    from vswt_bag import message_definition
    text = message_definition(type_name)
    return text, serialize_dynamic(type_name, text)[type_name]


def write_bag(bag_dir: str, recording, setups: dict, controller: str,
              compression: str = 'zstd') -> int:
    """Write ``recording`` (:class:`vswt_bringup.engine.Recording`) as a bag; return its count."""
    from vswt_bag import BagWriter, QosProfile, qos_profiles_yaml

    from .engine import FIELDS_OF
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
            text, encode = _encoder(type_name)
            channel = writer.add_topic(topic, type_name, text, qos)
            names = FIELDS_OF.get(topic, ())
            for k, row in enumerate(rows[topic]):
                stamp_ns = k * period_ns
                stamp = {'sec': stamp_ns // NS_PER_S, 'nanosec': stamp_ns % NS_PER_S}
                msg: dict[str, Any]
                if topic == topics.CLOCK:
                    msg = {'clock': stamp}
                else:
                    msg = {'header': {'stamp': stamp, 'frame_id': ''}, **dict(zip(names, row,
                                                                                  strict=False))}
                    if topic == topics.COMMAND:
                        msg['controller'] = controller
                data = bytes(encode(msg))
                # padded to 4 bytes at the end, as rmw_fastrtps serializes it
                writer.write(channel, stamp_ns, data + b'\0' * (-len(data) % 4))
                count += 1
    return count

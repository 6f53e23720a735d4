"""Shared pieces of the vswt_bag tests: .msg texts in a share/ tree, a type store, messages.

CDR payloads come from rosbags' type system fed with .msg texts laid out in a temporary
``share/<pkg>/msg`` tree; the bags are read back with rosbags and mcap-ros2-support. The
fixtures ``prefix`` and ``typestore`` (tests/unit/conftest.py) are made by
:func:`make_prefix` and :func:`make_typestore`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

SEP = '=' * 80 + '\n'

TIME_MSG = """\
# This message communicates ROS Time defined here:
# https://design.ros2.org/articles/clock_and_time.html

# The seconds component, valid over all int32 values.
int32 sec

# The nanoseconds component, valid in the range [0, 1e9).
uint32 nanosec
"""
DURATION_MSG = """\
# Duration defines a period between two time points.
int32 sec
uint32 nanosec
"""
HEADER_MSG = """\
# Standard metadata for higher-level stamped data types.
# This is generally used to communicate timestamped data
# in a particular coordinate frame.

# Two-integer timestamp that is expressed as seconds and nanoseconds.
builtin_interfaces/Time stamp

# Transform frame with which this data is associated.
string frame_id
"""
STRING_MSG = """\
# This was originally provided as an example message.
string data
"""
STAMPED_MSG = """\
# A stamped scalar (test type).
std_msgs/Header header
float64 value
"""
RICH_MSG = """\
# Field forms: constants, arrays, bounded types, same-package types.
# Header stamp (a comment that names a type)
uint8 MODE_A=1
uint8 MODE_B = 2
string GREETING="hi there"
std_msgs/Header header  # trailing comment: geometry_msgs/Point
string<=10 short_name
int32[3] fixed
float64[] values
builtin_interfaces/Duration[<=2] durations
Stamped[] items
bool flag
"""
# ROS 1 style bare Header: ROS 2 tools (rosidl, mcap-ros2-support) read it as the package's own
# Header; message_definition still includes std_msgs/Header (rosbags reads it so).
BARE_HEADER_MSG = """\
Header header
float64 x
"""

MSG_FILES = {
    ('builtin_interfaces', 'Time'): TIME_MSG,
    ('builtin_interfaces', 'Duration'): DURATION_MSG,
    ('std_msgs', 'Header'): HEADER_MSG,
    ('std_msgs', 'String'): STRING_MSG,
    ('vswt_test', 'Stamped'): STAMPED_MSG,
    ('vswt_test', 'Rich'): RICH_MSG,
    ('vswt_test', 'BareHeader'): BARE_HEADER_MSG,
}


def make_prefix(root: Path) -> Path:
    """Lay out :data:`MSG_FILES` as ``root/share/<pkg>/msg/<Type>.msg``; return ``root``."""
    for (pkg, typ), text in MSG_FILES.items():
        d = root / 'share' / pkg / 'msg'
        d.mkdir(parents=True, exist_ok=True)
        (d / f'{typ}.msg').write_text(text)
    return root


def make_typestore():
    """Return a rosbags type store of :data:`MSG_FILES`."""
    store = get_typestore(Stores.EMPTY)
    types = {}
    for (pkg, typ), text in MSG_FILES.items():
        types.update(get_types_from_msg(text, f'{pkg}/msg/{typ}'))
    store.register(types)
    return store


def _string(ts, text):
    return bytes(
        ts.serialize_cdr(ts.types['std_msgs/msg/String'](data=text), 'std_msgs/msg/String')
    )


def _stamped(ts, sec, nanosec, frame, value):
    t = ts.types
    msg = t['vswt_test/msg/Stamped'](
        header=t['std_msgs/msg/Header'](
            stamp=t['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec), frame_id=frame
        ),
        value=value,
    )
    return bytes(ts.serialize_cdr(msg, 'vswt_test/msg/Stamped'))


def _rich(ts, i):
    t = ts.types
    header = t['std_msgs/msg/Header'](
        stamp=t['builtin_interfaces/msg/Time'](sec=i, nanosec=7), frame_id='rich'
    )
    item = t['vswt_test/msg/Stamped'](header=header, value=0.5 * i)
    msg = t['vswt_test/msg/Rich'](
        header=header,
        short_name=f'n{i}',
        fixed=np.array([i, i + 1, i + 2], dtype=np.int32),
        values=np.array([1.0, 2.0 * i], dtype=np.float64),
        durations=[t['builtin_interfaces/msg/Duration'](sec=i, nanosec=1)],
        items=[item, item],
        flag=bool(i % 2),
    )
    return bytes(ts.serialize_cdr(msg, 'vswt_test/msg/Rich'))

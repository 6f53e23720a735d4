"""Tests of vswt_bag.fixed_cdr: the bulk encoder against mcap-ros2-support, byte for byte."""

from __future__ import annotations

import numpy as np
import pytest
from mcap_ros2._dynamic import serialize_dynamic

from vswt_bag import message_definition
from vswt_bag.fixed_cdr import FixedLayout

#: Every type the core engine records, a clock, a type with a uint64, and common messages
#: with nested types and fixed arrays of several element sizes.
TYPES = [
    'rosgraph_msgs/msg/Clock',
    'vswt_interfaces/msg/Wind',
    'vswt_interfaces/msg/RotorSpeed',
    'vswt_interfaces/msg/Command',
    'vswt_interfaces/msg/PlantState',
    'vswt_interfaces/msg/StateEstimate',
    'vswt_interfaces/msg/DisturbanceEstimate',
    'vswt_interfaces/msg/StepTiming',
    'geometry_msgs/msg/PoseStamped',
    'std_msgs/msg/ColorRGBA',
    'std_msgs/msg/Int8',
]

#: float64 values a bit-for-bit copy must keep: signed zeros, NaN, infinities, subnormals.
SPECIAL = np.array([0.0, -0.0, np.nan, np.inf, -np.inf, 5e-324, -2.2e-308, 1e308,
                    np.pi, -1 / 3])


def _values(fmt: str, n: int, width: int, rng) -> np.ndarray:
    shape = (n,) if width == 1 else (n, width)
    kind = np.dtype(fmt)
    if kind.kind == 'f':
        top = 300 if kind.itemsize == 8 else 30
        x = rng.standard_normal(shape) * 10.0 ** rng.integers(-top, top, shape)
        if kind.itemsize == 8:
            x.reshape(-1)[:len(SPECIAL)] = SPECIAL[:x.size]
        return x.astype(kind)
    if kind.kind == 'u' and kind.itemsize == 1:
        return rng.integers(0, 2, shape).astype(kind)     # a bool takes 0 and 1 only
    info = np.iinfo(kind)
    return rng.integers(info.min, info.max, shape, dtype=kind, endpoint=True)


def _message(layout: FixedLayout, columns: dict, k: int, strings: dict) -> dict:
    msg: dict = {}
    for path in layout.paths:
        node = msg
        *parents, leaf = path.split('.')
        for p in parents:
            node = node.setdefault(p, {})
        v = columns[path][k]
        node[leaf] = v.tolist() if isinstance(v, np.ndarray) else v.item()
    for path, text in strings.items():
        node = msg
        *parents, leaf = path.split('.')
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = text
    return msg


@pytest.mark.parametrize('type_name', TYPES)
@pytest.mark.parametrize('frame_id', ['', 'map', 'base_link_7'])
def test_bytes_equal_the_dynamic_encoder(type_name, frame_id):
    text = message_definition(type_name)
    strings = {'header.frame_id': frame_id}
    if type_name.endswith('/Command'):
        strings['controller'] = 'qsmc_full'
    layout = FixedLayout(type_name, text, strings)
    rng = np.random.default_rng(len(type_name) + len(frame_id))
    n = 40
    columns = {f.path: _values(f.fmt, n, f.count, rng) for f in layout.fields}
    if type_name.endswith(('/Command', '/Wind', '/PlantState')):
        assert 'header.stamp.sec' in columns       # the layout walked into the Header
    buf = layout.encode(n, columns)
    encode = serialize_dynamic(type_name, text)[type_name]
    has_header = any(p.startswith('header.') for p in layout.paths)
    for k in range(n):
        expected = bytes(encode(_message(layout, columns, k,
                                         strings if has_header else
                                         {p: s for p, s in strings.items()
                                          if not p.startswith('header.')})))
        expected += b'\0' * (-len(expected) % 4)
        assert buf[k].tobytes() == expected, f'{type_name} message {k}'


def test_a_field_left_out_is_zero_and_an_unknown_one_is_refused():
    text = message_definition('vswt_interfaces/msg/RotorSpeed')
    layout = FixedLayout('vswt_interfaces/msg/RotorSpeed', text)
    buf = layout.encode(3, {'rotor_speed': [1.0, 2.0, 3.0]})
    records = buf.reshape(-1).view(layout.dtype)
    assert records['rotor_speed'].tolist() == [1.0, 2.0, 3.0]
    assert records['header.stamp.sec'].tolist() == [0, 0, 0]
    with pytest.raises(ValueError, match="no field 'rotor_sped'"):
        layout.encode(3, {'rotor_sped': [1.0, 2.0, 3.0]})
    with pytest.raises(ValueError, match='values for 3 messages'):
        layout.encode(3, {'rotor_speed': [1.0, 2.0]})


@pytest.mark.parametrize('type_name, field', [
    ('std_msgs/msg/String', 'data'),                 # a string with no constant value
    ('std_msgs/msg/Float64MultiArray', 'layout'),    # sequences
    ('sensor_msgs/msg/JointState', 'name'),          # string[]
])
def test_a_type_of_variable_size_is_refused(type_name, field):
    with pytest.raises(ValueError, match=field):
        FixedLayout(type_name, message_definition(type_name))


def test_the_engine_bag_payloads_equal_the_message_by_message_encoder():
    """Every topic of a core-engine recording, in bulk and one by one: the same bytes.

    The recording holds the rows of the Python loop, then the same values as the arrays of
    the compiled loop (a row a message, the disturbance vector flattened).
    """
    from vswt_bringup.engine import FIELDS_OF, Recording
    from vswt_bringup.engine_bag import TYPES, payloads, payloads_one_by_one
    from vswt_bringup.engine_kernel import COLUMNS
    from vswt_common import topics
    rng = np.random.default_rng(7)
    n, period_ns = 250, 10_000_000
    for topic, type_name in TYPES.items():
        names = FIELDS_OF.get(topic, ())
        rows = []
        for _ in range(n):
            row = []
            for name in names:
                if name == 'disturbance':
                    row.append(rng.standard_normal(8).tolist())
                elif name == 'command_saturated':
                    row.append(bool(rng.integers(0, 2)))
                else:
                    row.append(float(rng.choice(SPECIAL)) if rng.random() < 0.1
                               else float(rng.standard_normal()))
            rows.append(tuple(row))
        text = message_definition(type_name)
        rec = Recording()
        rec.rows[topic] = rows
        bulk = list(payloads(topic, type_name, text, rec, 'smc_full', period_ns, n))
        one = list(payloads_one_by_one(topic, type_name, text, rec, 'smc_full', period_ns, n))
        assert len(bulk) == n
        assert bulk == one, topic
        if topic in COLUMNS:
            arrays = Recording()
            arrays.arrays[topic] = np.array([[v for x in row for v in (
                x if isinstance(x, list) else [x])] for row in rows], dtype=float)
            assert arrays.arrays[topic].shape == (n, COLUMNS[topic])
            assert list(payloads(topic, type_name, text, arrays, 'smc_full', period_ns,
                                 n)) == bulk, topic
        if topic == topics.COMMAND:
            assert bulk[0].rstrip(b'\0').endswith(b'smc_full')

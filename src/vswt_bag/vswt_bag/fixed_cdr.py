"""Many messages of one fixed-size type serialized at once: CDR as a numpy record array.

A message whose fields are all of fixed size (the numeric primitives, ``bool``, fixed arrays
of them, nested messages of such fields, and strings whose value is the same in every
message, such as an empty ``header.frame_id``) has the same byte layout in every message:
only the numbers change. :class:`FixedLayout` computes that layout once from the message
definition text (:func:`vswt_bag.message_definition`) and encodes N messages as one
``(N, size)`` byte array, column by column, instead of one message at a time.

The bytes are those of the classic little-endian CDR that rmw_fastrtps writes for ROS 2
(and that mcap-ros2-support's encoder writes): the 4-byte encapsulation header
``00 01 00 00``; each primitive aligned to its own size (at most 8) from the end of that
header; a string as a ``uint32`` length that counts its NUL, its bytes and the NUL; fixed
arrays without a length; then zero padding to a multiple of 4, as rmw adds it. A type
with a variable-size field (an unbounded or bounded sequence, a string given no constant
value) is refused with :class:`ValueError`; the caller then serializes it message by
message. ``tests/unit/test_fixed_cdr.py`` checks every byte against mcap-ros2-support.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

#: ROS 2 primitive type -> numpy little-endian format (its size is its CDR alignment).
PRIMITIVES = {
    'bool': 'u1', 'byte': 'u1', 'char': 'u1', 'uint8': 'u1', 'int8': 'i1',
    'uint16': '<u2', 'int16': '<i2', 'uint32': '<u4', 'int32': '<i4',
    'uint64': '<u8', 'int64': '<i8', 'float32': '<f4', 'float64': '<f8',
}
#: The encapsulation header of little-endian classic CDR.
CDR_LE_HEADER = b'\x00\x01\x00\x00'

_SECTION_RE = re.compile(r'^={80}\nMSG: (\S+)\n', re.MULTILINE)
_FIXED_ARRAY_RE = re.compile(r'^(.+)\[(\d+)\]$')


def _split_sections(definition: str, root: str) -> dict[str, str]:
    """``pkg/Type`` -> its own .msg text, from a rosbag2 ``ros2msg`` schema text."""
    parts = _SECTION_RE.split(definition)
    sections = {_short(root): parts[0]}
    for name, text in zip(parts[1::2], parts[2::2], strict=True):
        sections[_short(name)] = text
    return sections


def _short(type_name: str) -> str:
    """``pkg/msg/Type`` -> ``pkg/Type``."""
    pkg, _, typ = type_name.rpartition('/')
    return f'{pkg.split("/")[0]}/{typ}' if pkg else typ


def _fields(text: str) -> list[tuple[str, str]]:
    """Return the (type, name) of each field of one .msg text, without comments and constants."""
    out = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        tokens = line.split()
        if len(tokens) < 2 or '=' in tokens[1] or (len(tokens) > 2 and tokens[2].startswith('=')):
            continue                       # a constant (``TYPE NAME=value``)
        out.append((tokens[0], tokens[1]))
    return out


@dataclass(frozen=True)
class _Field:
    path: str          # dotted, e.g. 'header.stamp.sec'
    fmt: str           # numpy format of one element
    offset: int        # from the start of the message (the encapsulation header included)
    count: int         # 1 for a scalar, N for a fixed array


class FixedLayout:
    """The byte layout of one fixed-size message type, and its bulk encoder.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type``.
    definition : str
        Its ``ros2msg`` schema text (the root .msg, then ``MSG:`` sections).
    strings : mapping of str to str, optional
        The constant value of each string field, by dotted path (``header.frame_id``
        defaults to ``''``).

    Raises
    ------
    ValueError
        A field of variable size, or a string without a constant value.
    """

    def __init__(self, type_name: str, definition: str,
                 strings: Mapping[str, str] | None = None):
        self.type_name = type_name
        consts = {'header.frame_id': ''} | dict(strings or {})
        sections = _split_sections(definition, type_name)
        self.fields: list[_Field] = []
        template = bytearray(CDR_LE_HEADER)

        def align(n: int) -> None:
            pad = -(len(template) - len(CDR_LE_HEADER)) % n
            template.extend(b'\0' * pad)

        def walk(type_short: str, prefix: str) -> None:
            text = sections.get(type_short)
            if text is None:
                raise ValueError(f'{type_name}: no definition of {type_short} in its schema')
            pkg = type_short.split('/')[0]
            for ftype, name in _fields(text):
                path = f'{prefix}{name}'
                count = 1
                m = _FIXED_ARRAY_RE.match(ftype)
                if m:
                    ftype, count = m.group(1), int(m.group(2))
                elif '[' in ftype or '<=' in ftype:
                    raise ValueError(f'{type_name}.{path}: {ftype} is of variable size')
                if ftype in PRIMITIVES:
                    fmt = PRIMITIVES[ftype]
                    size = np.dtype(fmt).itemsize
                    align(size)
                    self.fields.append(_Field(path, fmt, len(template), count))
                    template.extend(b'\0' * size * count)
                elif ftype == 'string' and count == 1:
                    if path not in consts:
                        raise ValueError(f'{type_name}.{path}: a string without a constant '
                                         f'value is of variable size')
                    data = consts[path].encode('utf-8') + b'\0'
                    align(4)
                    template.extend(len(data).to_bytes(4, 'little') + data)
                elif ftype in ('string', 'wstring'):
                    raise ValueError(f'{type_name}.{path}: {ftype} is of variable size')
                else:
                    nested = ftype if '/' in ftype else (
                        'std_msgs/Header' if ftype == 'Header' and
                        f'{pkg}/Header' not in sections else f'{pkg}/{ftype}')
                    if count != 1:
                        raise ValueError(f'{type_name}.{path}: arrays of messages are not '
                                         f'supported')
                    walk(_short(nested), f'{path}.')

        walk(_short(type_name), '')
        template.extend(b'\0' * (-len(template) % 4))      # rmw's end padding
        self.size = len(template)
        self.template = np.frombuffer(bytes(template), dtype=np.uint8)
        self.dtype = np.dtype({
            'names': [f.path for f in self.fields],
            'formats': [f.fmt if f.count == 1 else (f.fmt, (f.count,)) for f in self.fields],
            'offsets': [f.offset for f in self.fields],
            'itemsize': self.size})

    @property
    def paths(self) -> tuple[str, ...]:
        """The dotted path of every numeric field, in message order."""
        return tuple(f.path for f in self.fields)

    def encode(self, count: int, columns: Mapping[str, object]) -> np.ndarray:
        """Return ``count`` messages as a ``(count, size)`` uint8 array.

        ``columns`` maps each path of :attr:`paths` to ``count`` values (``(count, N)`` for a
        fixed array); a path left out is zero in every message.

        Raises
        ------
        ValueError
            A path that is not a field of the type, or a column of another length.
        """
        unknown = set(columns) - set(self.paths)
        if unknown:
            raise ValueError(f'{self.type_name}: no field {sorted(unknown)[0]!r}; its fields '
                             f'are {", ".join(self.paths)}')
        buf = np.empty((count, self.size), dtype=np.uint8)
        buf[:] = self.template
        records = buf.reshape(-1).view(self.dtype)
        for path, values in columns.items():
            arr = np.asarray(values)
            if arr.shape[:1] != (count,):
                raise ValueError(f'{self.type_name}.{path}: {arr.shape[:1]} values for '
                                 f'{count} messages')
            records[path] = arr
        return buf

"""Fuzz of the wind file readers: CSV, InflowWind ``.hh`` and TurbSim ``.bts``.

Each input is a real file (config/scenarios/through_rated.csv; a .hh and a .bts written
like the tools write them) damaged as text or bytes, or with hostile numbers in it (a huge
declared grid or length in a .bts header), read by the wind node's profile. It must give
a profile with finite, non-negative speeds or a one-line ConfigError (exit 2).
"""

from __future__ import annotations

import struct

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from vswt_common.config import ConfigError

from fuzz_readers import CONFIG, wind_profile
from fuzzlib import FUZZ, HOSTILE_STRINGS, check_outcome, damaged_bytes
from wind_files import smooth_field, write_bts, write_hh

CSV = (CONFIG / 'scenarios' / 'through_rated.csv').read_bytes()
ROTOR_RADIUS_M = 63.0

NUMBER_TEXT = st.one_of(st.sampled_from(HOSTILE_STRINGS),
                        st.floats(allow_nan=True, allow_infinity=True).map(repr),
                        st.integers().map(str), st.text(max_size=6))


def _cells_mutation(base: bytes, sep: str):
    """Draw ``base`` with cells of its lines replaced, dropped or added."""
    lines = base.decode('utf-8').splitlines()

    @st.composite
    def mutate(draw):
        out = list(lines)
        for _ in range(draw(st.integers(1, 3))):
            i = draw(st.integers(0, len(out) - 1))
            cells = out[i].replace(',', ' ').split()
            op = draw(st.sampled_from(['replace', 'drop', 'add', 'swap_lines', 'blank']))
            if op == 'replace' and cells:
                cells[draw(st.integers(0, len(cells) - 1))] = draw(NUMBER_TEXT)
            elif op == 'drop' and cells:
                del cells[draw(st.integers(0, len(cells) - 1))]
            elif op == 'add':
                cells.append(draw(NUMBER_TEXT))
            elif op == 'swap_lines':
                j = draw(st.integers(0, len(out) - 1))
                out[i], out[j] = out[j], out[i]
                continue
            elif op == 'blank':
                out[i] = draw(st.sampled_from(['', ' ', '\t', '#', '!', '\ufeff', '\x00']))
                continue
            out[i] = sep.join(cells)
        return '\n'.join(out).encode('utf-8', 'surrogatepass')
    return mutate()


def _text_inputs(base: bytes, sep: str):
    return st.one_of(_cells_mutation(base, sep), damaged_bytes(base),
                     st.binary(max_size=64), st.sampled_from([b'', b'\n', b'\xff\xfe']))


@FUZZ
@given(text=_text_inputs(CSV, ','))
def test_csv_wind_files(scratch, text):
    path = scratch / 'wind.csv'
    path.write_bytes(text)
    check_outcome('wind csv', lambda: wind_profile('csv', path), (ConfigError,),
                  f'csv file: {text[:1500]!r}')


def _hh_base(tmp) -> bytes:
    t = np.arange(0.0, 20.0, 0.5)
    rows = [[ti, 8.0 + np.sin(ti), 0.0, 0.0, 0.0, 0.14, 0.0, 0.1 * (ti > 10)] for ti in t]
    return write_hh(tmp / 'base.hh', rows).read_bytes()


HH = None


def _hh():
    global HH
    if HH is None:
        import tempfile
        from pathlib import Path
        with tempfile.TemporaryDirectory() as d:
            HH = _hh_base(Path(d))
    return HH


@FUZZ
@given(data=st.data())
def test_hh_wind_files(scratch, data):
    text = data.draw(_text_inputs(_hh(), '\t'))
    path = scratch / 'wind.hh'
    path.write_bytes(text)
    check_outcome('wind hh', lambda: wind_profile('hh', path), (ConfigError,),
                  f'.hh file: {text[:1500]!r}')


BTS = None
#: (offset, struct format) of the .bts header fields: ID, nz, ny, n_tower, nt, dz, dy,
#: dt, u_hub, z_hub, z_bottom, the u/v/w slopes and offsets, the description length.
BTS_FIELDS = [(0, '<h')] + [(2 + 4 * i, '<l') for i in range(4)] + \
    [(18 + 4 * i, '<f') for i in range(12)] + [(66, '<l')]


def _bts() -> bytes:
    global BTS
    if BTS is None:
        import tempfile
        from pathlib import Path
        with tempfile.TemporaryDirectory() as d:
            path, _step = write_bts(Path(d) / 'base.bts', smooth_field(16, 5, 5), dy=40.0,
                                    dz=40.0, dt=0.25, hub_height=90.0, z_bottom=10.0,
                                    tower=np.full((3, 16, 2), 5.0))
            BTS = path.read_bytes()
    return BTS


@st.composite
def hostile_bts(draw):
    base = bytearray(_bts())
    kind = draw(st.sampled_from(['header', 'header', 'bytes', 'resize']))
    if kind == 'bytes':
        return draw(damaged_bytes(bytes(base)))
    if kind == 'resize':      # a header that fits a changed file size
        return bytes(base[:draw(st.integers(0, len(base)))]) + draw(st.binary(max_size=32))
    for _ in range(draw(st.integers(1, 3))):
        offset, fmt = draw(st.sampled_from(BTS_FIELDS))
        if fmt == '<f':
            value = draw(st.one_of(st.floats(width=32, allow_nan=True, allow_infinity=True),
                                   st.sampled_from([0.0, -0.0, 1e-30, -1.0, 3e38])))
        else:
            bits = 16 if fmt == '<h' else 32
            value = draw(st.one_of(st.integers(-2 ** (bits - 1), 2 ** (bits - 1) - 1),
                                   st.sampled_from([0, -1, 1, 7, 8, 2 ** (bits - 1) - 1])))
        struct.pack_into(fmt, base, offset, value)
    if draw(st.booleans()):        # a declared grid whose size the file matches
        nz, ny, n_tower, nt = struct.unpack_from('<4l', base, 2)
        n_char = struct.unpack_from('<l', base, 66)[0]
        size = 70 + max(0, n_char) + 2 * 3 * (ny * nz + n_tower) * nt
        if 0 <= size <= 4_000_000:
            base = base[:size] + bytes(max(0, size - len(base)))
    return bytes(base)


@FUZZ
@given(data=hostile_bts(), radius=st.sampled_from([None, ROTOR_RADIUS_M, 1e-9, 1e9]))
def test_bts_wind_files(scratch, data, radius):
    path = scratch / 'wind.bts'
    path.write_bytes(data)
    check_outcome('wind bts', lambda: wind_profile('bts', path, radius), (ConfigError,),
                  f'.bts file ({len(data)} bytes, rotor radius {radius}): header '
                  f'{data[:70]!r}')


def test_the_base_wind_files_are_read():
    """The fuzz starts from files the readers accept."""
    import tempfile
    from pathlib import Path
    with tempfile.TemporaryDirectory() as d:
        for kind, data in (('csv', CSV), ('hh', _hh()), ('bts', _bts())):
            path = Path(d) / f'w.{kind}'
            path.write_bytes(data)
            profile = wind_profile(kind, path, ROTOR_RADIUS_M)
            assert len(profile.times) > 2

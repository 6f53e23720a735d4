"""Shared pieces of the fuzz tests: settings, the outcome check, the deadline, mutations.

Every reader of outside input is called in-process, the way the command line calls it,
on inputs made by mutating the real files of config/ and a real bag. An input must end
in success or in the project's one-line error (the exception types the CLI turns into
one line and exit code 2); anything else -- another exception, a message over several
lines, a call that outlives the per-input deadline -- fails the test with the input.

Environment (``make fuzz`` sets the first):

``VSWT_FUZZ_EXAMPLES``
    hypothesis ``max_examples`` per reader (default :data:`SMOKE_EXAMPLES`, the smoke of
    ``make test``: seconds, derandomized so that it finds the same inputs every time).
``VSWT_FUZZ_DEADLINE_S``
    wall-clock seconds one input may take (SIGALRM; default 30).
``VSWT_FUZZ_RSS_MB``
    bound on the growth of the peak RSS over one reader's run [MiB] (default 1024).
``VSWT_FUZZ_COUNTS``
    file to which the per-reader counts are written as JSON at the end of the session.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import signal
import struct
import time
import traceback
from collections import Counter, defaultdict

import yaml
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

#: Examples per reader in ``make test`` (a smoke: seconds).
SMOKE_EXAMPLES = 15

EXAMPLES = int(os.environ.get('VSWT_FUZZ_EXAMPLES', '') or SMOKE_EXAMPLES)
DEADLINE_S = float(os.environ.get('VSWT_FUZZ_DEADLINE_S', '') or 30.0)
RSS_BOUND_MB = float(os.environ.get('VSWT_FUZZ_RSS_MB', '') or 1024.0)

#: The hypothesis settings of every fuzz test. No hypothesis deadline (a shared machine
#: makes its timing flaky): the per-input limit is :class:`Deadline`'s alarm. The smoke
#: is derandomized (the same inputs on every run); a full run explores.
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=EXAMPLES <= SMOKE_EXAMPLES,
    database=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                           HealthCheck.data_too_large, HealthCheck.function_scoped_fixture,
                           HealthCheck.large_base_example],
)

#: reader -> Counter of outcomes ('ok', 'error'), printed at the end (tests/fuzz/conftest.py).
COUNTS: dict[str, Counter] = defaultdict(Counter)


class DeadlineExceeded(Exception):
    """One input took longer than the per-input deadline (a hang)."""


@contextlib.contextmanager
def deadline(seconds: float = DEADLINE_S):
    """Raise :class:`DeadlineExceeded` in the block after ``seconds`` of wall time.

    A timer of pytest-timeout (also SIGALRM) is put back afterwards with what is left of it.
    """
    def expire(_signum, _frame):
        raise DeadlineExceeded(f'input not done after {seconds:g} s')

    old_handler = signal.signal(signal.SIGALRM, expire)
    old_delay, _interval = signal.setitimer(signal.ITIMER_REAL, seconds)
    t0 = time.monotonic()
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old_handler)
        if old_delay > 0:
            signal.setitimer(signal.ITIMER_REAL, max(1e-3, old_delay - (time.monotonic() - t0)))


def one_line(text: str) -> bool:
    """Whether ``text`` is one non-empty line without a traceback."""
    text = text.strip()
    return bool(text) and '\n' not in text and 'Traceback' not in text


def check_outcome(reader: str, call, errors: tuple[type[BaseException], ...], what: str = ''):
    """Run ``call()``: success, or an exception of ``errors`` with a one-line message.

    Anything else fails with the exception's traceback and ``what`` (the input).
    Returns ``call()``'s value (None after an accepted error).
    """
    try:
        with deadline():
            result = call()
    except errors as exc:
        message = str(exc)
        assert one_line(message), f'{reader}: error not on one line: {message!r}\n{what}'
        COUNTS[reader]['error'] += 1
        return None
    except DeadlineExceeded as exc:
        raise AssertionError(f'{reader}: {exc} (a hang)\n{what}') from None
    except Exception as exc:   # noqa: BLE001 -- the point: any other exception is a crash
        tb = ''.join(traceback.format_exception(exc))
        raise AssertionError(f'{reader}: crashed with {type(exc).__name__}: {exc}\n{what}\n'
                             f'{tb}') from None
    COUNTS[reader]['ok'] += 1
    return result


def check_command(reader: str, call, what: str = '', ok_codes=(0,)) -> int:
    """Run a command function ``call() -> exit code`` with its output captured.

    It must return one of ``ok_codes``, or 2 with exactly one line on stderr (after any
    ``warning:`` lines), and raise nothing (but SystemExit with such a code).
    """
    out, err = io.StringIO(), io.StringIO()
    try:
        with deadline(), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = call()
            except SystemExit as exc:
                code = exc.code
    except DeadlineExceeded as exc:
        raise AssertionError(f'{reader}: {exc} (a hang)\n{what}') from None
    except Exception as exc:   # noqa: BLE001
        tb = ''.join(traceback.format_exception(exc))
        raise AssertionError(f'{reader}: crashed with {type(exc).__name__}: {exc}\n{what}\n'
                             f'stderr: {err.getvalue()}\n{tb}') from None
    text = err.getvalue()
    assert 'Traceback' not in text + out.getvalue(), f'{reader}: traceback\n{what}\n{text}'
    if code == 2:
        lines = [ln for ln in text.strip().splitlines() if ': warning: ' not in ln]
        assert len(lines) == 1 and lines[0].strip(), \
            f'{reader}: exit 2 without exactly one line on stderr\n{what}\n{text!r}'
        COUNTS[reader]['error'] += 1
    else:
        assert code in ok_codes, f'{reader}: exit code {code!r}\n{what}\n{text}'
        COUNTS[reader]['ok'] += 1
    return code


def reset_dir(path):
    """Empty the directory ``path`` (made if missing) and return it."""
    import shutil
    shutil.rmtree(path, ignore_errors=True)
    path.mkdir(parents=True)
    return path


def peak_rss_mb() -> float:
    """Peak resident set size of this process so far [MiB] (Linux: ru_maxrss in KiB)."""
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


# ------------------------------------------------------------------------ YAML mutation
#: Strings that a loader may take for something else, or choke on.
HOSTILE_STRINGS = ['nan', 'NaN', '.nan', 'inf', '-inf', '.inf', '-.inf', '1e309', '-1e309',
                   '1e-400', '-0', '', ' ', '0x10', '0o17', '1_000', 'true', 'yes', 'off',
                   'null', '~', '\x00', '\u202e', '\ufeff', 'ü' * 3, '\U0001f4a8', '1,5',
                   '../../etc/passwd', '/dev/null', '/etc', '/proc/self/mem', '*', '/**', '%s%n',
                   '{', '[', 'a' * 300, '1' * 400, '0' * 50 + '1']

HOSTILE_FLOATS = [math.nan, math.inf, -math.inf, 0.0, -0.0, 1e308, -1e308, 5e-324, 1e-300,
                  2.0 ** 63, -(2.0 ** 63), 1e20]
HOSTILE_INTS = [0, -1, 1, 2 ** 31 - 1, 2 ** 31, -(2 ** 31) - 1, 2 ** 63 - 1, 2 ** 63, 2 ** 64,
                -(2 ** 63) - 1, 10 ** 30, 10 ** 400]

scalars = st.one_of(
    st.none(), st.booleans(),
    st.sampled_from(HOSTILE_INTS), st.integers(min_value=-10 ** 6, max_value=10 ** 6),
    st.sampled_from(HOSTILE_FLOATS), st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(HOSTILE_STRINGS), st.text(max_size=12),
)

values = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=4),
                            st.dictionaries(st.one_of(st.text(max_size=8), scalars), inner,
                                            max_size=3)),
    max_leaves=8)


def _paths(node, prefix=()):
    """Every (path) to a value inside ``node`` (dict keys and list indices)."""
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


def _get(node, path):
    for k in path:
        node = node[k]
    return node


def _set(root, path, value):
    if not path:
        return value
    _get(root, path[:-1])[path[-1]] = value
    return root


def _nearby_number(value):
    """Strategy of numbers near ``value`` and across the edges of its range."""
    if isinstance(value, bool):
        return st.sampled_from([not value, 0, 1, 'true', 'True'])
    if isinstance(value, int):
        return st.one_of(st.sampled_from([-value, value + 1, value - 1, value * 10 ** 6]),
                         st.floats(allow_nan=True, allow_infinity=True),
                         st.sampled_from(HOSTILE_INTS))
    whole = [float(int(value))] if math.isfinite(value) else []   # a value already mutated
    return st.one_of(st.sampled_from([-value, value * 1e6, value * 1e-6, value + 1e-12,
                                      *whole, str(value)]),
                     st.sampled_from(HOSTILE_FLOATS), st.floats(allow_nan=True,
                                                                allow_infinity=True))


@st.composite
def mutated_data(draw, base):
    """Draw ``base`` (loaded YAML) with one to four mutations: values, keys, types, nesting."""
    import copy
    data = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 4))):
        paths = list(_paths(data))
        path = draw(st.sampled_from(paths))
        target = _get(data, path)
        op = draw(st.sampled_from(['replace', 'nearby', 'delete', 'add_key', 'wrap',
                                   'deep', 'list_len', 'swap_type']))
        if op == 'replace':
            data = _set(data, path, draw(values))
        elif op == 'nearby' and isinstance(target, (int, float)):
            data = _set(data, path, draw(_nearby_number(target)))
        elif op == 'nearby' and isinstance(target, list) and target:
            i = draw(st.integers(0, len(target) - 1))
            if isinstance(target[i], (int, float)):
                target[i] = draw(_nearby_number(target[i]))
        elif op == 'delete' and path:
            parent = _get(data, path[:-1])
            del parent[path[-1]]
        elif op == 'add_key' and isinstance(target, dict):
            key = draw(st.one_of(st.sampled_from(['unknown', 'ros__parameters', 'file',
                                                  'profile', 'name', '/**', '']),
                                 st.text(max_size=10), scalars))
            target[key] = draw(values)
        elif op == 'wrap':
            data = _set(data, path, draw(st.sampled_from([[target], {'x': target},
                                                          {'ros__parameters': target}])))
        elif op == 'deep':
            depth = draw(st.integers(2, 60))
            value = target
            for _ in range(depth):
                value = [value]
            data = _set(data, path, value)
        elif op == 'list_len' and isinstance(target, list):
            n = draw(st.sampled_from([0, 1, len(target) - 1, len(target) + 1, 1000]))
            data = _set(data, path, (target * (n // max(1, len(target)) + 1))[:n]
                        if target else [0.0] * n)
        elif op == 'swap_type':
            data = _set(data, path, draw(st.sampled_from(
                [str(target), [target], None, {'a': 1}, 1, 1.5, True])))
    return data


def dump_yaml(data) -> bytes:
    """Dump ``data`` as YAML (safe types only); non-dumpable data becomes its repr."""
    try:
        return yaml.safe_dump(data, allow_unicode=True, sort_keys=False).encode('utf-8')
    except (yaml.YAMLError, RecursionError, ValueError):
        return repr(data).encode('utf-8', 'surrogatepass')


#: Text-level damage of a YAML file: syntax, encoding, size and nesting.
def _deep_text(depth: int, kind: str) -> bytes:
    if kind == 'flow':
        return b'a: ' + b'[' * depth + b']' * depth + b'\n'
    if kind == 'map':
        return b'a: ' + b'{b: ' * depth + b'1' + b'}' * depth + b'\n'
    depth = min(depth, 1000)        # block nesting: the text grows as depth^2
    return b''.join(b'  ' * i + b'k:\n' for i in range(depth)) + b'  ' * depth + b'v\n'


@st.composite
def damaged_bytes(draw, base: bytes, max_ops: int = 4):
    """Draw ``base`` with one to ``max_ops`` byte-level mutations (flips, cuts, fields...)."""
    data = bytearray(base)
    for _ in range(draw(st.integers(1, max_ops))):
        n = len(data)
        op = draw(st.sampled_from(['flip', 'truncate', 'insert', 'delete', 'overwrite',
                                   'duplicate', 'field']))
        pos = draw(st.integers(0, max(0, n - 1)))
        if op == 'flip' and n:
            data[pos] ^= 1 << draw(st.integers(0, 7))
        elif op == 'truncate':
            del data[pos:]
        elif op == 'insert':
            data[pos:pos] = draw(st.binary(min_size=1, max_size=16))
        elif op == 'delete':
            del data[pos:pos + draw(st.integers(1, 64))]
        elif op == 'overwrite' and n:
            chunk = draw(st.binary(min_size=1, max_size=16))
            data[pos:pos + len(chunk)] = chunk
        elif op == 'duplicate' and n:
            size = draw(st.integers(1, 256))
            data[pos:pos] = data[pos:pos + size]
        elif op == 'field' and n >= 8:
            width = draw(st.sampled_from([2, 4, 8]))
            pos = min(pos, n - width)
            value = draw(st.sampled_from([0, 1, 2 ** (8 * width) - 1, 2 ** (8 * width - 1),
                                          2 ** (8 * width - 1) - 1]))
            data[pos:pos + width] = value.to_bytes(width, 'little')
    return bytes(data)


@st.composite
def hostile_yaml(draw, base_data, base_text: bytes):
    """Draw a YAML file made from a real one: mutated data, damaged or pathological text."""
    kind = draw(st.sampled_from(['data'] * 6 + ['text', 'data+text', 'pathological']))
    if kind == 'pathological':
        which = draw(st.sampled_from(['deep', 'anchors', 'binary', 'bom', 'tags', 'empty',
                                      'dup_keys', 'big']))
        if which == 'deep':
            return _deep_text(draw(st.sampled_from([50, 500, 5000, 50000])),
                              draw(st.sampled_from(['flow', 'map', 'block'])))
        if which == 'anchors':       # a "billion laughs" of aliases
            lines = [b'a0: &a0 [x, x, x, x, x, x, x, x, x, x]']
            for i in range(1, draw(st.integers(2, 6))):
                lines.append(b'a%d: &a%d [' % (i, i) + b', '.join([b'*a%d' % (i - 1)] * 10)
                             + b']')
            return b'\n'.join(lines) + b'\n' + base_text
        if which == 'binary':
            return draw(st.binary(max_size=200))
        if which == 'bom':
            return draw(st.sampled_from([b'\xef\xbb\xbf', b'\xff\xfe', b'\xfe\xff'])) + \
                base_text
        if which == 'tags':
            return draw(st.sampled_from([
                b'!!python/object/apply:os.system ["true"]\n',
                b'a: !!binary aGVsbG8=\n', b'a: !!set {x, y}\n', b'a: !!timestamp 2001-12-14\n',
                b'a: !custom 3\n', b'a: !!float nan\n', b'? [a, b]\n: 1\n',
            ])) + base_text
        if which == 'empty':
            return draw(st.sampled_from([b'', b'\n', b'---\n', b'--- \n...\n', b'# only\n',
                                         b'---\na: 1\n---\nb: 2\n']))
        if which == 'dup_keys':
            return base_text + b'\n' + base_text
        return base_text + b'# ' + b'x' * draw(st.sampled_from([10 ** 5, 10 ** 6])) + b'\n'
    if kind == 'text':
        return draw(damaged_bytes(base_text))
    text = dump_yaml(draw(mutated_data(base_data)))
    if kind == 'data+text':
        text = draw(damaged_bytes(text, max_ops=2))
    return text


# ------------------------------------------------------------------------ MCAP mutation
MCAP_MAGIC = b'\x89MCAP0\r\n'
OP_CHUNK = 0x06


def mcap_records(data: bytes) -> list[tuple[int, int, int]]:
    """(offset, opcode, content length) of each top-level record of an MCAP file."""
    out = []
    pos = len(MCAP_MAGIC)
    while pos + 9 <= len(data):
        op = data[pos]
        (length,) = struct.unpack_from('<Q', data, pos + 1)
        out.append((pos, op, length))
        if op == 0x02:            # footer: the closing magic follows
            break
        pos += 9 + length
    return out


#: A chunk record with no records in it: times 0, sizes 0, no compression.
EMPTY_CHUNK = bytes([OP_CHUNK]) + struct.pack('<Q', 40) + bytes(8 + 8 + 8 + 4) + \
    struct.pack('<I', 0) + struct.pack('<Q', 0)


@st.composite
def damaged_mcap(draw, base: bytes):
    """Draw a damaged MCAP file: cut, bit flips, a huge declared length, an empty chunk..."""
    records = mcap_records(base)
    op = draw(st.sampled_from(['bytes', 'bytes', 'cut_record', 'huge_length', 'empty_chunk',
                               'encoding', 'schema', 'drop_record', 'zero_length']))
    data = bytearray(base)
    if op == 'bytes' or not records:
        return draw(damaged_bytes(base))
    offset, code, length = draw(st.sampled_from(records))
    if op == 'cut_record':
        return bytes(data[:offset + draw(st.integers(0, 9 + length))])
    if op == 'huge_length':
        value = draw(st.sampled_from([2 ** 64 - 1, 2 ** 63, 2 ** 40, 2 ** 32, length + 1,
                                      length * 1000 + 1]))
        data[offset + 1:offset + 9] = struct.pack('<Q', value)
        return bytes(data)
    if op == 'zero_length':
        data[offset + 1:offset + 9] = struct.pack('<Q', 0)
        return bytes(data)
    if op == 'empty_chunk':
        data[offset:offset] = EMPTY_CHUNK
        return bytes(data)
    if op == 'drop_record':
        del data[offset:offset + 9 + length]
        return bytes(data)
    if op == 'encoding':
        old, new = draw(st.sampled_from([(b'ros2msg', b'ros2idl'), (b'ros2msg', b'jsonsch'),
                                         (b'cdr', b'cbr'), (b'cdr', b'\x00\x00\x00'),
                                         (b'ros2msg', b'\xff\xfe\x00abc')]))
        return bytes(data).replace(old, new)
    # schema: a message definition with another type's text or garbage, same length
    text = draw(st.sampled_from([b'float64 ', b'string<=', b'uint8[] ', b'#######', b'\xff']))
    i = bytes(data).find(b'float64 ')
    if i < 0:
        return draw(damaged_bytes(base))
    data[i:i + len(text)] = text
    return bytes(data)

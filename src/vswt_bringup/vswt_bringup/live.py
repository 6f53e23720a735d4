"""A live view of a run: a Foxglove WebSocket server fed with the recorded CDR bytes.

``vswt run --live`` (and ``vswt replay --live``) start one :class:`LiveServer` beside the
recorder. Every recorded topic is advertised as a Foxglove channel with its ``ros2msg``
schema (every nested definition, the same text the bag holds) and message encoding
``cdr``; the bytes are streamed exactly as recorded, never re-encoded. The simulation time
is broadcast, so Foxglove's plots run on sim time.

What is streamed is decimated, never what is recorded: per topic, a message is streamed only
if its stamp is at least ``1 / rate_hz`` simulated seconds after the last one streamed
(the first always is). A client never slows the loop: ``Channel.log`` of foxglove-sdk
queues the bytes for each client and returns (a few microseconds); a client that does not
keep up loses the oldest queued messages (``message_backlog_size`` per client), and the
server keeps going. The SDK does not count those losses per message; the server notes
each time a client's queue overflowed (``overflows`` in :meth:`LiveServer.stats`).

The protocol is Foxglove's WebSocket protocol (subprotocol ``foxglove.sdk.v1``, and the
older ``foxglove.websocket.v1``); the server binds to 127.0.0.1 unless told otherwise.
"""

from __future__ import annotations

import errno
import logging
import math
import socket
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

DEFAULT_PORT = 8765
DEFAULT_RATE_HZ = 20.0
DEFAULT_HOST = '127.0.0.1'
#: Messages queued per client before the oldest are dropped (foxglove-sdk's backlog).
DEFAULT_BACKLOG = 4096
#: Wall seconds between two hand-overs of the streamed messages to the server. A message
#: handed over at once wakes the server's sending thread, and then the client, once per
#: message: on two cores each wake-up delays some hop of the lockstep graph. Handed over in
#: bursts, they wake both once per burst.
DEFAULT_FLUSH_INTERVAL_S = 0.05
#: Wall seconds the server stays up after its last burst when a client is watching, so the
#: burst can reach the client before the connection closes. foxglove-sdk has no way to
#: wait for a client's queue to drain; a client that is slower than this misses the end.
DEFAULT_CLOSE_LINGER_S = 0.25
_SDK_LOSSY_LOGGER = 'foxglove.websocket.connected_client.send_lossy'

#: Channels the live view adds to the recorded ones (never recorded): topic -> type.
#: ``/live/rotor_speed_ref`` is the rotor-speed reference of the run's region, computed from
#: each ``/truth/wind`` message by the function the reports use (:mod:`vswt_common.reference`).
DERIVED_TOPICS = {'/live/rotor_speed_ref': 'vswt_interfaces/msg/RotorSpeed'}
REFERENCE_TOPIC = '/live/rotor_speed_ref'
#: The wind the reference is computed from: the true hub-height wind, as the reports do.
REFERENCE_SOURCE = '/truth/wind'
_ROTOR_SPEED_SCHEMA = (
    'std_msgs/Header header\nfloat64 rotor_speed\n'
    '================================================================================\n'
    'MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n'
    '================================================================================\n'
    'MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n')


class LiveError(ValueError):
    """A live-view option that cannot be used; the message is one line with the fix."""


def require_sdk() -> Any:
    """Import foxglove-sdk, or raise :class:`LiveError` saying how to install it."""
    try:
        import foxglove
    except ImportError:
        raise LiveError('--live needs the foxglove-sdk package, which is not installed; '
                        'run `make setup` (it installs requirements.txt) or '
                        '`pip install foxglove-sdk`') from None
    return foxglove


def check_rate(rate_hz: float) -> float:
    """Check ``--live-rate``: a finite rate > 0 [Hz] of streamed messages per topic."""
    try:
        rate = float(rate_hz)
    except (TypeError, ValueError):
        raise LiveError(f'--live-rate {rate_hz!r} is not a number; give a rate in Hz > 0, '
                        'e.g. --live-rate 20') from None
    if not math.isfinite(rate) or rate <= 0.0:
        raise LiveError(f'--live-rate {rate_hz} is out of range; give a finite rate in Hz > 0, '
                        'e.g. --live-rate 20')
    return rate


def check_port(port: int, host: str = DEFAULT_HOST) -> int:
    """Check that ``host:port`` can be bound now (0 = any free port), before anything starts.

    Raises
    ------
    LiveError
        One line naming the port and the fix, for a port out of range or already taken.
    """
    try:
        port = int(port)
    except (TypeError, ValueError):
        raise LiveError(f'--live-port {port!r} is not a port number; give 1-65535, '
                        'or 0 for any free port') from None
    if not 0 <= port <= 65535:
        raise LiveError(f'--live-port {port} is out of range; give 1-65535, '
                        'or 0 for any free port')
    if port == 0:
        return 0
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise LiveError(f'--live-port {port}: {host}:{port} is already in use; '
                                'choose another port, or --live-port 0 for any free '
                                'one') from None
            raise LiveError(f'--live-port {port}: cannot bind {host}:{port}: '
                            f'{exc.strerror}') from None
    return port


def header_float(data: bytes) -> tuple[int, float]:
    """(stamp [ns], value) of a little-endian CDR message ``std_msgs/Header`` + one float64.

    This is the layout of ``Wind`` and ``RotorSpeed``: encapsulation header, stamp
    (int32 sec, uint32 nanosec), frame_id (uint32 length + bytes), padding to 8, float64.
    """
    if data[:2] != b'\x00\x01':
        raise ValueError('not little-endian CDR')
    sec, nsec, n = struct.unpack_from('<iII', data, 4)
    offset = 12 + n                       # payload offset after frame_id
    offset += -offset % 8
    return sec * 1_000_000_000 + nsec, struct.unpack_from('<d', data, 4 + offset)[0]


def header_float_cdr(stamp_ns: int, value: float) -> bytes:
    """Encode ``std_msgs/Header`` (empty frame_id) + one float64 as CDR (cf. header_float)."""
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return (b'\x00\x01\x00\x00' + struct.pack('<iII', sec, nsec, 1) + b'\x00\x00\x00\x00'
            + struct.pack('<d', value))


class _OverflowCounter(logging.Handler):
    """Counts foxglove-sdk's "outbox for client ... full" notices."""

    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.count = 0

    def emit(self, record: logging.LogRecord) -> None:
        if 'full' in record.getMessage():
            self.count += 1


@dataclass
class Decimator:
    """Per-topic decimation on simulation time.

    A message of a topic passes if its stamp is at least ``interval_ns`` after the last
    one that passed on that topic; the first always passes. Decisions depend on the stamps
    only, so the same run streams the same messages whatever the load.

    Parameters
    ----------
    rate_hz : float
        Highest rate streamed per topic [Hz of simulated time].
    """

    rate_hz: float
    _last: dict[str, int] = field(default_factory=dict)

    @property
    def interval_ns(self) -> int:
        """Least stamp interval between two streamed messages of a topic [ns]."""
        return int(round(1e9 / self.rate_hz))

    def keep(self, topic: str, stamp_ns: int) -> bool:
        """Whether the message of ``topic`` stamped ``stamp_ns`` is streamed."""
        last = self._last.get(topic)
        if last is not None and stamp_ns - last < self.interval_ns:
            return False
        self._last[topic] = stamp_ns
        return True


class LiveServer:
    """A Foxglove WebSocket server streaming recorded CDR messages, decimated.

    Parameters
    ----------
    port : int
        TCP port (0: any free port; :attr:`port` tells which).
    rate_hz : float
        Highest streamed rate per topic [Hz of simulated time].
    host : str
        Address to bind (127.0.0.1 by default: this machine only).
    name : str
        Server name shown by Foxglove.
    backlog : int
        Messages queued per client before the oldest are dropped.
    flush_interval : float
        Wall seconds between hand-overs of the messages that passed the decimation
        (:data:`DEFAULT_FLUSH_INTERVAL_S`; 0: each at once). What is streamed does not
        depend on it, only when.
    reference : callable, optional
        omega_ref [rad/s] of a wind speed [m/s], e.g. ``functools.partial(
        vswt_common.reference.reference_rotor_speed, region=2, params=turbine)``. If given,
        ``/live/rotor_speed_ref`` is streamed beside every streamed ``/truth/wind``.
    """

    def __init__(self, port: int = DEFAULT_PORT, rate_hz: float = DEFAULT_RATE_HZ,
                 host: str = DEFAULT_HOST, name: str = 'vswt',
                 backlog: int = DEFAULT_BACKLOG,
                 reference: Callable[[float], float] | None = None,
                 flush_interval: float = DEFAULT_FLUSH_INTERVAL_S):
        foxglove = require_sdk()
        self._fx = foxglove
        self.decimator = Decimator(check_rate(rate_hz))
        check_port(port, host)
        self._overflows = _OverflowCounter()
        lossy = logging.getLogger(_SDK_LOSSY_LOGGER)
        lossy.addHandler(self._overflows)
        if not lossy.isEnabledFor(logging.INFO):
            lossy.setLevel(logging.INFO)      # the SDK forwards only enabled levels
        lossy.propagate = False               # counted here, not printed on the console
        self._context = foxglove.Context()
        self._server = foxglove.start_server(
            name=name, host=host, port=int(port), context=self._context,
            capabilities=[foxglove.Capability.Time], supported_encodings=['cdr'],
            message_backlog_size=int(backlog))
        self.host = host
        self._port = int(self._server.port)
        self._channels: dict[str, Any] = {}
        self._last_time_ns = -1
        self.offered = 0        # messages offered (every recorded message of a topic)
        self.decimated = 0      # not streamed because of --live-rate
        self.streamed = 0       # handed to the server while a client was subscribed
        self.unwatched = 0      # passed the decimation with no client subscribed
        self._closed = False
        self._reference = reference
        self.flush_interval_ns = int(round(max(0.0, float(flush_interval)) * 1e9))
        self._pending: list[tuple[Any, bytes, int]] = []   # (channel, CDR bytes, stamp)
        self._pending_time_ns = -1                          # a time broadcast held back
        self._last_flush = time.monotonic_ns()
        if reference is not None:
            self.advertise(REFERENCE_TOPIC, DERIVED_TOPICS[REFERENCE_TOPIC], _ROTOR_SPEED_SCHEMA)

    @property
    def port(self) -> int:
        """The TCP port the server listens on."""
        return self._port

    @property
    def url(self) -> str:
        """The address to open in Foxglove ("Open connection")."""
        return f'ws://{self.host}:{self.port}'

    def advertise(self, topic: str, type_name: str, schema_text: str) -> None:
        """Advertise ``topic`` with its ``ros2msg`` schema (idempotent).

        Parameters
        ----------
        topic : str
            ROS topic name, e.g. ``/rotor_speed``.
        type_name : str
            ROS type, e.g. ``vswt_interfaces/msg/RotorSpeed``.
        schema_text : str
            The full message definition with every nested ``MSG:`` block.
        """
        if topic in self._channels or self._closed:
            return
        fx = self._fx
        self._channels[topic] = fx.Channel(
            topic, message_encoding='cdr', context=self._context,
            schema=fx.Schema(name=type_name, encoding='ros2msg',
                             data=schema_text.encode()))

    def offer(self, topic: str, stamp_ns: int, data: bytes) -> bool:
        """Stream one recorded message if the decimation lets it through.

        Returns whether it was handed to the server. Never blocks on a client.
        """
        channel = self._channels.get(topic)
        if channel is None or self._closed:
            return False
        self.offered += 1
        if not self.decimator.keep(topic, stamp_ns):
            self.decimated += 1
            return False
        if topic == REFERENCE_SOURCE and self._reference is not None:
            ref = self._channels[REFERENCE_TOPIC]
            if ref.has_sinks():
                stamp, wind_speed = header_float(data)
                self._pending.append((ref, header_float_cdr(stamp, self._reference(wind_speed)),
                                      int(stamp_ns)))
        if not channel.has_sinks():
            self.unwatched += 1
            self._flush_if_due()
            return False
        self._pending.append((channel, bytes(data), int(stamp_ns)))
        self.streamed += 1
        self._flush_if_due()
        return True

    def _flush_if_due(self) -> None:
        now = time.monotonic_ns()
        if now - self._last_flush >= self.flush_interval_ns:
            self.flush()

    def flush(self) -> None:
        """Hand every held message (and the last held time broadcast) to the server.

        The next burst is due a ``flush_interval`` after this one.
        """
        self._last_flush = time.monotonic_ns()
        pending, self._pending = self._pending, []
        for channel, data, stamp in pending:
            channel.log(data, log_time=stamp)
        if self._pending_time_ns >= 0:
            self._server.broadcast_time(self._pending_time_ns)
            self._pending_time_ns = -1

    def broadcast_time(self, stamp_ns: int) -> None:
        """Tell clients the simulation time, at most at the streaming rate."""
        if self._closed:
            return
        if self._last_time_ns < 0 or stamp_ns - self._last_time_ns >= \
                self.decimator.interval_ns:
            self._pending_time_ns = int(stamp_ns)     # sent with the next burst
            self._last_time_ns = stamp_ns
            self._flush_if_due()

    def stats(self) -> dict[str, Any]:
        """Return what was streamed: the ``live`` entry of the run's summary."""
        return {'url': self.url, 'rate_hz': self.decimator.rate_hz, 'offered': self.offered,
                'streamed': self.streamed, 'decimated': self.decimated,
                'unwatched': self.unwatched, 'overflows': self._overflows.count}

    def close(self, linger: float = DEFAULT_CLOSE_LINGER_S) -> None:
        """Stop the server (clients see the connection close).

        Parameters
        ----------
        linger : float
            Wall seconds to keep serving after the last burst, if a message was streamed
            to a client since the last burst (:data:`DEFAULT_CLOSE_LINGER_S`); 0 to stop
            at once.
        """
        if self._closed:
            return
        try:
            to_deliver = bool(self._pending) and self.streamed > 0
            self.flush()
            if to_deliver and linger > 0:
                time.sleep(linger)       # the SDK's sender has no drain to wait on
        finally:
            self._closed = True
        try:
            self._server.stop()
        finally:
            logging.getLogger(_SDK_LOSSY_LOGGER).removeHandler(self._overflows)

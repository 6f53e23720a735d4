"""The live view's server (vswt_bringup.live) against a client written to the protocol spec."""

import socket
import struct
import time
from functools import partial

import pytest

pytest.importorskip('foxglove')
from foxglove_ws_client import FoxgloveClient  # noqa: E402

from vswt_bringup.live import Decimator, LiveError, LiveServer, check_port, check_rate  # noqa: E402

# A message type with a nested definition, as the bag stores it (ros2msg, MSG: blocks).
SCHEMA = ('std_msgs/Header header\nfloat64 rotor_speed\n'
          '================================================================================\n'
          'MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n'
          '================================================================================\n'
          'MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n')
TYPE = 'vswt_interfaces/msg/RotorSpeed'
MS = 1_000_000


def cdr(stamp_ns, value):
    """Encode the message above as CDR (little endian, empty frame_id)."""
    sec, nsec = divmod(stamp_ns, 10**9)
    return (b'\x00\x01\x00\x00' + struct.pack('<iI', sec, nsec) + struct.pack('<I', 1)
            + b'\x00' + b'\x00' * 3 + struct.pack('<d', value))


def wait_for(predicate, timeout=20.0):
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, 'timed out'
        time.sleep(0.01)


def test_decimation_is_on_stamps_per_topic():
    d = Decimator(20.0)                               # 50 ms
    stamps = range(0, 200 * MS, 10 * MS)
    kept = [t for t in stamps if d.keep('/a', t)]
    assert kept == [0, 50 * MS, 100 * MS, 150 * MS]
    assert d.keep('/b', 10 * MS)                      # another topic has its own pace


def test_client_receives_decimated_cdr_bytes_and_time():
    server = LiveServer(port=0, rate_hz=20.0, flush_interval=0.0)
    client = None
    try:
        assert server.port > 0 and server.url.startswith('ws://127.0.0.1:')
        server.advertise('/rotor_speed', TYPE, SCHEMA)
        server.advertise('/other', TYPE, SCHEMA)
        client = FoxgloveClient(server.url, ['/rotor_speed']).start()
        assert client.subscribed.wait(20), 'no advertisement reached the client'
        wait_for(lambda: server._channels['/rotor_speed'].has_sinks())
        sent = {}
        for k in range(100):                          # 1 s at 100 Hz
            t = k * 10 * MS
            sent[t] = cdr(t, 0.1 * k)
            server.offer('/rotor_speed', t, sent[t])
            server.offer('/other', t, sent[t])
            server.broadcast_time(t)
        wait_for(lambda: len(client.received.messages.get('/rotor_speed', [])) >= 20)
        got = client.stop()
        assert got.error is None and got.subprotocol in ('foxglove.sdk.v1',
                                                         'foxglove.websocket.v1')
        assert '/other' in got.channels and '/other' not in got.messages  # not subscribed
        times = [t for t, _ in got.messages['/rotor_speed']]
        assert times == list(range(0, 1000 * MS, 50 * MS))
        assert all(data == sent[t] for t, data in got.messages['/rotor_speed'])
        values = [m.rotor_speed for _, m in got.decoded('/rotor_speed')]
        assert values == pytest.approx([0.1 * k for k in range(0, 100, 5)])
        assert got.times and got.times == sorted(got.times) and got.times[-1] == 950 * MS
        s = server.stats()
        assert s['decimated'] == 2 * 80 and s['streamed'] == 20 and s['unwatched'] == 20
    finally:
        if client:
            client.stop()
        server.close()


def test_streamed_messages_are_handed_over_in_bursts_in_order():
    """Held back until the flush interval or flush(); the same messages, in order."""
    server = LiveServer(port=0, rate_hz=1e9, flush_interval=3600.0)
    client = None
    try:
        server.advertise('/rotor_speed', TYPE, SCHEMA)
        client = FoxgloveClient(server.url, ['/rotor_speed']).start()
        assert client.subscribed.wait(20), 'no advertisement reached the client'
        wait_for(lambda: server._channels['/rotor_speed'].has_sinks())
        sent = [(k * 10 * MS, cdr(k * 10 * MS, 0.5 * k)) for k in range(10)]
        for t, data in sent:
            assert server.offer('/rotor_speed', t, data)
        time.sleep(0.3)
        assert not client.received.messages.get('/rotor_speed')    # held: no hand-over yet
        server.flush()
        wait_for(lambda: len(client.received.messages.get('/rotor_speed', [])) >= 10)
        assert client.stop().messages['/rotor_speed'] == sent
        assert server.stats()['streamed'] == 10
    finally:
        if client:
            client.stop()
        server.close()


def test_a_client_that_never_reads_does_not_block_the_server():
    server = LiveServer(port=0, rate_hz=1e9, backlog=16, flush_interval=0.0)
    client = None
    try:
        server.advertise('/rotor_speed', TYPE, SCHEMA)
        client = FoxgloveClient(server.url, ['/rotor_speed'], read_delay=1.0).start()
        wait_for(lambda: server._channels['/rotor_speed'].has_sinks())
        payload = cdr(0, 1.0) + bytes(4000)
        t0 = time.perf_counter()
        for k in range(20000):
            server.offer('/rotor_speed', k, payload)
        per_message = (time.perf_counter() - t0) / 20000
        # 80 MB to a client reading one frame a second: the server queues 16 and drops.
        assert per_message < 1e-3, f'{per_message * 1e6:.0f} us per message: blocked'
        assert server.stats()['streamed'] == 20000
        wait_for(lambda: server.stats()['overflows'] >= 1, timeout=10)
    finally:
        if client:
            client.stop(timeout=3)
        server.close()


def test_taken_port_and_bad_rate_are_one_line_errors():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(LiveError, match=f'{port} is already in use') as err:
            check_port(port)
        assert '\n' not in str(err.value)
    for bad in (-1, 70000, 'x'):
        with pytest.raises(LiveError, match='--live-port'):
            check_port(bad)
    for bad in (0, -5, float('nan'), 'fast'):
        with pytest.raises(LiveError, match='--live-rate'):
            check_rate(bad)


def test_header_float_round_trip_and_frame_id_padding():
    from vswt_bringup.live import header_float, header_float_cdr
    data = header_float_cdr(3_250_000_000, 7.25)
    assert data == cdr(3_250_000_000, 7.25)
    assert header_float(data) == (3_250_000_000, 7.25)
    # frame_id 'hub' (length 4 with NUL): payload 8 + 4 + 4 = 16, already aligned
    framed = (b'\x00\x01\x00\x00' + struct.pack('<iII', 1, 5, 4) + b'hub\x00'
              + struct.pack('<d', 2.5))
    assert header_float(framed) == (1_000_000_005, 2.5)


def test_reference_channel_follows_the_wind(turbine):
    from vswt_bringup.live import REFERENCE_TOPIC
    from vswt_common.reference import optimal_rotor_speed, reference_rotor_speed
    server = LiveServer(port=0, rate_hz=100.0, flush_interval=0.0,
                        reference=partial(reference_rotor_speed, region=2, params=turbine))
    client = None
    try:
        server.advertise('/truth/wind', 'vswt_interfaces/msg/Wind',
                         SCHEMA.replace('rotor_speed', 'wind_speed'))
        client = FoxgloveClient(server.url, [REFERENCE_TOPIC, '/truth/wind']).start()
        assert client.subscribed.wait(20)
        wait_for(lambda: server._channels[REFERENCE_TOPIC].has_sinks()
                 and server._channels['/truth/wind'].has_sinks())
        for k in range(10):
            server.offer('/truth/wind', k * 10 * MS, cdr(k * 10 * MS, 7.0 + k))
        wait_for(lambda: len(client.received.messages.get(REFERENCE_TOPIC, [])) >= 10)
        got = client.stop().decoded(REFERENCE_TOPIC)
        assert [t for t, _ in got] == [k * 10 * MS for k in range(10)]
        assert [m.rotor_speed for _, m in got] == pytest.approx(
            [optimal_rotor_speed(7.0 + k, turbine) for k in range(10)], rel=1e-15)
    finally:
        if client:
            client.stop()
        server.close()

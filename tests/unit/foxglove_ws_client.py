"""A Foxglove WebSocket protocol client for tests, written to the published spec.

It knows nothing of foxglove-sdk or of vswt: it speaks the protocol of
github.com/foxglove/ws-protocol (docs/spec.md) with the ``websockets`` library, offering
the subprotocols ``foxglove.sdk.v1`` and ``foxglove.websocket.v1``:

- text frames are JSON: ``serverInfo``, ``advertise`` (channels with ``id``, ``topic``,
  ``encoding``, ``schemaName``, ``schemaEncoding``, ``schema``), ``unadvertise``, ...;
  the client sends ``{"op": "subscribe", "subscriptions": [{"id", "channelId"}]}``;
- binary frames start with an opcode byte: 0x01 message data (uint32 subscription id,
  uint64 log time [ns], then the payload), 0x02 time (uint64 [ns]); little endian.

Messages are decoded with the advertised ``ros2msg`` schema (``mcap_ros2``'s dynamic
CDR decoder), so a test checks what any Foxglove client would see.
"""

from __future__ import annotations

import asyncio
import json
import struct
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import websockets

SUBPROTOCOLS = ['foxglove.sdk.v1', 'foxglove.websocket.v1']
OP_MESSAGE_DATA, OP_TIME = 0x01, 0x02


@dataclass
class Received:
    """What the client got: channels by topic, messages by topic, server times."""

    server_info: dict = field(default_factory=dict)
    channels: dict[str, dict] = field(default_factory=dict)
    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)
    times: list[int] = field(default_factory=list)
    subprotocol: str | None = None
    ops: list[dict] = field(default_factory=list)   # every JSON message, in order
    error: BaseException | None = None

    def decoded(self, topic: str) -> list[tuple[int, Any]]:
        """(log time [ns], decoded message) of a topic, with its advertised schema."""
        from mcap_ros2._dynamic import generate_dynamic
        ch = self.channels[topic]
        assert ch['encoding'] == 'cdr' and ch['schemaEncoding'] == 'ros2msg', ch
        decode = generate_dynamic(ch['schemaName'], ch['schema'])[ch['schemaName']]
        return [(t, decode(data)) for t, data in self.messages.get(topic, [])]


class FoxgloveClient:
    """Connect in a background thread, subscribe to topics as they are advertised.

    Parameters
    ----------
    url : str
        ``ws://127.0.0.1:PORT``.
    topics : list of str
        Topics to subscribe to.
    connect_timeout : float
        Wall seconds to keep retrying the connection (the server may start later).
    read_delay : float
        Wall seconds to sleep after each received frame (a slow client), 0 for none.
    """

    def __init__(self, url: str, topics: list[str], connect_timeout: float = 30.0,
                 read_delay: float = 0.0):
        self.url = url
        self.topics = list(topics)
        self.connect_timeout = connect_timeout
        self.read_delay = read_delay
        self.received = Received()
        self.connected = threading.Event()
        self.subscribed = threading.Event()
        self.resubscribed = 0     # subscriptions the server refused once and got again
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> FoxgloveClient:
        """Start the client thread."""
        self._thread.start()
        return self

    def stop(self, timeout: float = 10.0) -> Received:
        """Disconnect and return what was received."""
        self._stop.set()
        self._thread.join(timeout)
        return self.received

    def _run(self) -> None:
        try:
            asyncio.run(self._main())
        except BaseException as exc:  # reported to the test through .received.error
            self.received.error = exc

    async def _connect(self):
        deadline = time.monotonic() + self.connect_timeout
        while True:
            try:
                return await websockets.connect(self.url, subprotocols=SUBPROTOCOLS,
                                                max_size=None, open_timeout=5,
                                                close_timeout=0.25)
            except (OSError, websockets.exceptions.InvalidHandshake):
                if time.monotonic() > deadline or self._stop.is_set():
                    raise
                await asyncio.sleep(0.05)

    async def _main(self) -> None:
        ws = await self._connect()
        self.received.subprotocol = ws.subprotocol
        self.connected.set()
        next_sub = 1
        sub_topic: dict[int, str] = {}
        # One receive per frame, no timeout around it (a wait_for per frame costs a task and
        # a timer, a large share of the client's CPU at hundreds of frames a second); a
        # watcher closes the socket when stop() is called, which ends the receive.
        watcher = asyncio.ensure_future(self._close_when_stopped(ws))
        try:
            while not self._stop.is_set():
                try:
                    frame = await ws.recv()
                except websockets.exceptions.ConnectionClosed:
                    return
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    self.received.ops.append(msg)
                    if msg.get('op') == 'serverInfo':
                        self.received.server_info = msg
                    elif msg.get('op') == 'status' and \
                            'Unknown channel ID' in msg.get('message', ''):
                        # foxglove-sdk 0.30 can answer a subscription sent right after an
                        # advertisement with this while it registers the channel: ask again
                        channel_id = int(msg['message'].rsplit(':', 1)[1])
                        topic = next((c['topic'] for c in self.received.channels.values()
                                      if c['id'] == channel_id), None)
                        if topic is not None:
                            await asyncio.sleep(0.05)
                            old = [k for k, t in sub_topic.items() if t == topic]
                            for k in old:
                                del sub_topic[k]
                            sub_topic[next_sub] = topic
                            await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                                {'id': next_sub, 'channelId': channel_id}]}))
                            next_sub += 1
                            self.resubscribed += 1
                    elif msg.get('op') == 'advertise':
                        subs = []
                        for ch in msg['channels']:
                            self.received.channels[ch['topic']] = ch
                            if ch['topic'] in self.topics:
                                subs.append({'id': next_sub, 'channelId': ch['id']})
                                sub_topic[next_sub] = ch['topic']
                                next_sub += 1
                        if subs:
                            await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))
                        if set(self.topics) <= set(sub_topic.values()):
                            self.subscribed.set()
                elif frame[0] == OP_MESSAGE_DATA:
                    sub_id, log_time = struct.unpack_from('<IQ', frame, 1)
                    topic = sub_topic[sub_id]
                    self.received.messages.setdefault(topic, []).append(
                        (log_time, bytes(frame[13:])))
                elif frame[0] == OP_TIME:
                    self.received.times.append(struct.unpack_from('<Q', frame, 1)[0])
                if self.read_delay:     # a slow reader, but one that stops when told
                    end = time.monotonic() + self.read_delay
                    while not self._stop.is_set() and time.monotonic() < end:
                        await asyncio.sleep(0.02)
        finally:
            watcher.cancel()
            await ws.close()

    async def _close_when_stopped(self, ws) -> None:
        while not self._stop.is_set():
            await asyncio.sleep(0.05)
        await ws.close()

"""Message delivery between the nodes of one process, without DDS (composed runs).

Whether a subscription's callback takes the message alone is rclpy's private
``Subscription._callback_type``, read through :mod:`vswt_common.rclpy_private` (the one
module that touches rclpy's privates; ``Subscription.raw`` is public).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

#: A local subscription of a topic: (its callback, whether raw, the copier of a message).
RouteEntry = tuple[Callable[[Any], None], bool, Callable[[Any], Any]]
#: A step of a CDR walk (:func:`_cdr_plan`): a kind letter, then sizes, counts or plans.
PlanStep = tuple[Any, ...]


class LocalBus:
    """Message delivery between the nodes of one process, without DDS (composed runs).

    Every publisher of the nodes is wrapped: a message whose matched subscriptions all
    belong to these nodes goes straight into a FIFO queue, one entry per subscription,
    as a copy made at publish time (a raw subscription, i.e. the recorder, gets the CDR
    bytes of :func:`rclpy.serialization.serialize_message`); :func:`spin_until_finished`
    calls the callbacks in queue order. A topic with any subscription elsewhere (another
    process), or none at all, is published through DDS as usual, so the graph, the QoS,
    discovery and the recorder's view of the topics are unchanged; only the per-message
    cost of the middleware (serialize, write, take, deserialize, executor dispatch) goes.
    Lockstep makes the order deterministic either way: inputs are matched by stamp.
    """

    #: rclpy's own topics, never routed.
    SKIP = ('/rosout', '/parameter_events')

    def __init__(self, nodes: Sequence):
        from collections import deque
        self.nodes = list(nodes)
        self.names = {(n.get_namespace(), n.get_name()) for n in self.nodes}
        self.queue: deque[tuple[Callable[[Any], None], Any]] = deque()
        self.delivered = 0
        self._routes: dict = {}      # publisher -> (matched count, route or None)
        self._copiers: dict = {}
        for node in self.nodes:
            for pub in list(node.publishers):
                if pub.topic_name not in self.SKIP:
                    self._wrap(node, pub)

    def _wrap(self, node, pub) -> None:
        from rclpy.serialization import serialize_message
        original = pub.publish

        def publish(msg) -> None:
            matched = pub.get_subscription_count()
            cached = self._routes.get(pub)
            route = cached[1] if cached is not None and cached[0] == matched \
                else self._route(node, pub, matched)
            if route is None or isinstance(msg, (bytes, bytearray, memoryview)):
                original(msg)
                return
            data = None
            append = self.queue.append
            for callback, raw, copier in route:
                if raw:
                    if data is None:
                        data = copier(serialize_message(msg))
                    append((callback, data))
                else:
                    append((callback, copier(msg)))

        pub.publish = publish

    def _route(self, node, pub, matched: int) -> list[RouteEntry] | None:
        """Return (callback, raw, copier) of every local subscription of pub's topic, or None."""
        route = self._local_route(node, pub, matched)
        self._routes[pub] = (matched, route)
        return route

    def _local_route(self, node, pub, matched: int) -> list[RouteEntry] | None:
        """Return the route of pub's topic if every subscriber is local and routable."""
        from .rclpy_private import takes_message_only
        topic = pub.topic_name
        route: list[RouteEntry] = []
        for n in self.nodes:
            for sub in n.subscriptions:
                if sub.topic_name != topic:
                    continue
                if not takes_message_only(sub):
                    return None
                if sub.raw:
                    cleaner = self._cleaner(pub.msg_type)
                    if cleaner is None:
                        return None
                    route.append((sub.callback, True, cleaner))
                else:
                    route.append((sub.callback, False, self._copier(pub.msg_type)))
        infos = node.get_subscriptions_info_by_topic(topic)
        local = all((i.node_namespace, i.node_name) in self.names for i in infos)
        if not (matched > 0 and local and len(infos) == matched == len(route)):
            return None
        return route

    def _cleaner(self, msg_type):
        key = ('clean', msg_type)
        if key not in self._copiers:
            self._copiers[key] = cdr_padding_cleaner(msg_type)
        return self._copiers[key]

    def _copier(self, msg_type):
        copier = self._copiers.get(msg_type)
        if copier is None:
            copier = self._copiers[msg_type] = message_copier(msg_type)
        return copier

    def drain(self, budget_s: float = 0.002) -> None:
        """Deliver queued messages for up to about ``budget_s`` (or until the queue is empty)."""
        queue = self.queue
        popleft = queue.popleft
        deadline = time.monotonic() + budget_s
        n = 0
        while queue:
            callback, msg = popleft()
            callback(msg)
            n += 1
            if not n & 63 and time.monotonic() > deadline:
                break
        self.delivered += n


def message_copier(msg_type) -> Callable:
    """Return a function returning a copy of a ``msg_type`` message (nested messages copied too).

    Copies the slots one by one (no ``__init__``, no serialization): a few microseconds for
    a vswt message. Arrays are copied; strings and numbers are immutable.
    """
    import array

    from rosidl_parser.definition import AbstractNestedType, NamespacedType
    slots = [s for s in msg_type.__slots__ if s != '_check_fields']
    plain, nested, arrays = [], [], []
    for slot, kind in zip(slots, msg_type.SLOT_TYPES, strict=False):
        if isinstance(kind, NamespacedType):
            module = __import__('.'.join(kind.namespaces), fromlist=[kind.name])
            nested.append((slot, message_copier(getattr(module, kind.name))))
        elif isinstance(kind, AbstractNestedType):
            if isinstance(kind.value_type, NamespacedType):
                module = __import__('.'.join(kind.value_type.namespaces),
                                    fromlist=[kind.value_type.name])
                inner = message_copier(getattr(module, kind.value_type.name))
                nested.append((slot, lambda seq, inner=inner: [inner(m) for m in seq]))
            else:
                arrays.append(slot)
        else:
            plain.append(slot)
    new = msg_type.__new__
    setter = object.__setattr__
    import copy as _copy

    def copy(msg):
        out = new(msg_type)
        setter(out, '_check_fields', False)
        for slot in plain:
            setter(out, slot, getattr(msg, slot))
        for slot in arrays:
            value = getattr(msg, slot)
            setter(out, slot, value.copy() if hasattr(value, 'copy') else
                   (array.array(value.typecode, value) if isinstance(value, array.array)
                    else _copy.copy(value)))
        for slot, inner in nested:
            setter(out, slot, inner(getattr(msg, slot)))
        return out

    return copy


_PRIMITIVE_SIZES = {
    'boolean': 1, 'octet': 1, 'char': 1, 'uint8': 1, 'int8': 1, 'int16': 2, 'uint16': 2,
    'int32': 4, 'uint32': 4, 'float': 4, 'int64': 8, 'uint64': 8, 'double': 8,
}


def _cdr_plan(msg_type) -> list[PlanStep] | None:
    """Return the field layout of ``msg_type`` as CDR walking steps, or None if not supported.

    Steps: ('p', size, count) primitives, ('s',) a string, ('S', size) a sequence of
    primitives, ('SS',) a sequence of strings, ('M', plan, count) nested messages.
    Neighbouring primitives of one size are merged (no padding between them).
    """
    from rosidl_parser.definition import (
        AbstractSequence,
        AbstractString,
        Array,
        BasicType,
        NamespacedType,
    )

    def nested(kind):
        module = __import__('.'.join(kind.namespaces), fromlist=[kind.name])
        return _cdr_plan(getattr(module, kind.name))

    plan: list[PlanStep] = []
    for kind in msg_type.SLOT_TYPES:
        count = 1
        if isinstance(kind, Array):
            count, kind = kind.size, kind.value_type
            if not isinstance(kind, BasicType):
                return None
        if isinstance(kind, BasicType):
            size = _PRIMITIVE_SIZES.get(kind.typename)
            if size is None:
                return None
            if plan and plan[-1][0] == 'p' and plan[-1][1] == size:
                plan[-1] = ('p', size, plan[-1][2] + count)
            else:
                plan.append(('p', size, count))
        elif isinstance(kind, AbstractString) and type(kind).__name__.endswith('String') \
                and 'WString' not in type(kind).__name__:
            plan.append(('s',))
        elif isinstance(kind, NamespacedType):
            inner = nested(kind)
            if inner is None:
                return None
            plan.extend(inner)
        elif isinstance(kind, AbstractSequence):
            value = kind.value_type
            if isinstance(value, BasicType) and value.typename in _PRIMITIVE_SIZES:
                plan.append(('S', _PRIMITIVE_SIZES[value.typename]))
            elif isinstance(value, AbstractString) and 'WString' not in type(value).__name__:
                plan.append(('SS',))
            elif isinstance(value, NamespacedType):
                inner = nested(value)
                if inner is None:
                    return None
                plan.append(('M', inner))
            else:
                return None
        else:
            return None
    return plan


def cdr_padding_cleaner(msg_type):
    """Return a function zeroing the alignment padding of a serialized ``msg_type`` (plain CDR).

    :func:`rclpy.serialization.serialize_message` leaves the padding between fields
    uninitialized; DDS sends zeros there. Cleaning makes the bytes a local delivery gives
    the recorder the bytes DDS gives it. Returns None for a type it cannot walk.
    """
    import struct
    plan = _cdr_plan(msg_type)
    if plan is None:
        return None
    u32 = struct.Struct('<I').unpack_from

    def walk(data, plan, pos, pads):
        for step in plan:
            op = step[0]
            if op == 'p':
                size = step[1]
                pad = -pos % size
                if pad:
                    pads.append((pos, pad))
                    pos += pad
                pos += size * step[2]
            elif op == 's':
                pad = -pos % 4
                if pad:
                    pads.append((pos, pad))
                    pos += pad
                pos += 4 + u32(data, 4 + pos)[0]
            else:
                pad = -pos % 4
                if pad:
                    pads.append((pos, pad))
                    pos += pad
                n = u32(data, 4 + pos)[0]
                pos += 4
                if op == 'S':
                    size = step[1]
                    if n and size > 4:
                        pad = -pos % size
                        if pad:
                            pads.append((pos, pad))
                            pos += pad
                    pos += n * size
                elif op == 'SS':
                    for _ in range(n):
                        pad = -pos % 4
                        if pad:
                            pads.append((pos, pad))
                            pos += pad
                        pos += 4 + u32(data, 4 + pos)[0]
                else:
                    for _ in range(n):
                        pos = walk(data, step[1], pos, pads)
        return pos

    def clean(data: bytes) -> bytes:
        if len(data) < 4 or data[0] != 0 or data[1] != 1:
            return data                     # not little-endian plain CDR: leave as is
        pads: list = []
        try:
            end = walk(data, plan, 0, pads)
        except struct.error:
            return data
        if 4 + end != len(data):
            return data                     # a layout we did not expect: leave as is
        dirty = [(p, n) for p, n in pads if any(data[4 + p:4 + p + n])]
        if not dirty:
            return data
        out = bytearray(data)
        for p, n in dirty:
            out[4 + p:4 + p + n] = bytes(n)
        return bytes(out)

    return clean

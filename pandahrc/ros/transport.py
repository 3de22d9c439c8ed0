"""How the 1 kHz messages are made and read: the fast path (fixed-layout CDR bytes) or the ordinary one.

Both paths carry the same standard types on the same topics through the same DDS; only the
Python side differs:

- ``fast``: :class:`Outlet` publishes ``codec.encode(...)`` with ``Publisher.publish(bytes)``;
  :func:`subscribe` takes ``raw=True`` bytes and reads them with ``codec.decode``. Bytes of
  another layout (other joint names, a frame_id of another length, a longer array) are
  deserialized by rclpy and read by ``codec.from_message``: never misread.
- ``ordinary``: message objects through ``codec.message`` / ``codec.from_message``.

The callback receives the same typed sample either way, so a node's behaviour (and a lockstep
run's digest) does not depend on the path. The parameter :data:`TRANSPORT_PARAMETER` selects
it per node; the environment variable ``PANDAHRC_TRANSPORT`` sets the default.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numpy as np
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray

from pandahrc.ros.codecs import FixedLayoutCodec, Float64MultiArrayCodec
from pandahrc.ros.conventions import MessageRejected
from pandahrc.ros.parameters import ParameterSpec, one_of

STATE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
"""QoS of every 1 kHz topic (state, commands, estimates): reliable, keep last 10."""

TRANSPORTS = ("fast", "ordinary")
TRANSPORT_ENV = "PANDAHRC_TRANSPORT"


def default_transport() -> str:
    """``PANDAHRC_TRANSPORT`` if set (``fast`` or ``ordinary``), else ``fast``."""
    value = os.environ.get(TRANSPORT_ENV, "fast").strip() or "fast"
    if value not in TRANSPORTS:
        raise ValueError(f"{TRANSPORT_ENV} must be one of {', '.join(TRANSPORTS)}, got {value!r}")
    return value


TRANSPORT_PARAMETER = ParameterSpec(
    "transport",
    default_transport(),
    "1 kHz message path: fast (fixed-layout CDR bytes) or ordinary (rclpy message objects); "
    "same bytes on the wire",
    one_of(*TRANSPORTS),
    read_only=True,
)


class Outlet:
    """A publisher of one codec's layout; ``publish(*values)`` takes the codec's ``encode`` arguments."""

    def __init__(
        self, node: Node, codec: FixedLayoutCodec[Any], topic: str, qos: QoSProfile | int, fast: bool
    ) -> None:
        self.publisher = node.create_publisher(codec.msg_type, topic, qos)
        self.topic, self.fast = topic, fast
        self.set_codec(codec)

    def set_codec(self, codec: FixedLayoutCodec[Any]) -> None:
        """Publish another layout of the same type from now on (e.g. a longer array)."""
        if codec.msg_type is not self.publisher.msg_type:
            raise TypeError(
                f"{self.topic}: codec of {codec.msg_type.__name__}, publisher of "
                f"{getattr(self.publisher.msg_type, '__name__', self.publisher.msg_type)}"
            )
        self.codec = codec
        make = codec.encode if self.fast else codec.message
        publish = self.publisher.publish

        def send(*values: Any, **named: Any) -> None:
            publish(make(*values, **named))

        self.publish = send

    def get_subscription_count(self) -> int:
        return self.publisher.get_subscription_count()


class ArrayOutlet:
    """A Float64MultiArray publisher whose length may change between messages (one layout per
    length, made on first use): ``publish(values)``; the one dimension is ``label`` with the length."""

    def __init__(self, node: Node, topic: str, label: str, qos: QoSProfile | int, fast: bool) -> None:
        self.publisher = node.create_publisher(Float64MultiArray, topic, qos)
        self.topic, self.label, self.fast = topic, label, fast
        self._codecs: dict[int, Float64MultiArrayCodec] = {}

    def publish(self, values: np.ndarray) -> None:
        n = len(values)
        codec = self._codecs.get(n)
        if codec is None:
            codec = self._codecs[n] = Float64MultiArrayCodec(n, ((self.label, n, n),))
        self.publisher.publish(codec.encode(values) if self.fast else codec.message(values))

    def get_subscription_count(self) -> int:
        return self.publisher.get_subscription_count()


def _reader(
    codec: FixedLayoutCodec[Any],
    fast: bool,
    callback: Callable[[Any], None],
    refuse: Callable[[str], None],
) -> Callable[[Any], None]:
    """``take(data)``: the bytes (fast) or the message (ordinary) as a sample to ``callback``, or
    the reason to ``refuse``."""
    from_message = codec.from_message
    if fast:
        decode, msg_type = codec.decode, codec.msg_type

        def take_bytes(data: bytes) -> None:
            sample = decode(data)
            if sample is None:
                try:
                    sample = from_message(deserialize_message(data, msg_type))
                except MessageRejected as exc:
                    refuse(str(exc))
                    return
            callback(sample)

        return take_bytes

    def take_message(msg: Any) -> None:
        try:
            sample = from_message(msg)
        except MessageRejected as exc:
            refuse(str(exc))
            return
        callback(sample)

    return take_message


def _warn_refused(node: Node, topic: str) -> Callable[[str], None]:
    logger = node.get_logger()

    def on_rejected(reason: str) -> None:
        logger.warning(f"{topic}: refused: {reason}", throttle_duration_sec=1.0)

    return on_rejected


def subscribe(
    node: Node,
    codec: FixedLayoutCodec[Any],
    topic: str,
    callback: Callable[[Any], None],
    qos: QoSProfile | int,
    fast: bool,
    on_rejected: Callable[[str], None] | None = None,
) -> Any:
    """Subscribe ``callback(sample)`` to ``topic``; a message ``codec.from_message`` refuses goes to
    ``on_rejected(reason)`` (default: a throttled warning) and never to ``callback``."""
    refuse = on_rejected if on_rejected is not None else _warn_refused(node, topic)
    take = _reader(codec, fast, callback, refuse)
    return node.create_subscription(codec.msg_type, topic, take, qos, raw=fast)


POLLED_DEPTH = 1000
"""QoS depth of a :class:`PolledInputs` subscription: what it holds between two drains (1 s of a
1 kHz topic)."""


class PolledInputs:
    """Subscriptions that no executor takes: :meth:`drain` takes every message they hold, in order.

    The EventsExecutor queues one event per delivered message and wakes the process for each;
    when a process cannot keep up, that queue grows without bound (~140 bytes per message it is
    behind) while the subscription itself keeps only its QoS depth, so every queued event takes an
    old message and a service request waits behind the backlog. Polled from a timer instead, a
    node pays one wake per drain and its memory is bounded by ``POLLED_DEPTH`` per topic: what
    does not fit between two drains is dropped by DDS (counted by the caller from the stamps).

    The subscriptions belong to a companion node ``<node>_inputs`` that is never added to an
    executor; topic names are resolved (and remapped) by ``node``, so they are the ones ``node``
    would subscribe.
    """

    def __init__(self, node: Node) -> None:
        self.node = node
        self.reader = rclpy.create_node(
            f"{node.get_name()}_inputs",
            namespace=node.get_namespace(),
            context=node.context,
            use_global_arguments=False,
            start_parameter_services=False,
        )
        self._inputs: list[tuple[Any, Callable[[Any], None]]] = []

    def add(
        self,
        codec: FixedLayoutCodec[Any],
        topic: str,
        callback: Callable[[Any], None],
        fast: bool,
        on_rejected: Callable[[str], None] | None = None,
    ) -> None:
        """Hold ``topic`` (reliable, keep last :data:`POLLED_DEPTH`) for ``callback(sample)``."""
        name = self.node.resolve_topic_name(topic)
        refuse = on_rejected if on_rejected is not None else _warn_refused(self.node, name)
        qos = QoSProfile(depth=POLLED_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        sub = self.reader.create_subscription(codec.msg_type, name, lambda _msg: None, qos, raw=fast)
        self._inputs.append((sub, _reader(codec, fast, callback, refuse)))

    def drain(self) -> int:
        """Take every held message, topic by topic in the order added, each in arrival order;
        the number taken."""
        taken = 0
        for sub, take in self._inputs:
            handle, msg_type, raw = sub.handle, sub.msg_type, sub.raw
            with handle:
                while True:
                    got = handle.take_message(msg_type, raw)
                    if got is None:
                        break
                    take(got[0])
                    taken += 1
        return taken

    def destroy(self) -> None:
        self.reader.destroy_node()

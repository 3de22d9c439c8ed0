"""Recorder: an rclpy node that records topics, as raw CDR bytes, into a rosbag2-compatible bag.

Composed in another process (what the scenario runner's ``--record PATH`` does)::

    from pandahrc.bags.recorder import Recorder
    rec = Recorder("scenario_recorder", "runs/push1", topics=None, exclude=r"^/ground_truth/",
                   use_sim_time=False)
    executor.add_node(rec)          # any executor (EventsExecutor, SingleThreaded, ...)
    ... spin until rec.ready() ...  # optional: every visible topic subscribed and matched
    ... run the experiment ...
    stats = rec.close()             # RecordStats: counts and drops per topic; file is finished
    rec.destroy_node()              # also closes, if close() was not called

Standalone (``pandahrc bag record``): :func:`record` spins a Recorder until ``--duration``,
Ctrl-C or SIGTERM and always finishes the file.

Behaviour:

* ``topics=None`` records every topic (hidden ``_``-topics excepted), ``topics=[...]`` the listed
  ones; ``exclude`` is a regular expression (``re.search``) removing topics from either.
* New topics are discovered every ``discovery_period`` seconds (wall time). A topic is
  subscribed once it has a publisher, with a QoS that matches all publishers (best-effort if any
  publisher is, transient-local only if all are), and re-subscribed if a later publisher needs
  a weaker QoS. ``offered_qos_profiles`` are those of the publishers.
* The subscriptions belong to a companion node ``<node>_inputs`` that no executor spins: DDS
  holds each topic's messages (its QoS depth, 1000 by default) and a timer on the recorder takes
  all of them every ``drain_period`` seconds (wall time, default 5 ms), so the process wakes 200
  times a second instead of once per message (a 1 kHz suite carries ~18 messages a
  millisecond). A drain sorts what it took by DDS receive time and only appends
  ``(channel, log_time, publish_time, bytes)`` to the writer's queue
  (:class:`~pandahrc.bags.writer.BagWriter`); a full queue drops and counts, never blocks.
  :meth:`Recorder.close` drains once more before it stops. With ``writer_thread=False`` each
  drain also writes what it queued, in the drain's thread (:meth:`BagWriter.pump`): for a
  process that runs everything in one thread without a deadline, as a lockstep chain does.
* ``log_time`` is the DDS receive time, or with ``use_sim_time=True`` ROS time: the latest
  ``/clock`` received before the message (by DDS receive time), what a node's time source
  would read when the message arrives; messages before the first ``/clock`` are logged at 0
  and counted. ``publish_time`` is the sender's DDS source time stamp.
* With ``tf_rate`` (Hz, default 100), ``/tf`` and ``/tf_static`` (``tf2_msgs/msg/TFMessage``) are
  written from the recorded ``/joint_states`` by forward kinematics
  (:class:`pandahrc.bags.tf_message.TfFromJointStates`, in the writer thread), so a viewer draws
  the robot from ``/robot_description`` and the bag alone; ``None`` writes no transforms.
"""

from __future__ import annotations

import contextlib
import operator
import re
import signal
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rclpy
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription
from rclpy.task import Future
from rosgraph_msgs.msg import Clock

from pandahrc.bags.errors import BagError
from pandahrc.bags.qos import profiles_to_yaml, subscription_qos
from pandahrc.bags.tf_message import (
    JOINT_STATES_TOPIC,
    TF_STATIC_TOPIC,
    TF_TOPIC,
    TF_TYPE,
    TfFromJointStates,
    tf_qos_yaml,
)
from pandahrc.bags.types import message_class, normalize_type
from pandahrc.bags.writer import BagWriter, WriteStats
from pandahrc.ros.codecs import ClockCodec
from pandahrc.ros.topics import is_hidden


@dataclass
class RecordStats(WriteStats):
    """Result of :meth:`Recorder.close`: what was written, plus what the recorder saw (JSON-friendly)."""

    skipped_before_clock: int = 0  # use_sim_time: messages logged at time 0, before the first /clock
    unknown_types: dict[str, str] = field(default_factory=dict)  # topic -> type not installed
    missing_topics: list[str] = field(default_factory=list)  # requested but never published

    def summary_line(self) -> str:
        """One human line, e.g. for the CLI."""
        text = (
            f"recorded {self.message_count} messages on {len(self.counts)} topics "
            f"({self.duration_s:.3f} s) to {self.path}"
        )
        if self.dropped:
            text += f"; DROPPED {self.dropped} (writer queue full)"
        if self.skipped_before_clock:
            text += f"; {self.skipped_before_clock} logged at t=0 before the first /clock"
        if self.unknown_types:
            text += f"; not recorded (type not installed): {', '.join(sorted(self.unknown_types))}"
        if self.missing_topics:
            text += f"; never published: {', '.join(self.missing_topics)}"
        return text


DRAIN_PERIOD = 0.005
"""Seconds of wall time between two drains by default: 5 messages a topic at 1 kHz in real time,
far inside the subscriptions' depth, and the writer's queue never waits long."""

LOCKSTEP_DRAIN_PERIOD = 0.02
"""The drain period of a recorder in a lockstep chain's own thread: 4x fewer drains, each taking
what 20 ms of the chain published (up to 200 messages a topic at a real-time factor of 10, a
fifth of the depth). Each drain also asks every subscription once for a message it does not
have; at 5 ms those empty takes were a quarter of the drain's cost (3 s of the teach_session
chain, three alternating runs: the drain 0.37-0.40 s instead of 0.45-0.55 s)."""

PENDING_CLOCKS = 1000
"""``/clock`` messages a recorder under sim time keeps for messages not yet taken (1 s at 1 kHz)."""


def _never_called(_msg: Any) -> None:
    """The callback of a subscription that no executor spins (rclpy requires one)."""


def _take_all(subscription: Subscription) -> list[tuple[bytes, dict[str, int]]]:
    """Every message ``subscription`` holds, raw, with its message info, in arrival order."""
    out = []
    handle, msg_type = subscription.handle, subscription.msg_type
    with handle:
        while (got := handle.take_message(msg_type, True)) is not None:
            out.append(got)
    return out


@dataclass
class _Recorded:
    type_name: str
    channel_id: int
    subscription: Subscription
    qos: QoSProfile
    publishers: int


class Recorder(Node):
    """Records topics into a bag (see the module docstring for the full contract)."""

    def __init__(
        self,
        node_name: str = "pandahrc_recorder",
        output_path: str | Path = "pandahrc_bag",
        topics: Sequence[str] | None = None,
        exclude: str | None = None,
        use_sim_time: bool = False,
        *,
        discovery_period: float = 0.25,
        queue_size: int = 200_000,
        depth: int = 1000,
        flush_period: float = 1.0,
        tf_rate: float | None = 100.0,
        drain_period: float = DRAIN_PERIOD,
        writer_thread: bool = True,
        **node_kwargs: Any,
    ) -> None:
        try:
            self._exclude = re.compile(exclude) if exclude else None
        except re.error as exc:
            raise BagError(f"bad --exclude regular expression {exclude!r}: {exc}") from None
        super().__init__(node_name, **node_kwargs)
        self._wanted = None if topics is None else [t if t.startswith("/") else "/" + t for t in topics]
        self._use_sim_time = bool(use_sim_time)
        self._depth = int(depth)
        self._tf_rate = tf_rate
        try:
            self._writer = BagWriter(
                output_path, queue_size=queue_size, flush_period=flush_period, threaded=writer_thread
            )
        except BaseException:
            super().destroy_node()
            raise
        self._pump = None if writer_thread else self._writer.pump
        # the subscriptions' node: never spun, its messages are taken by drain()
        self._reader = rclpy.create_node(
            f"{node_name}_inputs",
            context=self.context,
            use_global_arguments=False,
            start_parameter_services=False,
        )
        self._recorded: dict[str, _Recorded] = {}
        self._unknown: dict[str, str] = {}
        self._skipped = 0
        self._sim_ns = 0  # the latest /clock [ns] (use_sim_time), 0 before the first
        self._clock_codec = ClockCodec()
        self._pending_clocks: list[tuple[int, int]] = []  # received after every taken message
        self._clock_subscription: Subscription | None = None
        if self._use_sim_time:
            self._clock_subscription = self._create_clock_subscription()
        self._discovered_once = False
        self._stats: RecordStats | None = None
        self._steady = RosClock(clock_type=ClockType.STEADY_TIME)
        self._timer = self.create_timer(discovery_period, self.discover, clock=self._steady)
        self._drain_timer = self.create_timer(drain_period, self.drain, clock=self._steady)
        self.discover()

    # -- discovery -------------------------------------------------------------------------
    @property
    def output_path(self) -> Path:
        return self._writer.path

    def _wants(self, topic: str) -> bool:
        if self._wanted is not None:
            if topic not in self._wanted:
                return False
        elif is_hidden(topic):
            return False
        return not (self._exclude and self._exclude.search(topic))

    def discover(self) -> None:
        """Subscribe to new matching topics; adapt QoS to new publishers. Called periodically."""
        if self._stats is not None:
            return
        for topic, types in self.get_topic_names_and_types():
            if not types or topic in self._unknown or not self._wants(topic):
                continue
            known = self._recorded.get(topic)
            if known is not None and self.count_publishers(topic) == known.publishers:
                continue  # the count alone is cheap; the publishers' QoS only when it changed
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            if known is None:
                self._subscribe(topic, types, publishers)
            elif len(publishers) != known.publishers:
                self._adapt(topic, known, publishers)
        self._discovered_once = True

    def _subscribe(self, topic: str, types: list[str], publishers: list[Any]) -> None:
        type_name = normalize_type(types[0])
        if len(types) > 1:
            self.get_logger().warning(f"{topic} has several types {types}; recording {type_name}")
        try:
            cls = message_class(type_name)
        except BagError:
            self._unknown[topic] = type_name
            self.get_logger().warning(f"not recording {topic}: message type {type_name} is not installed")
            return
        offered = [p.qos_profile for p in publishers]
        type_hash = str(publishers[0].topic_type_hash)
        channel_id = self._writer.add_topic(
            topic, type_name, profiles_to_yaml(offered), "" if type_hash == "INVALID" else type_hash
        )
        qos = subscription_qos(offered, self._depth)
        sub = self._create_raw_subscription(cls, topic, channel_id, qos)
        self._recorded[topic] = _Recorded(type_name, channel_id, sub, qos, len(publishers))
        if topic == JOINT_STATES_TOPIC and type_name == "sensor_msgs/msg/JointState" and self._tf_rate:
            self._derive_tf(channel_id)

    def _derive_tf(self, joint_states_channel: int) -> None:
        derive = TfFromJointStates(float(self._tf_rate or 0.0))
        channels = {
            TF_TOPIC: self._writer.add_topic(TF_TOPIC, TF_TYPE, tf_qos_yaml(static=False)),
            TF_STATIC_TOPIC: self._writer.add_topic(TF_STATIC_TOPIC, TF_TYPE, tf_qos_yaml(static=True)),
        }

        def transforms(log_ns: int, data: bytes) -> list[tuple[int, bytes]]:
            return [(channels[topic], cdr) for topic, cdr in derive(log_ns, data)]

        self._writer.derive(joint_states_channel, transforms)

    def _adapt(self, topic: str, known: _Recorded, publishers: list[Any]) -> None:
        offered = [p.qos_profile for p in publishers]
        self._writer.update_topic_qos(topic, profiles_to_yaml(offered))
        known.publishers = len(publishers)
        needed = subscription_qos(offered, self._depth)
        weaker_reliability = (
            known.qos.reliability == ReliabilityPolicy.RELIABLE
            and needed.reliability == ReliabilityPolicy.BEST_EFFORT
        )
        weaker_durability = (
            known.qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
            and needed.durability == DurabilityPolicy.VOLATILE
        )
        if weaker_reliability or weaker_durability:
            self.drain()  # what the old subscription holds
            self._reader.destroy_subscription(known.subscription)
            known.subscription = self._create_raw_subscription(
                message_class(known.type_name), topic, known.channel_id, needed
            )
            known.qos = needed

    def _create_raw_subscription(
        self, cls: Any, topic: str, channel_id: int, qos: QoSProfile
    ) -> Subscription:
        return self._reader.create_subscription(cls, topic, _never_called, qos, raw=True)

    def _create_clock_subscription(self) -> Subscription:
        """The recorder's ROS time: ``/clock`` as the node's time source subscribes it, read from
        its raw bytes (without a ``Time`` object per recorded message)."""
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
        return self._reader.create_subscription(Clock, "/clock", _never_called, qos, raw=True)

    # -- recording -------------------------------------------------------------------------
    def drain(self) -> int:
        """Take every message the subscriptions hold and queue it for the writer, in DDS receive
        order; the number taken."""
        batch: list[tuple[int, int, int, bytes]] = []
        for rec in self._recorded.values():
            channel_id = rec.channel_id
            for data, info in _take_all(rec.subscription):
                batch.append((info["received_timestamp"], channel_id, info["source_timestamp"], data))
        batch.sort(key=operator.itemgetter(0))
        put = self._writer.put
        if self._clock_subscription is None:
            for received, channel_id, source, data in batch:
                put(channel_id, received, source, data)
            if self._pump is not None:
                self._pump()
            return len(batch)
        # every /clock received before a message taken above is taken now (it came earlier); a
        # later one waits for the messages received after it
        clocks = self._pending_clocks + self._clock_times(_take_all(self._clock_subscription))
        sim_ns, i, n = self._sim_ns, 0, len(clocks)
        for received, channel_id, source, data in batch:
            while i < n and clocks[i][0] <= received:
                sim_ns = clocks[i][1]
                i += 1
            if sim_ns == 0:
                self._skipped += 1
            put(channel_id, sim_ns, source, data)
        i = max(i, n - PENDING_CLOCKS)  # no message waits longer than that many clocks
        if i:
            sim_ns = clocks[i - 1][1]
        self._sim_ns, self._pending_clocks = sim_ns, clocks[i:]
        if self._pump is not None:
            self._pump()
        return len(batch)

    def _clock_times(self, taken: list[tuple[bytes, dict[str, int]]]) -> list[tuple[int, int]]:
        """``(receive time, simulated time)`` [ns] of each decodable ``/clock``, in receive order."""
        decode = self._clock_codec.decode
        out = []
        for data, info in taken:
            stamp = decode(data)
            if stamp is not None:
                out.append((info["received_timestamp"], stamp))
        return out

    def ready(self) -> bool:
        """True once every matching topic that has publishers is subscribed and matched.

        With an explicit topic list, every listed topic must be subscribed and matched.
        """
        self.discover()
        if not self._discovered_once:
            return False
        if self._wanted is not None:
            wanted = [t for t in self._wanted if self._wants(t) and t not in self._unknown]
            if any(t not in self._recorded for t in wanted):
                return False
        return all(r.subscription.get_publisher_count() > 0 for r in self._recorded.values())

    @property
    def recorded_topics(self) -> list[str]:
        return sorted(self._recorded)

    # -- closing -------------------------------------------------------------------------------
    def close(self) -> RecordStats:
        """Stop recording and finish the bag (summary, metadata); idempotent."""
        if self._stats is not None:
            return self._stats
        with contextlib.suppress(Exception):  # context already shut down: nothing left to take
            self.drain()
        with contextlib.suppress(Exception):
            self._reader.destroy_node()  # and its subscriptions
        for timer in (self._timer, self._drain_timer):
            with contextlib.suppress(Exception):
                self.destroy_timer(timer)
        written: WriteStats = self._writer.close()
        stats = RecordStats(
            path=written.path,
            mcap_path=written.mcap_path,
            counts=dict(written.counts),
            drops=dict(written.drops),
            start_ns=written.start_ns,
            end_ns=written.end_ns,
            skipped_before_clock=self._skipped,
            unknown_types=dict(self._unknown),
            missing_topics=[
                t for t in (self._wanted or []) if t not in self._recorded and t not in self._unknown
            ],
        )
        self._stats = stats
        if stats.dropped:
            self.get_logger().warning(
                f"recorder dropped {stats.dropped} messages (queue full): {stats.drops}"
            )
        return stats

    def destroy_node(self) -> None:
        try:
            self.close()
        finally:
            super().destroy_node()


def _make_executor() -> Any:
    try:
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    except ImportError:  # older rclpy
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor()


def record(
    output_path: str | Path,
    topics: Sequence[str] | None = None,
    exclude: str | None = None,
    duration: float | None = None,
    use_sim_time: bool = False,
    node_name: str = "pandahrc_bag_recorder",
) -> RecordStats:
    """Record until ``duration`` [s wall] elapsed, Ctrl-C or SIGTERM; the bag is always finished."""
    own_context = not rclpy.ok()
    if own_context:
        rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    done: Future = Future()

    def _on_signal(signum: int, frame: Any) -> None:
        if not done.done():
            done.set_result(signum)

    previous = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    recorder: Recorder | None = None
    stats: RecordStats | None = None
    executor = None
    try:
        recorder = Recorder(
            node_name,
            output_path,
            topics=topics,
            exclude=exclude,
            use_sim_time=use_sim_time,
            use_global_arguments=False,
        )
        executor = _make_executor()  # the EventsExecutor stops spinning on SIGINT/SIGTERM itself
        executor.add_node(recorder)
        deadline = None if duration is None else time.monotonic() + float(duration)
        while not done.done() and rclpy.ok():
            remaining = None if deadline is None else deadline - time.monotonic()
            if remaining is not None and remaining <= 0:
                break
            # always a finite timeout: EventsExecutor (rclpy 7.1.6) never returns without one
            executor.spin_until_future_complete(done, timeout_sec=min(0.5, remaining or 0.5))
    except KeyboardInterrupt:
        pass
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        stats = recorder.close() if recorder is not None else None
        if executor is not None and recorder is not None:
            with contextlib.suppress(Exception):  # executor already shut down by a signal
                executor.remove_node(recorder)
            executor.shutdown()
        if recorder is not None:
            recorder.destroy_node()
        if own_context:
            rclpy.try_shutdown()
    assert stats is not None
    return stats

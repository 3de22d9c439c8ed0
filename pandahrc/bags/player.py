"""Player: an rclpy node that republishes a bag's raw CDR bytes with the recorded timing.

Timing comes from ``log_time`` (what rosbag2 uses): message *k* is published at
``wall_start + (log_time_k - log_time_first) / rate``; the playback loop sleeps in between
(no executor needed, it publishes from the thread that calls :meth:`Player.play`).
Each topic gets a publisher of the recorded type with the QoS derived from the recorded
``offered_qos_profiles`` (:func:`~pandahrc.bags.qos.playback_qos`).

A topic whose message type is not installed here (e.g. ``/tf`` of ``tf2_msgs``, which the
recorder derives and PyPI does not carry) cannot get a publisher: it is left out and named in
:attr:`PlayStats.skipped`, as ``ros2 bag play`` ignores such a topic with a warning; when no
topic is left, :class:`BagError` says why.

Options mirror ``ros2 bag play``: ``rate``, ``clock_hz`` (publish ``/clock`` with the bag time at
that rate; the recorded ``/clock`` is then not replayed), ``topics``, ``remap`` (``{from: to}``),
``loop``, ``start_offset`` [s from the bag start], and ``wait_for_subscribers`` [s]: before the
first message, wait until every publisher is matched by a subscriber, at most that long, then
0.3 s more so the subscribers' side has matched too (discovery takes a moment; without it the
first messages go nowhere).

Caveat (rclpy 7.1.6): an ``EventsExecutor`` spinning in a *background* thread deadlocked when
the main thread published to one of its in-process subscriptions. Spinning it in the main thread
while :meth:`Player.start` plays in a background thread works; so does a separate process
(``pandahrc bag play``).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from pandahrc.bags.errors import BagError
from pandahrc.bags.qos import playback_qos
from pandahrc.bags.reader import BagReader

CLOCK_TOPIC = "/clock"
_SPIN_BEFORE_NS = 300_000  # sleep() overshoots; sleep until this close, then busy-wait


@dataclass
class PlayStats:
    """What one :meth:`Player.play` published."""

    counts: dict[str, int] = field(default_factory=dict)  # per *output* topic
    clock_messages: int = 0
    loops: int = 0
    wall_s: float = 0.0
    damage: str | None = None  # the bag was damaged: messages after the damage are missing
    skipped: dict[str, str] = field(default_factory=dict)  # topic -> its type, not installed here

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())


def parse_remaps(items: Sequence[str] | None) -> dict[str, str]:
    """``['a:=b', ...]`` -> ``{'/a': '/b'}``; :class:`BagError` for a malformed item."""
    out: dict[str, str] = {}
    for item in items or []:
        src, sep, dst = item.partition(":=")
        if not sep or not src or not dst:
            raise BagError(f"bad remap {item!r} (expected FROM:=TO)")
        out[src if src.startswith("/") else "/" + src] = dst if dst.startswith("/") else "/" + dst
    return out


def _sleep_until(target_ns: int, stop: threading.Event) -> bool:
    """Sleep until ``time.perf_counter_ns() >= target_ns``; ``False`` if ``stop`` was set.

    Coarse waits sleep; the last ``_SPIN_BEFORE_NS`` are a busy wait without system calls
    (``sleep`` overshoots by ~0.1 ms and yielding the CPU on a loaded machine costs milliseconds).
    """
    while True:
        remaining = target_ns - time.perf_counter_ns()
        if remaining <= _SPIN_BEFORE_NS:
            break
        if stop.is_set():
            return False
        if remaining > 20_000_000:
            stop.wait(0.01)
        else:
            time.sleep((remaining - _SPIN_BEFORE_NS) * 1e-9)
    while time.perf_counter_ns() < target_ns:
        pass
    return not stop.is_set()


class Player(Node):
    """Replays a bag (see the module docstring)."""

    def __init__(
        self,
        bag_path: str | Path,
        node_name: str = "pandahrc_player",
        *,
        rate: float = 1.0,
        clock_hz: float | None = None,
        topics: Sequence[str] | None = None,
        remap: Mapping[str, str] | None = None,
        loop: bool = False,
        start_offset: float = 0.0,
        wait_for_subscribers: float = 2.0,
        **node_kwargs: Any,
    ) -> None:
        if not rate > 0:
            raise BagError(f"--rate must be > 0, got {rate}")
        if clock_hz is not None and not clock_hz > 0:
            raise BagError(f"--clock rate must be > 0 Hz, got {clock_hz}")
        if start_offset < 0:
            raise BagError(f"--start-offset must be >= 0, got {start_offset}")
        self.bag = BagReader(bag_path)
        selected = self.bag.select_topics(topics)
        if clock_hz is not None:
            selected = [t for t in selected if t != CLOCK_TOPIC]
        classes, self.skipped = self._installed_classes(selected)
        selected = [t for t in selected if t in classes]
        super().__init__(node_name, **node_kwargs)
        self._remap = {k: v for k, v in (remap or {}).items()}
        self._topics = selected
        self._publishers_by_topic = {}
        for topic in selected:
            out = self._remap.get(topic, topic)
            qos = playback_qos(self.bag.topics[topic].offered_qos_profiles)
            self._publishers_by_topic[topic] = self.create_publisher(classes[topic], out, qos)
        self._clock_pub = None
        if clock_hz is not None:
            self._clock_pub = self.create_publisher(
                Clock, CLOCK_TOPIC, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
            )
        self.rate = float(rate)
        self.clock_hz = clock_hz
        self.loop = bool(loop)
        self.start_ns = self.bag.start_ns + int(round(start_offset * 1e9))
        self.wait_for_subscribers = float(wait_for_subscribers)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._result: PlayStats | None = None

    def _installed_classes(self, topics: Sequence[str]) -> tuple[dict[str, Any], dict[str, str]]:
        """``(topic -> message class, topic -> type not installed)``; :class:`BagError` when no
        topic's type is installed (nothing could be played)."""
        classes: dict[str, Any] = {}
        skipped: dict[str, str] = {}
        reasons: list[str] = []
        for topic in topics:
            try:
                classes[topic] = self.bag.message_classes([topic])[topic]
            except BagError as exc:
                skipped[topic] = self.bag.topics[topic].type
                reasons.append(str(exc))
        if topics and not classes:
            raise BagError(
                f"nothing to play: {reasons[0]}"
                + (f" (and {len(reasons) - 1} more)" if len(reasons) > 1 else "")
            )
        return classes, skipped

    @property
    def output_topics(self) -> list[str]:
        return [self._remap.get(t, t) for t in self._topics]

    def stop(self) -> None:
        """Ask a running :meth:`play` to return (thread-safe, also from a signal handler)."""
        self._stop.set()

    #: after the publishers see their subscribers, the subscribers' readers may not have matched
    #: the publishers yet (discovery is not symmetric in time): without this pause a reliable
    #: first message can still be lost
    MATCH_SETTLE = 0.3  # s

    def _wait_for_subscribers(self) -> None:
        deadline = time.monotonic() + self.wait_for_subscribers
        pubs = list(self._publishers_by_topic.values())
        while time.monotonic() < deadline and not self._stop.is_set():
            if all(p.get_subscription_count() > 0 for p in pubs):
                self._stop.wait(self.MATCH_SETTLE)
                return
            self._stop.wait(0.01)

    def _publish_clock(self, bag_ns: int, msg: Clock) -> None:
        msg.clock.sec, msg.clock.nanosec = divmod(int(bag_ns), 1_000_000_000)
        assert self._clock_pub is not None
        self._clock_pub.publish(msg)

    def play(self) -> PlayStats:
        """Play (all loops) in the calling thread; returns when done or :meth:`stop` was called."""
        stats = PlayStats(
            counts={self._remap.get(t, t): 0 for t in self._topics},
            damage=self.bag.damage,
            skipped=dict(self.skipped),
        )
        self._wait_for_subscribers()
        wall0 = time.perf_counter_ns()
        clock_msg = Clock()
        clock_period = int(1e9 / self.clock_hz) if self.clock_hz else 0
        while not self._stop.is_set():
            loop_wall = time.perf_counter_ns()
            bag0: int | None = None
            next_clock_bag = 0
            for raw in self.bag.messages(self._topics, start_ns=self.start_ns):
                if bag0 is None:
                    bag0 = raw.log_time
                    next_clock_bag = bag0
                if clock_period:
                    while next_clock_bag <= raw.log_time:  # /clock ticks due before this message
                        target = loop_wall + int((next_clock_bag - bag0) / self.rate)
                        if not _sleep_until(target, self._stop):
                            break
                        self._publish_clock(next_clock_bag, clock_msg)
                        stats.clock_messages += 1
                        next_clock_bag += clock_period
                target = loop_wall + int((raw.log_time - bag0) / self.rate)
                if not _sleep_until(target, self._stop):
                    break
                self._publishers_by_topic[raw.topic].publish(raw.data)
                stats.counts[self._remap.get(raw.topic, raw.topic)] += 1
            stats.loops += 1
            if not self.loop or bag0 is None:
                break
        stats.wall_s = (time.perf_counter_ns() - wall0) * 1e-9
        stats.damage = self.bag.damage  # reading can find a damaged chunk the summary did not show
        self._result = stats
        return stats

    def start(self) -> None:
        """Run :meth:`play` in a background thread (see the caveat in the module docstring)."""
        if self._thread is not None:
            raise RuntimeError("player already started")
        self._thread = threading.Thread(target=self.play, name="bag-player", daemon=True)
        self._thread.start()

    def wait(self, timeout: float | None = None) -> PlayStats | None:
        """Join the background playback; its stats, or ``None`` if still running."""
        if self._thread is not None:
            self._thread.join(timeout)
            if self._thread.is_alive():
                return None
        return self._result

    def wait_for_acks(self, timeout: float = 1.0) -> bool:
        """Block until reliable subscribers acknowledged everything published (before teardown)."""
        from rclpy.duration import Duration

        deadline = time.monotonic() + timeout
        ok = True
        for pub in self._publishers_by_topic.values():
            left = max(0.0, deadline - time.monotonic())
            ok = pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))) and ok
        return ok

    def destroy_node(self) -> None:
        self.stop()
        if self._thread is not None:
            self._thread.join(5.0)
        super().destroy_node()


def play(
    bag_path: str | Path,
    *,
    rate: float = 1.0,
    clock_hz: float | None = None,
    topics: Sequence[str] | None = None,
    remap: Mapping[str, str] | None = None,
    loop: bool = False,
    start_offset: float = 0.0,
    wait_for_subscribers: float = 2.0,
) -> PlayStats:
    """Standalone playback (``pandahrc bag play``): own rclpy context, Ctrl-C/SIGTERM stop it."""
    import signal

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    own_context = not rclpy.ok()
    if own_context:
        rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    player: Player | None = None
    previous: dict[int, Any] = {}
    try:
        player = Player(
            bag_path,
            "pandahrc_bag_player",
            rate=rate,
            clock_hz=clock_hz,
            topics=topics,
            remap=remap,
            loop=loop,
            start_offset=start_offset,
            wait_for_subscribers=wait_for_subscribers,
            use_global_arguments=False,
        )
        stopper = player.stop

        def _on_signal(signum: int, frame: Any) -> None:
            stopper()

        previous = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        stats = player.play()
        player.wait_for_acks(1.0)
        return stats
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        if player is not None:
            player.destroy_node()
        if own_context:
            rclpy.try_shutdown()

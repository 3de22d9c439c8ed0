"""Record real DDS traffic (incl. a best-effort and a transient-local publisher) with the composed
Recorder, open the bag with the PyPI ``rosbags`` package and with ``mcap``, then play it back
in another process and record it again: same bytes."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import yaml
from conftest import side_domain  # noqa: E402

DOMAIN = side_domain(1)
RATE_HZ = 300.0
N = 240  # messages per periodic topic (0.8 s at 300 Hz)
EXCLUDE = r"^/(rosout|parameter_events)$"


def _spin_until(executor: Any, condition: Any, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        executor.spin_once(timeout_sec=0.01)
    return bool(condition())


def _drain_and_close(executor: Any, recorder: Any) -> Any:
    """Let the last messages arrive (0.3 s), then finish the bag: the recorder's statistics."""
    _spin_until(executor, lambda: False, 0.3)
    return recorder.close()


def _tear_down(executor: Any, *nodes: Any) -> None:
    executor.shutdown()
    for node in nodes:
        node.destroy_node()


def _joint_state(i: int) -> Any:
    from sensor_msgs.msg import JointState

    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = i, 1000 * i
    m.header.frame_id = "base"
    m.name = [f"j{k}" for k in range(7)]
    m.position = [i + 0.125 * k for k in range(7)]
    m.velocity = [-float(i)] * 7
    m.effort = [0.5 * i] * 7
    return m


def _pose(i: int) -> Any:
    from geometry_msgs.msg import PoseStamped

    m = PoseStamped()
    m.header.stamp.sec = i
    m.pose.position.x, m.pose.position.y, m.pose.position.z = 0.001 * i, -0.002 * i, 0.5
    m.pose.orientation.w = 1.0
    return m


def _status(i: int) -> Any:
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    m = Float64MultiArray()
    m.layout.dim = [MultiArrayDimension(label="a,b,c", size=3, stride=3)]
    m.data = [float(i), 2.0 * i, 3.0 * i]
    return m


def _record_talker(ros: Any, out: Path) -> Any:
    """Publish known messages through DDS into a composed Recorder (one EventsExecutor)."""
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from pandahrc.bags.recorder import Recorder

    talker = ros.create_node("rt_talker")
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    pubs = {
        "/rt/joint_states": (talker.create_publisher(JointState, "/rt/joint_states", 50), _joint_state),
        "/rt/pose": (
            talker.create_publisher(
                PoseStamped, "/rt/pose", QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT)
            ),
            _pose,
        ),
        "/rt/status": (talker.create_publisher(Float64MultiArray, "/rt/status", 50), _status),
    }
    latched = talker.create_publisher(
        String, "/rt/latched", QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    )
    latched.publish(String(data="hello latched"))
    recorder = Recorder("rt_recorder", out, topics=None, exclude=EXCLUDE, discovery_period=0.05)
    executor = EventsExecutor()
    executor.add_node(talker)
    executor.add_node(recorder)
    try:
        wanted = {*pubs, "/rt/latched"}
        assert _spin_until(
            executor, lambda: set(recorder.recorded_topics) >= wanted and recorder.ready(), 10.0
        )
        assert _spin_until(
            executor, lambda: all(p.get_subscription_count() > 0 for p, _ in pubs.values()), 5.0
        )
        sent = {"i": 0}
        t0 = time.perf_counter()

        def tick() -> None:  # catch-up scheduling: exactly RATE_HZ on average
            due = min(N, int((time.perf_counter() - t0) * RATE_HZ) + 1)
            while sent["i"] < due:
                for pub, make in pubs.values():
                    pub.publish(make(sent["i"]))
                sent["i"] += 1

        timer = talker.create_timer(1.0 / RATE_HZ, tick)
        assert _spin_until(executor, lambda: sent["i"] >= N, 10.0)
        timer.cancel()
        stats = _drain_and_close(executor, recorder)
    finally:
        _tear_down(executor, recorder, talker)
    return stats


def _rosbags_messages(path: Path) -> dict[str, list[Any]]:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    out: dict[str, list[Any]] = {}
    # an EMPTY type store: every type must come from the schemas stored in the bag
    with AnyReader([path], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        for conn, _, raw in reader.messages():
            out.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    return out


def test_record_opens_with_rosbags_and_mcap_and_decodes_equal(ros: Any, tmp_path: Path) -> None:
    out = tmp_path / "run1"
    stats = _record_talker(ros, out)
    assert stats.dropped == 0
    assert stats.counts == {"/rt/joint_states": N, "/rt/pose": N, "/rt/status": N, "/rt/latched": 1}

    # -- rosbags: directory with metadata.yaml (rosbag2 reader) ---------------------------------
    from rosbags.interfaces import QosDurability, QosReliability
    from rosbags.rosbag2 import Reader

    with Reader(out) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert conns["/rt/joint_states"].msgtype == "sensor_msgs/msg/JointState"
        assert reader.message_count == 3 * N + 1
        assert conns["/rt/pose"].ext.offered_qos_profiles[0].reliability == QosReliability.BEST_EFFORT
        assert conns["/rt/joint_states"].ext.offered_qos_profiles[0].reliability == QosReliability.RELIABLE
        assert conns["/rt/latched"].ext.offered_qos_profiles[0].durability == QosDurability.TRANSIENT_LOCAL

    msgs = _rosbags_messages(out)
    js = msgs["/rt/joint_states"]
    assert [m.header.stamp.sec for m in js] == list(range(N))
    for i in (0, 1, N // 2, N - 1):
        expect = _joint_state(i)
        assert list(js[i].position) == list(expect.position)
        assert list(js[i].effort) == list(expect.effort)
        assert list(js[i].name) == list(expect.name) and js[i].header.frame_id == "base"
        assert js[i].header.stamp.nanosec == expect.header.stamp.nanosec
    assert [m.pose.position.x for m in msgs["/rt/pose"]] == [0.001 * i for i in range(N)]
    assert [list(m.data) for m in msgs["/rt/status"]] == [[float(i), 2.0 * i, 3.0 * i] for i in range(N)]
    assert msgs["/rt/status"][0].layout.dim[0].label == "a,b,c"
    assert msgs["/rt/latched"][0].data == "hello latched"

    # -- mcap level: what rosbag2_storage_mcap writes -------------------------------------------
    from mcap.reader import make_reader

    mcap_file = out / "run1_0.mcap"
    with open(mcap_file, "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == 3 * N + 1
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {ci.compression for ci in summary.chunk_indexes} == {"zstd"}
        for channel in summary.channels.values():
            qos = yaml.safe_load(channel.metadata["offered_qos_profiles"])
            assert isinstance(qos, list) and qos[0]["history"] in ("keep_last", "keep_all", "unknown")
            assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        bag_meta = yaml.safe_load(metadata["rosbag2"]["serialized_metadata"])
        assert bag_meta["version"] == 9 and bag_meta["storage_identifier"] == "mcap"
        found = reader.iter_messages(topics=["/rt/joint_states"])
        times = [(m.log_time, m.publish_time) for _, _, m in found]
    assert all(0 <= log - pub < 1_000_000_000 for log, pub in times)  # receive after send, same clock
    meta = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["relative_file_paths"] == ["run1_0.mcap"] and meta["message_count"] == 3 * N + 1


def _unpad(original: bytes, replayed: bytes) -> bytes:
    """rmw_fastrtps pads a raw-published payload to a multiple of 4 bytes with zeros; undo that."""
    extra = len(replayed) - len(original)
    if 0 < extra < 4 and replayed[len(original) :] == bytes(extra):
        return replayed[: len(original)]
    return replayed


def test_record_play_record_gives_same_messages(ros: Any, tmp_path: Path) -> None:
    from rclpy.experimental import EventsExecutor

    from pandahrc.bags.reader import BagReader
    from pandahrc.bags.recorder import Recorder

    first = tmp_path / "first"
    _record_talker(ros, first)
    second = tmp_path / "second"
    recorder = Recorder("rt_recorder2", second, topics=None, exclude=EXCLUDE, discovery_period=0.05)
    executor = EventsExecutor()
    executor.add_node(recorder)
    code = (
        "import sys; from pandahrc.bags.player import play, parse_remaps; "
        f"s = play({str(first)!r}, remap=parse_remaps(['/rt/status:=/rt/status_copy']), "
        "wait_for_subscribers=15.0); print(s.message_count)"
    )
    env = {
        **os.environ,
        "ROS_DOMAIN_ID": DOMAIN,
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "PYTHONPATH": str(Path(__file__).resolve().parents[1]),
    }
    proc = subprocess.Popen(
        [sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        _spin_until(executor, lambda: proc.poll() is not None, 30.0)
        _spin_until(executor, lambda: False, 0.3)
        stats = recorder.close()
        out, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
        executor.shutdown()
        recorder.destroy_node()
    assert proc.returncode == 0, err
    assert int(out.split()[-1]) == 3 * N + 1
    assert stats.counts == {"/rt/joint_states": N, "/rt/pose": N, "/rt/status_copy": N, "/rt/latched": 1}

    a, b = BagReader(first), BagReader(second)
    for topic_a, topic_b in [
        ("/rt/joint_states",) * 2,
        ("/rt/pose",) * 2,
        ("/rt/status", "/rt/status_copy"),
        ("/rt/latched",) * 2,
    ]:
        played = [m.data for m in a.messages([topic_a])]
        again = [m.data for m in b.messages([topic_b])]
        assert [_unpad(x, y) for x, y in zip(played, again, strict=True)] == played
    assert b.topics["/rt/pose"].type == "geometry_msgs/msg/PoseStamped"
    # playback kept the QoS: the replayed pose is still best-effort, the latched string transient-local
    assert "best_effort" in b.topics["/rt/pose"].offered_qos_profiles
    assert "transient_local" in b.topics["/rt/latched"].offered_qos_profiles


def test_use_sim_time_log_time_is_latest_clock(ros: Any, tmp_path: Path) -> None:
    from rclpy.experimental import EventsExecutor
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Int64

    from pandahrc.bags.reader import BagReader
    from pandahrc.bags.recorder import Recorder

    sim = ros.create_node("rt_sim")
    clock_pub = sim.create_publisher(Clock, "/clock", 10)
    data_pub = sim.create_publisher(Int64, "/rt/sim_data", 10)
    recorder = Recorder(
        "rt_sim_recorder",
        tmp_path / "sim",
        topics=["/clock", "/rt/sim_data"],
        use_sim_time=True,
        discovery_period=0.05,
    )
    executor = EventsExecutor()
    executor.add_node(sim)
    executor.add_node(recorder)
    try:
        assert _spin_until(executor, recorder.ready, 10.0)
        assert _spin_until(executor, lambda: data_pub.get_subscription_count() >= 1, 5.0)
        data_pub.publish(Int64(data=-1))  # before any /clock: logged at t=0 (rosbag2), counted
        _spin_until(executor, lambda: False, 0.1)
        for i in range(50):  # several per drain: each still logged at the /clock before it
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = 100, i * 1_000_000
            clock_pub.publish(msg)
            data_pub.publish(Int64(data=i))
            if i % 10 == 9:
                _spin_until(executor, lambda: False, 0.02)
        _spin_until(executor, lambda: False, 0.2)
        stats = recorder.close()
    finally:
        executor.shutdown()
        recorder.destroy_node()
        sim.destroy_node()
    assert stats.skipped_before_clock == 1
    log_times = [m.log_time for m in BagReader(tmp_path / "sim").messages(["/rt/sim_data"])]
    assert len(log_times) == 51
    assert log_times[0] == 0
    assert log_times[1:] == [100_000_000_000 + i * 1_000_000 for i in range(50)]  # sim time, not wall time


def test_a_best_effort_publisher_joining_a_recorded_topic_is_recorded(ros: Any, tmp_path: Path) -> None:
    """A reliable publisher first, then a best-effort one on the same topic: the recorder's
    reliable subscription cannot match the newcomer, so discovery (the publisher count changed)
    re-subscribes best effort, records its messages and stores both offers."""
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from pandahrc.bags.reader import BagReader
    from pandahrc.bags.recorder import Recorder

    talker = ros.create_node("rt_late_talker")
    first = talker.create_publisher(String, "/rt/late", 10)
    recorder = Recorder("rt_late_recorder", tmp_path / "late", topics=["/rt/late"], discovery_period=0.05)
    executor = EventsExecutor()
    executor.add_node(talker)
    executor.add_node(recorder)
    try:
        assert _spin_until(executor, lambda: first.get_subscription_count() > 0, 10.0)
        late = talker.create_publisher(
            String, "/rt/late", QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        )
        assert _spin_until(executor, lambda: late.get_subscription_count() > 0, 10.0)
        for i in range(5):
            late.publish(String(data=f"late {i}"))
        stats = _drain_and_close(executor, recorder)
    finally:
        _tear_down(executor, recorder, talker)
    assert stats.counts == {"/rt/late": 5}
    # the MCAP channel keeps the first offer; metadata.yaml has both publishers'
    assert "best_effort" not in BagReader(tmp_path / "late").topics["/rt/late"].offered_qos_profiles
    info = yaml.safe_load((tmp_path / "late" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    (entry,) = [t["topic_metadata"] for t in info["topics_with_message_count"]]
    offered = entry["offered_qos_profiles"]  # a YAML sequence, as rosbag2 Jazzy writes it
    assert sorted(p["reliability"] for p in offered) == ["best_effort", "reliable"]

"""The fast path on real DDS: ordinary subscribers, the recorder and ``rosbags`` read its bytes
unchanged; bytes of another layout reach a fast subscriber decoded by the ordinary path or
refused with a reason; a lockstep run gives the same digest on both paths."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import side_domain, spin_until
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from pandahrc.model.limits import JOINT_NAMES
from pandahrc.ros.codecs import JointStateCodec, WrenchStampedCodec
from pandahrc.ros.conventions import MessageRejected, joint_vector
from pandahrc.ros.transport import STATE_QOS, Outlet, subscribe

DOMAIN = side_domain(6)
N = 50
Q = np.linspace(-1.0, 1.0, 7)


def _executor(*nodes: Any) -> Any:
    from pandahrc.nodes.composition import make_executor

    ex = make_executor()
    for n in nodes:
        ex.add_node(n)
    return ex


def test_ordinary_subscriber_reads_fast_bytes(ros: Any) -> None:
    node = ros.create_node("transport_ordinary_reader")
    codec = JointStateCodec(7, 7, 7, names=JOINT_NAMES, frame_id="panda_link0")
    outlet = Outlet(node, codec, "/transport/joint_states", STATE_QOS, fast=True)
    got: list[JointState] = []
    node.create_subscription(JointState, "/transport/joint_states", got.append, STATE_QOS)
    ex = _executor(node)
    assert spin_until(ex, lambda: outlet.get_subscription_count() > 0, 5.0)
    for i in range(N):
        outlet.publish(1_000_000 * i + 7, Q * i, -Q, Q + 0.5)
        assert spin_until(ex, lambda i=i: len(got) == i + 1, 5.0)
    for i, m in enumerate(got):
        assert (m.header.stamp.sec, m.header.stamp.nanosec) == divmod(1_000_000 * i + 7, 10**9)
        assert m.header.frame_id == "panda_link0" and list(m.name) == list(JOINT_NAMES)
        assert list(m.position) == list(Q * i) and list(m.velocity) == list(-Q)
        assert list(m.effort) == list(Q + 0.5)
    ex.remove_node(node)
    node.destroy_node()


def test_fast_subscriber_takes_other_layouts_by_the_ordinary_path_or_refuses(ros: Any) -> None:
    node = ros.create_node("transport_layouts")
    codec = JointStateCodec(7, 7, 0, names=JOINT_NAMES)
    pub = node.create_publisher(JointState, "/transport/layouts", STATE_QOS)
    samples: list[Any] = []
    refused: list[str] = []
    subscribe(node, codec, "/transport/layouts", samples.append, STATE_QOS, True, refused.append)
    ex = _executor(node)
    assert spin_until(ex, lambda: pub.get_subscription_count() > 0, 5.0)

    def state(stamp: int) -> JointState:
        m = JointState(name=list(JOINT_NAMES), position=Q.tolist(), velocity=(-Q).tolist())
        m.header.stamp.nanosec = stamp
        return m

    fits = state(5)
    other_frame = state(6)
    other_frame.header.frame_id = "a_frame"  # longer header: a different layout, same content
    other_order = state(7)
    other_order.name = list(reversed(JOINT_NAMES))  # same sizes, other names: must not be misread
    short = state(8)
    short.position = list(Q[:6])  # a joint missing: taken, then refused by the node's joint_vector
    foreign = state(9)
    foreign.name = [f"other_{k}" for k in range(7)]  # not the Panda: refused by the transport
    for m in (other_frame, other_order, short, foreign):
        assert codec.decode(serialize_message(m)) is None  # none of them fits the fixed layout
    assert codec.decode(serialize_message(fits)) is not None
    for k, m in enumerate((fits, other_frame, other_order, short, foreign)):
        pub.publish(m)
        assert spin_until(ex, lambda k=k: len(samples) + len(refused) == k + 1, 5.0)
    assert [s.stamp_ns for s in samples] == [5, 6, 7, 8]
    for s in samples[:2]:
        assert np.array_equal(s.position, Q) and np.array_equal(s.velocity, -Q)
    assert np.array_equal(samples[2].position, Q[::-1])  # reordered by name into the Panda's order
    with pytest.raises(MessageRejected, match="needs 7 values, got 6"):
        joint_vector(samples[3], "position")
    assert len(refused) == 1 and "does not list the Panda joints" in refused[0]
    ex.remove_node(node)
    node.destroy_node()


@pytest.mark.parametrize("fast", [True, False])
def test_polled_inputs_hold_messages_until_drained_in_order(ros: Any, fast: bool) -> None:
    import time

    from pandahrc.ros.transport import PolledInputs

    path = "fast" if fast else "ordinary"
    node = ros.create_node(
        f"transport_polled_{path}", cli_args=["--ros-args", "-r", "/transport/polled:=/transport/polled_here"]
    )
    codec = JointStateCodec(7, 7, 7, names=JOINT_NAMES)
    polled = PolledInputs(node)
    taken: list[int] = []
    polled.add(codec, "/transport/polled", lambda s: taken.append(s.stamp_ns), fast)
    talker = ros.create_node(f"transport_polled_talker_{path}")
    outlet = Outlet(talker, codec, "/transport/polled_here", STATE_QOS, fast=fast)  # the remapped name
    ex = _executor(node, talker)
    assert spin_until(ex, lambda: outlet.get_subscription_count() > 0, 5.0)
    time.sleep(0.3)  # the reader's side of the match
    for stamp in range(1, 8):
        outlet.publish(stamp, Q, -Q, Q)
    spin_until(ex, lambda: False, 0.3)  # the executor does not take them: no event, no callback
    assert taken == []
    assert polled.drain() == 7 and taken == list(range(1, 8))
    assert polled.drain() == 0 and taken == list(range(1, 8))
    for n in (node, talker):
        ex.remove_node(n)
    polled.destroy()
    node.destroy_node()
    talker.destroy_node()


def test_recorder_and_rosbags_read_fast_bytes(ros: Any, tmp_path: Path) -> None:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from pandahrc.bags.recorder import Recorder

    talker = ros.create_node("transport_talker")
    wrench = Outlet(talker, WrenchStampedCodec("panda_hand"), "/transport/wrench", STATE_QOS, fast=True)
    recorder = Recorder("transport_recorder", tmp_path / "bag", topics=["/transport/wrench"])
    ex = _executor(talker, recorder)
    assert spin_until(ex, lambda: recorder.ready() and wrench.get_subscription_count() > 0, 10.0)
    w = np.array([1.0, -2.0, 3.5, 0.25, -0.5, np.nan])
    for i in range(N):
        wrench.publish(i * 1_000_000, w * i)
        spin_until(ex, lambda: False, 0.002)
    assert spin_until(ex, lambda: False, 0.5) is False  # drain
    stats = recorder.close()
    assert stats.counts == {"/transport/wrench": N}
    for n in (talker, recorder):
        ex.remove_node(n)
        n.destroy_node()
    with AnyReader([tmp_path / "bag"], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        msgs = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()]
    assert len(msgs) == N
    for i, m in enumerate(msgs):
        assert m.header.frame_id == "panda_hand" and m.header.stamp.nanosec == i * 1_000_000
        f, t = m.wrench.force, m.wrench.torque
        got = np.array([f.x, f.y, f.z, t.x, t.y, t.z])
        assert np.array_equal(got[:5], w[:5] * i) and np.isnan(got[5])


def test_same_digest_on_fast_and_ordinary_path() -> None:
    from pandahrc.scenarios.runner import run_scenario

    fast = run_scenario("impedance_push", seed=3, overrides=["duration=1.3"], transport="fast")
    ordinary = run_scenario("impedance_push", seed=3, overrides=["duration=1.3"], transport="ordinary")
    assert fast["transport"] == "fast" and ordinary["transport"] == "ordinary"
    assert fast["digest"] == ordinary["digest"]
    assert fast["metrics"] == ordinary["metrics"]

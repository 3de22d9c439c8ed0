"""Damaged and bad input: a SIGKILLed recorder's bag is still readable by ``info`` and ``play``
up to the damage; not-MCAP, unknown type, a topic filter matching nothing and a missing path
each give one line on stderr and a non-zero exit, never a traceback."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from conftest import side_domain  # noqa: E402

DOMAIN = side_domain(2)
REPO = Path(__file__).resolve().parents[1]
# the CLI as the lead wires it: a parser with our register() functions
CLI = (
    "import argparse, sys; from pandahrc.cli import bag, report; "
    "p = argparse.ArgumentParser(prog='pandahrc'); s = p.add_subparsers(dest='verb', required=True); "
    "bag.register(s); report.register(s); a = p.parse_args(sys.argv[1:]); sys.exit(a.func(a))"
)


def _env() -> dict[str, str]:
    return {
        **os.environ,
        "ROS_DOMAIN_ID": DOMAIN,
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "PYTHONPATH": str(REPO),
    }


def cli(*args: str, timeout: float = 30.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", CLI, *args], env=_env(), capture_output=True, text=True, timeout=timeout
    )


def assert_one_line_error(proc: subprocess.CompletedProcess[str], code: int, *fragments: str) -> None:
    assert proc.returncode == code, (proc.returncode, proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pandahrc: error: "), proc.stderr
    assert "Traceback" not in proc.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


def _small_bag(path: Path, n: int = 200, type_name: str = "std_msgs/msg/String", pad: str = "") -> Path:
    """A finished bag written straight with BagWriter (no DDS)."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    from pandahrc.bags.writer import BagWriter

    writer = BagWriter(path)
    cid = writer.add_topic("/e/text", type_name)
    for i in range(n):
        t = 1_000_000_000 + i * 1_000_000
        writer.put(cid, t, t, serialize_message(String(data=f"m{i}" + pad)))
    writer.close()
    return path


def _flushed_messages(bag: Path) -> int:
    """Messages in the complete chunks of a bag that is still being written (0 before the first)."""
    from pandahrc.bags.errors import BagError
    from pandahrc.bags.info import bag_info

    if not any(bag.glob("*.mcap")):
        return 0
    try:
        return bag_info(bag).message_count
    except BagError:  # only the header so far
        return 0


def test_sigkilled_recorder_bag_is_readable_by_info_and_play(ros: Any, tmp_path: Path) -> None:
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Int64

    out = tmp_path / "killed"
    rec = subprocess.Popen(
        [sys.executable, "-c", CLI, "bag", "record", "-o", str(out), "/e/count"],
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    node = ros.create_node("e_talker")
    pub = node.create_publisher(Int64, "/e/count", 100)
    received: list[int] = []
    node.create_subscription(Int64, "/e/count_replayed", lambda m: received.append(m.data), 1000)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        end = time.monotonic() + 20
        while pub.get_subscription_count() == 0 and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)
        assert pub.get_subscription_count() > 0, "recorder never subscribed"
        # publish until the writer has flushed a chunk holding messages to disk (the event the
        # kill must come after), then a few more that the kill loses
        i, on_disk = 0, 0
        end = time.monotonic() + 30
        while on_disk == 0 and time.monotonic() < end:
            pub.publish(Int64(data=i))
            i += 1
            time.sleep(0.002)
            if i % 25 == 0:
                on_disk = _flushed_messages(out)
        assert on_disk > 0, "the recorder never flushed a chunk"
        for _ in range(50):
            pub.publish(Int64(data=i))
            i += 1
        rec.send_signal(signal.SIGKILL)
        rec.wait(timeout=10)
        assert not (out / "metadata.yaml").exists()  # killed: no metadata, no summary

        info = cli("bag", "info", str(out))
        assert_one_line_error(info, 1, "damaged", "no summary")
        counted = int(next(ln for ln in info.stdout.splitlines() if "/e/count" in ln).split()[2])
        assert on_disk <= counted <= i

        from pandahrc.bags.reader import BagReader

        values = [m.data for _, m in BagReader(out).decoded(["/e/count"])]
        assert len(values) == counted and values == list(range(values[0], values[0] + counted))

        play = subprocess.Popen(
            [
                sys.executable,
                "-c",
                CLI,
                "bag",
                "play",
                str(out),
                "--rate",
                "4",
                "--remap",
                "/e/count:=/e/count_replayed",
                "--wait-for-subscribers",
                "15",
            ],
            env=_env(),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        end = time.monotonic() + 30
        while play.poll() is None and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)
        for _ in range(20):
            executor.spin_once(timeout_sec=0.01)
        out_text, err_text = play.communicate(timeout=10)
        proc = subprocess.CompletedProcess(play.args, play.returncode, out_text, err_text)
        assert_one_line_error(proc, 1, "damaged")
        assert f"played {counted} messages" in out_text
        assert received == values
    finally:
        if rec.poll() is None:
            rec.kill()
        executor.shutdown()
        node.destroy_node()


def test_truncated_file_is_recovered_up_to_the_damage(tmp_path: Path) -> None:
    from pandahrc.bags.info import bag_info

    bag = _small_bag(tmp_path / "whole", n=3000, pad="x" * 1000)  # ~3 MB: several 1 MiB chunks
    data = (bag / "whole_0.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])
    info = bag_info(cut)
    assert info.damage and "truncated" in info.damage and not info.has_summary
    assert 0 <= info.message_count < 3000
    proc = cli("bag", "info", str(cut))
    assert_one_line_error(proc, 1, "damaged")


def test_not_mcap(tmp_path: Path) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"this is not an mcap file at all")
    assert_one_line_error(cli("bag", "info", str(junk)), 2, "not an MCAP file")
    assert_one_line_error(cli("bag", "play", str(junk)), 2, "not an MCAP file")
    assert_one_line_error(cli("report", str(junk), "-o", str(tmp_path / "rep")), 2, "not an MCAP file")


def test_unknown_type_topic_filter_and_missing_path(tmp_path: Path) -> None:
    from mcap.writer import Writer

    weird = tmp_path / "weird.mcap"
    with open(weird, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("nonexistent_msgs/msg/Thing", "ros2msg", b"int32 x\n")
        cid = w.register_channel("/weird", "cdr", sid, {"offered_qos_profiles": ""})
        w.add_message(cid, log_time=1, data=b"\x00\x01\x00\x00\x05\x00\x00\x00", publish_time=1)
        w.finish()
    info = cli("bag", "info", str(weird))
    assert info.returncode == 0 and "nonexistent_msgs/msg/Thing" in info.stdout
    assert_one_line_error(
        cli("bag", "play", str(weird)), 2, "unknown message type", "nonexistent_msgs/msg/Thing"
    )

    good = _small_bag(tmp_path / "good")
    assert_one_line_error(cli("bag", "play", str(good), "--topics", "/nope"), 2, "no topic", "/nope")
    assert_one_line_error(cli("bag", "info", str(tmp_path / "missing")), 2, "no such bag")
    assert_one_line_error(cli("bag", "record", "-o", str(good)), 2, "nothing to record")
    assert_one_line_error(cli("bag", "record", "-o", str(good), "--all"), 2, "exists already")
    assert_one_line_error(cli("bag", "play", str(good), "--remap", "nonsense"), 2, "bad remap")


def test_a_topic_of_a_type_not_installed_is_left_out_and_named(tmp_path: Path) -> None:
    """A recorder's bag holds ``/tf`` (tf2_msgs, not on PyPI): the rest plays, the rest is said."""
    from mcap.writer import Writer
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    path = tmp_path / "mixed.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="test")
        channels = []
        for topic, type_name, text in (
            ("/e/text", "std_msgs/msg/String", b"string data\n"),
            ("/tf", "tf2_msgs/msg/TFMessage", b"geometry_msgs/TransformStamped[] transforms\n"),
            ("/weird", "nonexistent_msgs/msg/Thing", b"int32 x\n"),
        ):
            sid = w.register_schema(type_name, "ros2msg", text)
            channels.append(w.register_channel(topic, "cdr", sid, {"offered_qos_profiles": ""}))
        for i in range(20):
            t = 1_000_000_000 + i * 1_000_000
            w.add_message(
                channels[0], log_time=t, data=serialize_message(String(data=f"m{i}")), publish_time=t
            )
            w.add_message(channels[1], log_time=t, data=b"\x00\x01\x00\x00\x00\x00\x00\x00", publish_time=t)
            w.add_message(channels[2], log_time=t, data=b"\x00\x01\x00\x00\x05\x00\x00\x00", publish_time=t)
        w.finish()
    r = cli("bag", "play", str(path), "--rate", "20", "--wait-for-subscribers", "0")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("played 20 messages on 1 topics"), r.stdout
    assert r.stderr.strip().splitlines() == [
        "pandahrc bag play: not played (message type not installed): /tf "
        "(tf2_msgs/msg/TFMessage); /weird (nonexistent_msgs/msg/Thing)"
    ]
    # asked for the uninstalled ones only: nothing to play, one line, exit 2
    assert_one_line_error(
        cli("bag", "play", str(path), "--topics", "/tf", "/weird"), 2, "nothing to play", "(and 1 more)"
    )

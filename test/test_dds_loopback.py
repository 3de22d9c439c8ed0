"""DDS bound to loopback: the shipped Fast DDS profile, how it is chosen, and the socket table.

Nodes in this process and a ``pandahrc run`` process talk to each other, and no UDP socket of
either is bound to anything but 127.0.0.1 (shared memory needs none); no TCP socket listens.
"""

from __future__ import annotations

import os
import signal
import socket
import struct
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from conftest import side_domain, spin_until

from pandahrc.nodes.composition import make_executor
from pandahrc.ros.environment import (
    LOOPBACK_PROFILE,
    configure_dds_environment,
    udp_only_profile,
    uses_loopback_profile,
)

NS = {"d": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
DOMAIN = side_domain(7)
PEER = f"loopback_peer_{os.getpid()}"


def _socket_inodes(pid: int | str) -> set[str]:
    out = set()
    fd_dir = Path(f"/proc/{pid}/fd")
    for fd in fd_dir.iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            out.add(target[len("socket:[") : -1])
    return out


def _address(hex_address: str) -> str:
    raw = bytes.fromhex(hex_address)
    if len(raw) == 4:
        return socket.inet_ntop(socket.AF_INET, raw[::-1])
    words = b"".join(struct.pack("<I", int(hex_address[i : i + 8], 16)) for i in range(0, 32, 8))
    return socket.inet_ntop(socket.AF_INET6, words)


def _bound(pid: int | str) -> dict[str, list[tuple[str, int]]]:
    """``udp`` / ``tcp_listen``: the local (address, port) of each socket the process owns."""
    mine = _socket_inodes(pid)
    out: dict[str, list[tuple[str, int]]] = {"udp": [], "tcp_listen": []}
    for table, key in (("udp", "udp"), ("udp6", "udp"), ("tcp", "tcp_listen"), ("tcp6", "tcp_listen")):
        for line in Path(f"/proc/{pid}/net/{table}").read_text().splitlines()[1:]:
            fields = line.split()
            local, state, inode = fields[1], fields[3], fields[9]
            if inode not in mine or (key == "tcp_listen" and state != "0A"):
                continue
            address, port = local.split(":")
            out[key].append((_address(address), int(port, 16)))
    return out


def test_the_profile_restricts_transports_to_shared_memory_and_loopback_udp():
    root = ET.parse(LOOPBACK_PROFILE).getroot()
    kinds = [t.text for t in root.findall(".//d:transport_descriptor/d:type", NS)]
    assert sorted(kinds) == ["SHM", "UDPv4"]
    rtps = root.find(".//d:participant[@is_default_profile='true']/d:rtps", NS)
    assert rtps.find("d:useBuiltinTransports", NS).text == "false"
    used = [t.text for t in rtps.findall("d:userTransports/d:transport_id", NS)]
    declared = [t.text for t in root.findall(".//d:transport_descriptor/d:transport_id", NS)]
    assert sorted(used) == sorted(declared)
    assert [a.text for a in root.findall(".//d:interfaceWhiteList/d:address", NS)] == ["127.0.0.1"]
    assert {a.text for a in root.findall(".//d:address", NS)} == {"127.0.0.1"}
    assert rtps.find("d:builtin/d:metatrafficMulticastLocatorList", NS) is None


@pytest.mark.parametrize(
    ("given", "profile", "discovery"),
    [
        ({}, str(LOOPBACK_PROFILE), "SYSTEM_DEFAULT"),
        ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}, str(LOOPBACK_PROFILE), "SYSTEM_DEFAULT"),
        ({"FASTRTPS_DEFAULT_PROFILES_FILE": "/etc/mine.xml"}, "/etc/mine.xml", "LOCALHOST"),
        ({"FASTDDS_DEFAULT_PROFILES_FILE": "/etc/mine.xml"}, None, "LOCALHOST"),
        ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}, None, "SUBNET"),
        ({"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}, None, "LOCALHOST"),
    ],
)
def test_the_profile_is_loaded_unless_the_user_chose_otherwise(monkeypatch, given, profile, discovery):
    for key in (
        "ROS_AUTOMATIC_DISCOVERY_RANGE",
        "RMW_IMPLEMENTATION",
        *("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE"),
    ):
        monkeypatch.delenv(key, raising=False)
    for key, value in given.items():
        monkeypatch.setenv(key, value)
    first = configure_dds_environment()
    assert configure_dds_environment() == first  # idempotent
    assert first.get("FASTRTPS_DEFAULT_PROFILES_FILE") == profile
    assert first["ROS_AUTOMATIC_DISCOVERY_RANGE"] == discovery
    assert uses_loopback_profile() == (profile == str(LOOPBACK_PROFILE))


def test_the_udp_only_profile_is_the_shipped_one_without_shared_memory():
    root = ET.parse(udp_only_profile()).getroot()
    rtps = root.find(".//d:participant[@is_default_profile='true']/d:rtps", NS)
    assert [t.text for t in rtps.findall("d:userTransports/d:transport_id", NS)] == ["pandahrc_udp_loopback"]
    assert {a.text for a in root.findall(".//d:address", NS)} == {"127.0.0.1"}
    assert udp_only_profile() == udp_only_profile()  # written once, the same file


def test_tools_join_without_shared_memory_unless_the_user_chose_a_profile(monkeypatch):
    from pandahrc.cli.ros_context import cli_node

    monkeypatch.delenv("FASTDDS_DEFAULT_PROFILES_FILE", raising=False)
    monkeypatch.setenv("FASTRTPS_DEFAULT_PROFILES_FILE", str(LOOPBACK_PROFILE))
    assert configure_dds_environment(shared_memory=False)["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(
        udp_only_profile()
    )
    assert uses_loopback_profile()
    assert configure_dds_environment()["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(LOOPBACK_PROFILE)
    monkeypatch.setenv("FASTRTPS_DEFAULT_PROFILES_FILE", "/etc/mine.xml")
    assert configure_dds_environment(shared_memory=False)["FASTRTPS_DEFAULT_PROFILES_FILE"] == "/etc/mine.xml"
    monkeypatch.setenv("FASTRTPS_DEFAULT_PROFILES_FILE", str(LOOPBACK_PROFILE))
    monkeypatch.setenv("ROS_DOMAIN_ID", DOMAIN)
    with cli_node() as node:  # a tool's node: its process chose the UDP-only profile
        assert os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(udp_only_profile())
        assert node.get_name().startswith("_pandahrc_cli_")


@pytest.mark.slow  # a whole scenario or several processes
def test_nodes_here_and_in_another_process_bind_only_loopback(ros):
    assert uses_loopback_profile()  # conftest configured this process as every entry point does
    from pandahrc.nodes.cartesian_impedance_controller import CartesianImpedanceControllerNode
    from pandahrc.nodes.hardware_node import HardwareNode

    env = {**os.environ, "ROS_DOMAIN_ID": DOMAIN, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE")  # the other process chooses it itself, as a user's would
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "pandahrc.cli.main",
            "run",
            "contact_classifier",
            "--ros-args",
            "-r",
            f"__node:={PEER}",
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    hw = HardwareNode(use_global_arguments=False)
    ctrl = CartesianImpedanceControllerNode(use_global_arguments=False)
    ex = make_executor()
    for n in (hw, ctrl):
        ex.add_node(n)
    try:
        assert spin_until(ex, lambda: hw.plant.time_ns >= 100_000_000, 30.0)  # the loop runs over DDS
        here = _bound(os.getpid())
        assert here["udp"] and all(address == "127.0.0.1" for address, _ in here["udp"]), here
        assert here["tcp_listen"] == [], here
    finally:
        for n in (hw, ctrl):
            ex.remove_node(n)
            n.destroy_node()
    import rclpy
    import rclpy.executors

    context = rclpy.Context()
    rclpy.init(args=[], context=context, domain_id=int(DOMAIN))
    try:
        probe = rclpy.create_node("loopback_probe", context=context)
        ex2 = rclpy.executors.SingleThreadedExecutor(context=context)
        ex2.add_node(probe)
        # the other process found on loopback
        assert spin_until(ex2, lambda: PEER in probe.get_node_names(), 60.0), proc.stderr
        there = _bound(proc.pid)
        assert there["udp"] and all(address == "127.0.0.1" for address, _ in there["udp"]), there
        assert there["tcp_listen"] == [], there
        ex2.remove_node(probe)
        probe.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)


def _shared_memory_segments(pid: int) -> set[str]:
    """The Fast DDS shared-memory segments the process has mapped."""
    maps = Path(f"/proc/{pid}/maps").read_text().splitlines()
    return {line.split()[-1] for line in maps if "/dev/shm/fastrtps" in line}


@pytest.mark.parametrize("shared_memory", [False, True])
def test_a_recorder_joins_without_shared_memory_when_asked_and_records_either_way(
    ros: object, tmp_path: Path, shared_memory: bool
) -> None:
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Int64

    from pandahrc.bags.reader import BagReader

    topic = f"/loopback_count_{os.getpid()}"
    bag = tmp_path / "bag"
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE")
    command = [sys.executable, "-m", "pandahrc.cli.main", "bag", "record", "-o", str(bag), topic]
    proc = subprocess.Popen(
        command + ([] if shared_memory else ["--no-shared-memory"]),
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    import rclpy

    node = rclpy.create_node(f"loopback_counter_{os.getpid()}")  # this process: shared memory
    pub = node.create_publisher(Int64, topic, 10)
    ex = make_executor()
    ex.add_node(node)
    try:
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0, 60.0), proc.stderr
        for i in range(50):
            pub.publish(Int64(data=i))
            spin_until(ex, lambda: False, 0.01)
        segments = _shared_memory_segments(proc.pid)
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
        ex.remove_node(node)
        node.destroy_node()
    assert proc.returncode == 0, err
    assert bool(segments) == shared_memory, segments
    values = [deserialize_message(m.data, Int64).data for m in BagReader(bag).messages()]
    assert values == list(range(50)), (values, out)


def test_a_node_restarted_by_the_soak_joins_over_loopback_udp_only(ros: object, tmp_path: Path) -> None:
    """The environment ``bench soak`` restarts its controller with: the node process maps no Fast
    DDS shared-memory segment, binds only 127.0.0.1, and a node here (shared memory) hears it."""
    import rclpy
    from sensor_msgs.msg import JointState

    from pandahrc.bench.soak import udp_only_environment

    topic = f"/soak_rejoin_{os.getpid()}/joint_states"
    proc = subprocess.Popen(
        [sys.executable, "-m", "pandahrc.cli.main", "run", "hardware_node", "--ros-args"]
        + ["-p", "clock_mode:=realtime", "-r", f"/joint_states:={topic}"],
        env={**os.environ, **udp_only_environment(tmp_path)},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    node = rclpy.create_node(f"soak_rejoin_listener_{os.getpid()}")
    got: list[JointState] = []
    node.create_subscription(JointState, topic, got.append, 10)
    ex = make_executor()
    ex.add_node(node)
    try:
        assert spin_until(ex, lambda: len(got) >= 5, 60.0), "no joint state from the UDP-only process"
        segments = _shared_memory_segments(proc.pid)
        there = _bound(proc.pid)
    finally:
        ex.remove_node(node)
        node.destroy_node()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    assert segments == set(), segments
    assert there["udp"] and all(address == "127.0.0.1" for address, _ in there["udp"]), there
    assert there["tcp_listen"] == [], there
    assert len(got[0].position) == 7

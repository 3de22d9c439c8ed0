"""``pandahrc service list|call`` and ``topic pub`` against real nodes on loopback DDS, and their
refusals of bad input (one line on stderr, exit code 2) before any DDS traffic."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from collections.abc import Iterator
from typing import Any

import pytest
from conftest import side_domain

DOMAIN = side_domain(11)
CLI = [sys.executable, "-m", "pandahrc.cli.main"]


def _cli(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*CLI, *args], capture_output=True, text=True, timeout=timeout, env=os.environ.copy()
    )


def _one_line(r: subprocess.CompletedProcess[str], fragment: str) -> None:
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert len(lines) == 1 and lines[0].startswith("pandahrc: error: ") and fragment in lines[0], r.stderr


def _cli_beside(node: Any, *args: str) -> subprocess.CompletedProcess[str]:
    """The CLI run while ``node`` (of this test's process) spins in a thread of its own; the node
    is destroyed afterwards."""
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor()
    ex.add_node(node)
    stop = threading.Event()
    t = threading.Thread(target=lambda: [ex.spin_once(timeout_sec=0.02) for _ in iter(stop.is_set, True)])
    t.start()
    try:
        return _cli(*args)
    finally:
        stop.set()
        t.join(timeout=5)
        node.destroy_node()


@pytest.fixture
def hardware(ros: Any) -> Iterator[Any]:
    from rclpy.parameter import Parameter

    from pandahrc.nodes.composition import make_executor
    from pandahrc.nodes.hardware_node import HardwareNode

    hw = HardwareNode(parameter_overrides=[Parameter("autostart", value=False)], use_global_arguments=False)
    ex = make_executor()
    ex.add_node(hw)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.01)

    t = threading.Thread(target=spin, daemon=True)
    t.start()
    yield hw
    stop.set()
    t.join(timeout=5)
    ex.remove_node(hw)
    hw.destroy_node()


@pytest.mark.slow
def test_service_call_recovers_the_hardware_from_a_reflex(hardware: Any) -> None:
    from pandahrc.plant.simulated_panda import RobotMode

    r = _cli("service", "list", "-t", "--wait", "3")
    assert "/hardware/error_recovery [std_srvs/srv/Trigger]" in r.stdout, r.stdout
    r = _cli("service", "call", "/hardware/user_stop", "std_srvs/srv/SetBool", "{data: true}")
    assert r.returncode == 0 and "success: true" in r.stdout, (r.stdout, r.stderr)
    assert hardware.plant.mode == RobotMode.USER_STOPPED
    with hardware._lock:  # a latched reflex, as a watchdog would leave it
        hardware.plant.mode = RobotMode.REFLEX
        hardware.plant.current_errors = frozenset({"communication_constraints_violation"})
    r = _cli("service", "call", "/hardware/error_recovery", "std_srvs/srv/Trigger")
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == ["success: true", "message: errors cleared; robot idle"]
    assert hardware.plant.mode == RobotMode.IDLE and not hardware.plant.current_errors
    # a service of another type than the one named
    _one_line(_cli("service", "call", "/hardware/error_recovery", "std_srvs/srv/SetBool"), "is of type")


@pytest.mark.slow
def test_service_list_hides_the_tools_own_node_unless_asked(hardware: Any) -> None:
    r = _cli("service", "list", "--wait", "3")
    assert r.returncode == 0 and "/hardware/error_recovery" in r.stdout.split(), r.stderr
    assert not [name for name in r.stdout.split() if "_pandahrc_cli_" in name]
    r = _cli("service", "list", "--wait", "3", "--include-hidden-services")
    own = {name.rpartition("/")[2] for name in r.stdout.split() if name.startswith("/_pandahrc_cli_")}
    assert {"set_parameters", "get_parameters", "list_parameters"} <= own, r.stdout


@pytest.mark.slow
def test_topic_echo_once_prints_one_message_as_yaml(ros: Any) -> None:
    import yaml
    from sensor_msgs.msg import JointState

    node = ros.create_node("echo_source")
    pub = node.create_publisher(JointState, "/cli_echo/joints", 10)
    msg = JointState(name=["a", "b"], position=[0.5, -1.25])
    msg.header.frame_id = "base"
    msg.header.stamp.sec = 7
    node.create_timer(0.02, lambda: pub.publish(msg))
    r = _cli_beside(node, "topic", "echo", "/cli_echo/joints", "--once", "--wait", "15", "--timeout", "30")
    assert r.returncode == 0, r.stderr
    assert r.stdout.endswith("\n---\n") and r.stdout.count("---") == 1, r.stdout
    printed = yaml.safe_load(r.stdout.removesuffix("---\n"))
    assert printed == {
        "header": {"stamp": {"sec": 7, "nanosec": 0}, "frame_id": "base"},
        "name": ["a", "b"],
        "position": [0.5, -1.25],
        "velocity": [],
        "effort": [],
    }


@pytest.mark.slow
def test_topic_pub_delivers_the_messages(ros: Any) -> None:
    from std_msgs.msg import Float64MultiArray

    node = ros.create_node("pub_listener")
    got: list[list[float]] = []
    node.create_subscription(Float64MultiArray, "/cli_pub/values", lambda m: got.append(list(m.data)), 10)
    args = ("/cli_pub/values", "std_msgs/msg/Float64MultiArray", "{data: [1, 2.5]}")
    r = _cli_beside(node, "topic", "pub", *args, "--times", "3", "--rate", "20", "--wait", "15")
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == ["publishing #1", "publishing #2", "publishing #3"]
    assert got == [[1.0, 2.5]] * 3


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (("service", "call", "/hardware/error_recovery", "std_srvs/srv/NoSuch"), "unknown srv type"),
        (("service", "call", "/hardware/error_recovery", "std_srvs/msg/Trigger"), "not a srv type"),
        (("service", "call", "/hardware/user_stop", "std_srvs/srv/SetBool", "{data: 1}"), "not a bool"),
        (("service", "call", "/hardware/user_stop", "std_srvs/srv/SetBool", "{dta: true}"), "no such field"),
        (("service", "call", "/hardware/user_stop", "std_srvs/srv/SetBool", "{data: [}"), "not YAML"),
        (("service", "call", "/hardware/user_stop", "std_srvs/srv/SetBool", "[true]"), "not a mapping"),
        (("service", "call", "/no_such_service", "std_srvs/srv/Trigger", "--timeout", "0.5"), "not found"),
        (("service", "call", "bad name", "std_srvs/srv/Trigger"), "not a service name"),
        (("topic", "pub", "/t", "std_msgs/msg/Float64", "{data: .nan}"), "non-finite"),
        (("topic", "pub", "/t", "std_msgs/msg/Float64MultiArray", "{data: [1, .inf]}"), "non-finite"),
        (("topic", "pub", "/t", "std_msgs/msg/Int8", "{data: 300}"), "out of the range"),
        (("topic", "pub", "/t", "std_msgs/msg/String", "{data: 5}"), "not a string"),
        (("topic", "pub", "/t", "geometry_msgs/msg/Pose", "{position: {x: a}}"), "position.x"),
        (("topic", "pub", "/t", "no_pkg/msg/X", "{}"), "unknown msg type"),
        (("topic", "pub", "1t", "std_msgs/msg/Float64", "{data: 1}", "--once"), "not a topic name"),
    ],
)
def test_bad_requests_and_messages_are_one_line(args: tuple[str, ...], fragment: str, capsys: Any) -> None:
    """In process: everything here is refused before (or without) a graph to talk to."""
    from pandahrc.cli.main import main

    code = main(list(args))
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and fragment in lines[0], err


@pytest.mark.slow
def test_topic_echo_receives_a_latched_message_published_before_it_started(ros: Any) -> None:
    """``/robot_description`` is published once, transient-local: echo subscribes to match."""
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import String

    node = ros.create_node("latched_source")
    qos = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_publisher(String, "/cli_echo/latched", qos).publish(String(data="<robot/>"))
    r = _cli_beside(node, "topic", "echo", "/cli_echo/latched", "--once", "--wait", "15", "--timeout", "30")
    assert r.returncode == 0 and r.stdout == "data: <robot/>\n---\n", (r.stdout, r.stderr)

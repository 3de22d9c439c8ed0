"""The pandahrc CLI against running nodes: param set/get/list, topic list/hz, one-process layouts."""

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from pandahrc.nodes.cartesian_impedance_controller import CartesianImpedanceControllerNode
from pandahrc.nodes.composition import make_executor
from pandahrc.nodes.hardware_node import HardwareNode

CLI = [sys.executable, "-m", "pandahrc.cli.main"]


def _cli(*args, timeout=60):
    return subprocess.run(
        [*CLI, *args], capture_output=True, text=True, timeout=timeout, env=os.environ.copy()
    )


@pytest.fixture
def running_chain(ros):
    hw = HardwareNode(use_global_arguments=False)
    ctrl = CartesianImpedanceControllerNode(use_global_arguments=False)
    ex = make_executor()
    ex.add_node(hw)
    ex.add_node(ctrl)
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.01)

    t = threading.Thread(target=spin, daemon=True)
    t.start()
    yield hw, ctrl
    stop.set()
    t.join(timeout=5)
    for n in (hw, ctrl):
        ex.remove_node(n)
        n.destroy_node()


@pytest.mark.slow
def test_param_set_get_list_via_cli(running_chain):
    hw, ctrl = running_chain
    r = _cli("param", "set", "/cartesian_impedance_controller", "translational_stiffness", "321.0")
    assert r.returncode == 0, r.stderr
    assert ctrl.law.gains.stiffness[0] == 321.0
    r = _cli("param", "get", "/cartesian_impedance_controller", "translational_stiffness")
    assert r.returncode == 0 and r.stdout.strip() == "321.0", (r.stdout, r.stderr)
    r = _cli("param", "set", "/cartesian_impedance_controller", "translational_stiffness", "-1")
    assert r.returncode == 2 and "refused" in r.stderr and "range" in r.stderr
    assert r.stderr.count("\n") == 1  # one line, no traceback
    # an integer for a double, and an empty array back to the default (typed as ROS users type them)
    r = _cli("param", "set", "/cartesian_impedance_controller", "translational_stiffness", "400")
    assert r.returncode == 0, r.stderr
    assert ctrl.law.gains.stiffness[0] == 400.0
    r = _cli("param", "set", "/cartesian_impedance_controller", "q_nullspace", "[]")
    assert r.returncode == 0, r.stderr
    assert list(ctrl.get_parameter("q_nullspace").value) == []
    r = _cli("param", "set", "/cartesian_impedance_controller", "damping", "[.nan, 1, 1, 1, 1, 1]")
    assert r.returncode == 2 and "non-finite" in r.stderr and r.stderr.count("\n") == 1, r.stderr
    r = _cli("param", "list", "/cartesian_impedance_controller")
    assert "nullspace_stiffness" in r.stdout.split()


@pytest.mark.slow
def test_param_describe_and_dump_via_cli(running_chain):
    import yaml

    hw, ctrl = running_chain
    r = _cli("param", "describe", "/cartesian_impedance_controller", "translational_stiffness")
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == [
        "Parameter name: translational_stiffness",
        "  Type: double",
        "  Description: K_t [N/m] (franka range 0-400; here 0-5000)",
        "  Constraints:",
        "    Min value: 0.0",
        "    Max value: 5000.0",
        "    Additional constraints: a finite number in [0.0, 5000.0]",
    ]
    r = _cli("param", "describe", "/cartesian_impedance_controller", "no_such_parameter")
    assert r.returncode == 2 and "not declared" in r.stderr and r.stderr.count("\n") == 1
    r = _cli("param", "dump", "cartesian_impedance_controller")
    assert r.returncode == 0, r.stderr
    dumped = yaml.safe_load(r.stdout)
    assert list(dumped) == ["/cartesian_impedance_controller"]
    values = dumped["/cartesian_impedance_controller"]["ros__parameters"]
    names = ctrl.get_parameters_by_prefix("")
    assert set(values) == set(names)
    for name, param in names.items():
        expected = param.value
        assert values[name] == (
            list(expected) if hasattr(expected, "tolist") or isinstance(expected, tuple) else expected
        )


@pytest.mark.slow
def test_param_load_sets_a_dumped_file_back(running_chain, tmp_path):
    hw, ctrl = running_chain
    r = _cli("param", "dump", "/cartesian_impedance_controller")
    assert r.returncode == 0, r.stderr
    dumped = tmp_path / "impedance.yaml"
    dumped.write_text(r.stdout.replace("translational_stiffness: 200.0", "translational_stiffness: 321"))
    r = _cli("param", "load", "/cartesian_impedance_controller", str(dumped))
    assert r.returncode == 0, r.stderr
    assert "Set parameter translational_stiffness successful" in r.stdout.splitlines()
    assert "transport: read only, left as it is" in r.stdout.splitlines()
    assert ctrl.law.gains.stiffness[0] == 321.0
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    rotational_stiffness: -4\n    no_such: 1\n")
    r = _cli("param", "load", "/cartesian_impedance_controller", str(bad))
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "2 of 2 parameters refused" in r.stderr and "no_such: not declared" in r.stderr
    assert ctrl.get_parameter("rotational_stiffness").value != -4


@pytest.mark.slow
def test_node_list_node_info_and_topic_info(running_chain):
    for _ in range(4):  # cross-process discovery on loopback takes 0-3 s
        r = _cli("node", "list", "--wait", "3")
        if {"/hardware", "/cartesian_impedance_controller"} <= set(r.stdout.split()):
            break
    assert {"/hardware", "/cartesian_impedance_controller"} <= set(r.stdout.split()), r.stdout
    assert not [n for n in r.stdout.split() if "/_" in n]  # the tool's own node is hidden
    r = _cli("node", "info", "/cartesian_impedance_controller", "--wait", "3")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    subscribers, publishers = lines.index("  Subscribers:"), lines.index("  Publishers:")
    assert "    /joint_states: sensor_msgs/msg/JointState" in lines[subscribers:publishers]
    assert "    /hardware/torque_command: sensor_msgs/msg/JointState" in lines[publishers:]
    r = _cli("topic", "info", "/hardware/torque_command")
    assert r.returncode == 0, r.stderr
    head, pubs, subs = r.stdout.splitlines()
    assert head == "Type: sensor_msgs/msg/JointState" and pubs == "Publisher count: 1"
    assert subs == "Subscription count: 1"
    r = _cli("node", "info", "/no_such_node", "--wait", "1")
    assert r.returncode == 2 and "not found" in r.stderr and r.stderr.count("\n") == 1


@pytest.mark.slow
def test_topic_list_and_hz(running_chain):
    # cross-process discovery on loopback takes 0-3 s (more under load): retry a few times
    for _ in range(4):
        r = _cli("topic", "list", "-t", "--wait", "3")
        if "/joint_states [sensor_msgs/msg/JointState]" in r.stdout:
            break
    assert "/joint_states [sensor_msgs/msg/JointState]" in r.stdout, r.stdout
    r = _cli("topic", "hz", "/joint_states", "--window", "2", "--wait", "10")  # its own discovery
    assert r.returncode == 0 and "average rate" in r.stdout


def test_unknown_node_and_scenario_give_one_line_errors():
    r = _cli("run", "no_such_node")
    assert r.returncode == 2 and "unknown node" in r.stderr and "Traceback" not in r.stderr
    r = _cli("scenario", "run", "no_such_scenario")
    assert r.returncode == 2 and "no scenario" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.slow
def test_one_process_per_node_layout_exchanges_messages(tmp_path):
    """hardware_node and the controller as two processes (ros2 run style) talk over DDS."""
    stats = tmp_path / "hw.json"
    ctrl = subprocess.Popen([*CLI, "run", "cartesian_impedance_controller"])
    time.sleep(1.5)
    # max_sim_time far past what the test waits for: the stream must still be running once the
    # echo's subscription is discovered (0-3 s on loopback); both are stopped at >= 0.5 s
    hw = subprocess.Popen(
        [
            *CLI,
            "run",
            "hardware_node",
            "--ros-args",
            "-p",
            "max_sim_time:=120.0",
            "-p",
            f"stats_file:={stats}",
        ]
    )
    try:
        r = _cli(
            "topic", "echo", "/hardware/torque_command", "--count", "1", "--wait", "15", "--timeout", "30"
        )
        assert "effort" in r.stdout, r.stderr
        sim_time, deadline = 0.0, time.monotonic() + 60
        while sim_time < 0.5 and time.monotonic() < deadline:
            r = _cli("topic", "echo", "/hardware/status", "--count", "1", "--wait", "5", "--timeout", "10")
            found = re.findall(r"key: time\n\s+value: '?([0-9.]+)", r.stdout)
            sim_time = float(found[0]) if found else sim_time
    finally:
        for p in (hw, ctrl):
            p.send_signal(signal.SIGINT)
        for p in (hw, ctrl):
            p.wait(timeout=20)
    import json

    data = json.loads(stats.read_text())
    assert data["sim_time"] >= 0.5  # lockstep across processes reached the end
    assert data["success_rate_overall"] == 1.0


@pytest.mark.slow
def test_params_file_and_launch_file_load(tmp_path):
    """A ROS 2 YAML launch file: param files and name/value params reach the nodes (--processes)."""
    stats = tmp_path / "hw.json"
    launch = tmp_path / "two.launch.yaml"
    launch.write_text(
        "launch:\n"
        "  - arg: {name: gain, default: '150.0'}\n"
        "  - node:\n"
        "      pkg: pandahrc\n"
        "      exec: cartesian_impedance_controller\n"
        "      param: [{from: $(find-pkg-share pandahrc)/config/cartesian_impedance_controller.yaml}]\n"
        "  - node:\n"
        "      pkg: pandahrc\n"
        "      exec: hardware_node\n"
        "      name: hardware\n"
        "      param:\n"
        "        - from: $(find-pkg-share pandahrc)/config/hardware_node.yaml\n"
        "        - {name: observer_gain, value: $(var gain)}\n"
        f"        - {{name: stats_file, value: '{stats}'}}\n"
    )
    proc = subprocess.Popen(
        [*CLI, "launch", str(launch), "gain:=160.0", "--processes"], start_new_session=True
    )
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            r = _cli("param", "get", "/hardware", "observer_gain", "--timeout", "2")
            if r.returncode == 0:
                break
        assert r.stdout.strip() == "160.0"
        r = _cli("param", "get", "/cartesian_impedance_controller", "equilibrium_filter")
        assert r.stdout.strip() == "0.005"
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=30)
        finally:
            with contextlib.suppress(ProcessLookupError):  # whatever is left: no node outlives it
                os.killpg(proc.pid, signal.SIGKILL)


@pytest.mark.slow
def test_launched_nodes_end_with_a_killed_launcher(tmp_path):
    """SIGKILL of ``launch --processes`` (no chance to forward anything) still ends its nodes."""
    launch = tmp_path / "one.launch.yaml"
    launch.write_text("launch:\n  - node: {pkg: pandahrc, exec: cartesian_impedance_controller}\n")
    proc = subprocess.Popen([*CLI, "launch", str(launch), "--processes"], start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        children: list[int] = []
        while time.monotonic() < deadline and not children:
            time.sleep(0.5)
            children = [int(c) for c in _child_pids(proc.pid)]
        assert children, "the launcher started no node process"
        proc.kill()
        proc.wait(timeout=10)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and any(_alive(c) for c in children):
            time.sleep(0.2)
        assert not any(_alive(c) for c in children)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)


def _child_pids(pid: int) -> list[str]:
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return path.read_text().split() if path.exists() else []


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != "Z"


def test_output_folder_refuses_an_existing_bag(tmp_path):
    (tmp_path / "bag").mkdir()
    r = _cli("scenario", "run", "impedance_push", "--output", str(tmp_path), "--quiet")
    assert r.returncode == 2 and "exists" in r.stderr and "Traceback" not in r.stderr


def test_offline_scenario_with_output_writes_its_summary_and_says_there_is_no_bag(tmp_path):
    """An MPVI scenario runs its law offline: --output keeps the numbers and says why no bag exists."""
    out = tmp_path / "out"
    r = _cli("scenario", "run", "mpvi_double_integrator", "--output", str(out), "--quiet", timeout=180)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr and "records no bag" in r.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["record"] is None and summary["metrics"]["min_h"] >= 0.0
    assert not (out / "bag").exists() and not (out / "report").exists()


def test_offline_scenario_refuses_an_explicit_record_after_writing_its_summary(tmp_path):
    bag, summary_file = tmp_path / "bag", tmp_path / "s.json"
    r = _cli(
        "scenario",
        "run",
        "mpvi_double_integrator",
        "--record",
        str(bag),
        "--json",
        str(summary_file),
        "--quiet",
        timeout=180,
    )
    assert r.returncode == 2 and "records no bag" in r.stderr and "Traceback" not in r.stderr
    assert json.loads(summary_file.read_text())["record"] is None and not bag.exists()


@pytest.mark.parametrize(
    ("override", "reason"),
    [
        ("params.gamma=-1", "gamma must be > 0"),
        ("params.r_input=-1", "R >= 0"),
        ("params.gamma=abc", "could not convert"),
    ],
)
def test_offline_scenario_parameters_are_refused_in_one_line(override, reason):
    r = _cli("scenario", "run", "mpvi_double_integrator", "--set", override, "--quiet")
    assert r.returncode == 2 and reason in r.stderr and "Traceback" not in r.stderr


@pytest.mark.slow
def test_a_launcher_started_with_sigint_ignored_still_stops_on_sigint(tmp_path):
    """A shell without job control starts background commands with SIGINT ignored; ``launch
    --processes`` takes SIGINT back, so a test or a supervisor can stop it and its nodes."""
    launch = tmp_path / "one.launch.yaml"
    launch.write_text("launch:\n  - node: {pkg: pandahrc, exec: cartesian_impedance_controller}\n")
    proc = subprocess.Popen(
        [*CLI, "launch", str(launch), "--processes"],
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            r = _cli(
                "param", "get", "/cartesian_impedance_controller", "equilibrium_filter", "--timeout", "3"
            )
            if r.returncode == 0:
                break
        assert r.returncode == 0, r.stderr
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)


def test_output_into_a_closed_pipe_stops_quietly():
    """``pandahrc ... | head``: the reader goes away; the command stops without a traceback."""
    proc = subprocess.Popen([*CLI, "scenario", "list"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # before the command has written anything
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 141 and err == b"", (proc.returncode, err)


def test_the_summary_prints_the_chains_own_speed_and_overall_rate_only_when_it_has_them(capsys):
    from pandahrc.cli.scenario import print_summary

    base = {"scenario": "s", "mode": "realtime", "real_time_factor": 0.8, "control_command_success_rate": 1.0}
    print_summary({**base, "chain_real_time_factor": 0.9948, "success_rate_overall": 0.99153})
    lines = capsys.readouterr().out.splitlines()
    names = [line.split()[0] for line in lines]
    assert names.index("real_time_factor") + 1 == names.index("chain_real_time_factor")
    assert f"{'success_rate_overall':30s} 0.9915" in lines
    print_summary(base)  # a direct run: neither line
    out = capsys.readouterr().out
    assert "chain_real_time_factor" not in out and "success_rate_overall" not in out

"""``pandahrc bench soak``: the realtime chain as processes under every kind of injected fault.

A short soak (about 40 s of wall time after the robot first moves, the hardware at speed factor
0.1 so a loaded two-core machine keeps up): the report has every key, every injected fault is
detected and recovered, no reflex happened that was not injected (but for those while a restarted
process joins the domain, from its start until 2 s after its nodes were seen, reported apart), and
the recorder's bag lost nothing up to its kill.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path
from typing import Any

import pytest
from conftest import side_domain

from pandahrc.bench.soak import FAULT_KINDS, soak, success_timeline

DOMAIN = side_domain(23)  # the `ros` fixture's: no other test's nodes in the graph

KEYS = (
    "rss_growth_mb",
    "faults_injected",
    "faults_recovered",
    "unexpected_reflexes",
    "success_rate_outside_faults",
    "bag_messages_lost",
    "time_to_recover_s",
    "commands_refused",
    "cpu_percent_by_process",
    "machine",
)


@pytest.mark.slow
def test_short_soak_recovers_every_fault(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("ROS_DOMAIN_ID", side_domain(19))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    out = soak(0.6, warmup_s=10.0, fault_period_s=3.0, speed_factor=0.1, progress=False)
    (tmp_path / "soak.json").write_text(json.dumps(out, default=float))
    # the hardware's own account of each reflex and recovery (its cause), for a failure's message
    log = Path(out["logs"]) / "hardware.log"
    lines = log.read_text(errors="replace").splitlines() if log.exists() else []
    hardware_said = [ln for ln in lines if "reflex" in ln.lower() or "recover" in ln.lower()]
    controller_log = Path(out["logs"]) / "controller.log"
    controller_said = (
        controller_log.read_text(errors="replace").splitlines()[-15:] if controller_log.exists() else []
    )
    shutil.rmtree(out["logs"], ignore_errors=True)
    # a failure's message: the whole timeline (a string, which pytest does not shorten)
    timeline = json.dumps({k: out[k] for k in ("reflexes", "faults", "starts", "joins")}, default=float)
    timeline += "\n" + "\n".join(hardware_said[-20:]) + "\ncontroller:\n" + "\n".join(controller_said)
    assert all(k in out for k in KEYS), sorted(out)
    # the schedule starts with the controller kill, whatever else fits in the time
    assert out["faults"][0]["kind"] == "controller_kill" and out["faults_injected"] >= 2, out["faults"]
    assert [f["kind"] for f in out["faults"]] == [
        FAULT_KINDS[i % len(FAULT_KINDS)] for i in range(out["faults_injected"])
    ]
    assert out["faults_recovered"] == out["faults_injected"], timeline
    assert out["faults"][0]["errors"] == "communication_constraints_violation"
    # the robot is recovered once the restarted controller's node was seen
    kills = [f for f in out["faults"] if f["kind"] == "controller_kill"]
    assert all(f["joined_s"] is not None and f["joined_s"] < f["time_to_recover_s"] for f in kills), timeline
    # a node joining the domain (each restart) can hold a running node's DDS write for about a
    # third of a second, a reflex at any speed: reported apart (JOIN_WINDOW_S); any other fails
    assert out["unexpected_reflexes"] == out["unexpected_reflexes_after_a_join"], timeline
    assert out["nodes_joined"] >= 6, out["nodes_joined"]  # the five processes' nodes, restarts
    assert out["bag_messages_lost"] == 0 and out["bag_messages_lost_unknown"] == 0
    bursts = [f for f in out["faults"] if f["kind"] == "bad_commands"]
    assert all(f["refused"] == 20 for f in bursts)
    assert out["commands_refused"] == 20 * len(bursts)
    assert out["process_exits"] == []
    cpu = out["cpu_percent_by_process"]
    assert set(cpu) == {"hardware", "controller", "classifier", "filter", "recorder", "soak"}
    assert all(v is None or 0.0 <= v <= 100.0 * (os.cpu_count() or 1) for v in cpu.values()), cpu
    assert cpu["hardware"] is not None and cpu["hardware"] > 0.0


def test_a_joining_window_runs_from_a_start_to_2_s_after_the_last_join_before_the_next_start() -> None:
    from pandahrc.bench.soak import JOIN_WINDOW_S, joining_windows

    starts = [(10.0, "recorder"), (4.0, "controller")]
    joins = [(5.5, "/cartesian_impedance_controller"), (11.5, "/pandahrc_bag_recorder"), (11.7, "/x")]
    assert joining_windows(starts, joins) == [
        (4.0, 5.5 + JOIN_WINDOW_S, "controller"),
        (10.0, 11.7 + JOIN_WINDOW_S, "recorder"),
    ]
    # a process not (yet) seen in the graph: from its start for JOIN_WINDOW_S
    assert joining_windows([(1.0, "hardware")], []) == [(1.0, 1.0 + JOIN_WINDOW_S, "hardware")]
    # a join seen before the start is not the start's
    assert joining_windows([(3.0, "filter")], [(2.9, "/cbf_safety_filter")]) == [(3.0, 5.0, "filter")]


def test_the_success_timeline_bins_the_counters_and_flags_the_faults() -> None:
    # (time, cycles, fresh, skipped) every 5 s from t0 = 100; a fault's window 114-116 holds the
    # sample at 115; the hardware restarted at 125 (its counters from 0 again)
    samples = [
        (100.0, 0, 0, 0),
        (105.0, 5000, 5000, 0),
        (110.0, 10000, 9990, 0),
        (115.0, 15000, 14000, 2),
        (120.0, 20000, 14500, 7),
        (125.0, 100, 90, 0),
        (130.0, 5100, 5090, 0),
    ]
    timeline = success_timeline(samples, lambda t: 114.0 <= t <= 116.0, t0=100.0, bin_s=10.0)
    assert timeline == [
        {"t": 0.0, "cycles": 10000, "success_rate": 0.999, "skipped": 0, "in_fault": False},
        {"t": 10.0, "cycles": 10000, "success_rate": 0.451, "skipped": 7, "in_fault": True},
        {"t": 20.0, "cycles": 5000, "success_rate": 1.0, "skipped": 0, "in_fault": False},
    ]
    assert success_timeline(samples[:1], lambda t: False, t0=100.0) == []


def test_a_controller_is_seen_joining_by_its_command_publisher_alone(ros: Any) -> None:
    """A restarted controller whose name's count did not change (the killed one's lease ran out in
    the same look) still counts as joined: a new publisher of its command topic."""
    from sensor_msgs.msg import JointState

    from pandahrc.bench.soak import CONTROLLER_NODE, CONTROLLER_TOPIC, Monitor

    monitor = Monitor(sample_every=1)
    try:
        time.sleep(0.3)  # a look at the graph before the publisher exists
        t0 = time.monotonic()
        assert monitor.controller_joined_since(t0) is None
        node = ros.create_node("stand_in_for_a_controller")
        node.create_publisher(JointState, CONTROLLER_TOPIC, 10)
        end = time.monotonic() + 10.0
        while monitor.controller_joined_since(t0) is None and time.monotonic() < end:
            time.sleep(0.05)
        seen = monitor.controller_joined_since(t0)
        assert seen is not None and t0 <= seen <= time.monotonic()
        assert all(name != CONTROLLER_NODE for t, name in monitor.joins if t >= t0)
        assert monitor.controller_joined_since(time.monotonic()) is None
        node.destroy_node()
    finally:
        monitor.close()


def test_a_restarted_node_joins_again_under_its_old_name() -> None:
    from collections import Counter

    from pandahrc.bench.soak import joined_nodes

    before = Counter({"/hardware": 1, "/cartesian_impedance_controller": 1})
    # the killed controller is still listed while its replacement joins
    now = Counter({"/hardware": 1, "/cartesian_impedance_controller": 2, "/pandahrc_bag_record_7": 1})
    assert joined_nodes(before, now) == ["/cartesian_impedance_controller", "/pandahrc_bag_record_7"]
    assert joined_nodes(now, before) == []
    assert joined_nodes(now, Counter({"/cartesian_impedance_controller": 1})) == []


def test_scheduling_goes_to_the_named_process_only() -> None:
    from pandahrc.bench.soak import Scheduling, process_commands

    s = Scheduling({"hardware": 60, "controller": 50}, {"hardware": "1"}, spin_margin=0.0)
    assert s.env("hardware") == {"PANDAHRC_RT_PRIORITY": "60", "PANDAHRC_CPUS": "1"}
    assert s.env("controller") == {"PANDAHRC_RT_PRIORITY": "50"}
    assert s.env("recorder") == {}
    assert "spin_margin:=0.0" in process_commands(1.0, 0.0)["hardware"]
    assert "start_paused:=true" in process_commands(1.0)["hardware"]
    assert not any(a.startswith("spin_margin") for a in process_commands(1.0)["hardware"])
    assert "poll_period:=0.01" in process_commands(1.0)["classifier"]
    assert "poll_period:=0.0" in process_commands(1.0, classifier_poll_period=0.0)["classifier"]
    assert "poll_state:=true" in process_commands(1.0)["filter"]
    assert "poll_state:=false" in process_commands(1.0, filter_poll_state=False)["filter"]


def test_a_restarted_recorder_joins_over_udp_unless_asked_to_join_as_the_first(tmp_path: Path) -> None:
    from pandahrc.bench.soak import COUNTER_TOPIC, recorder_command

    first = recorder_command(tmp_path / "bag_0", restart=False, rejoin="udp")
    assert first[-5:] == ["bag", "record", "-o", str(tmp_path / "bag_0"), COUNTER_TOPIC]
    assert recorder_command(tmp_path / "b", restart=True, rejoin="udp")[-1] == "--no-shared-memory"
    assert "--no-shared-memory" not in recorder_command(tmp_path / "b", restart=True, rejoin="shared-memory")


def test_composed_layout_runs_controller_and_filter_as_the_processes_do(tmp_path: Path) -> None:
    from pandahrc.bench.soak import composed_launch_file, process_commands
    from pandahrc.nodes.launch_file import load_launch_file

    separate = process_commands(1.0)
    launch = composed_launch_file(tmp_path / "cf.launch.yaml")
    composed = process_commands(1.0, composed_launch=launch)
    assert set(composed) == {"hardware", "controller", "classifier"}
    assert composed["controller"][-2:] == ["launch", str(launch)]
    plan = load_launch_file(launch, {})
    by_exec = {n.executable: list(n.ros_args) for n in plan.nodes}
    assert set(by_exec) == {"cartesian_impedance_controller", "cbf_safety_filter"}

    def pairs(args: list[str]) -> set[tuple[str, str]]:
        flags = args[args.index("--ros-args") + 1 :]
        return {(f, v) for f, v in zip(flags[::2], flags[1::2], strict=True) if not v.startswith("__node")}

    for executable, role in (
        ("cartesian_impedance_controller", "controller"),
        ("cbf_safety_filter", "filter"),
    ):
        # the same parameters and remaps as the separate process
        assert pairs(by_exec[executable]) == pairs(separate[role])


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--rt-priority", "hardware=0"], "priority must be 1-99"),
        (["--rt-priority", "robot=50"], "ROLE one of hardware"),
        (["--rt-priority", "controller=high"], "integer 1-99"),
        (["--cpus", "hardware=7"], "this machine has CPUs"),
        (["--spin-margin", "-1"], "spin-margin"),
        (["--classifier-poll-period", "0.5"], "must be in [0, 0.1]"),
        (["--compose-filter", "--rt-priority", "filter=50"], "runs in the controller's process"),
        (["--filter-poll-state", "yes"], "invalid choice: 'yes'"),
        (["--recorder-rejoin", "tcp"], "invalid choice: 'tcp'"),
        (["--controller-rejoin", "udp4"], "invalid choice: 'udp4'"),
    ],
)
def test_bad_scheduling_options_get_one_line_and_exit_2(args: list[str], message: str) -> None:
    import os
    import subprocess
    import sys

    r = subprocess.run(
        [sys.executable, "-m", "pandahrc.cli.main", "bench", "soak", "--minutes", "1", *args],
        capture_output=True,
        text=True,
        timeout=120,
        env=os.environ.copy(),
    )
    err = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(err) == 1 and message in err[0], r.stderr

"""launch/*.launch.yaml: ROS 2 YAML launch files that ``pandahrc launch`` reads and runs."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pandahrc.nodes.launch_file import LaunchFileError, load_launch_file, package_share_dir
from pandahrc.nodes.registry import NODE_TYPES

LAUNCH = Path(__file__).resolve().parent.parent / "launch"
FILES = sorted(p.name for p in LAUNCH.glob("*.launch.yaml"))
CLI = [sys.executable, "-m", "pandahrc.cli.main"]


def test_one_launch_file_per_setup():
    assert set(FILES) >= {
        "impedance.launch.yaml",
        "stiction_nullspace.launch.yaml",  # Paper I
        "contact_classification.launch.yaml",  # Paper II
        "cbf_safety_filter.launch.yaml",  # Papers IV, V
        "mpvi.launch.yaml",  # Paper VI
        "teach_session.launch.yaml",
        "interactive.launch.yaml",  # pandahrc interactive
    }


@pytest.mark.parametrize("name", FILES)
def test_each_launch_file_reads_and_loads_each_node_s_parameter_file(name):
    plan = load_launch_file(LAUNCH / name)
    assert plan.nodes
    for node in plan.nodes:
        assert node.executable in NODE_TYPES
        assert package_share_dir() / "config" / f"{node.executable}.yaml" in node.parameter_files
        assert node.ros_args[0] == "--ros-args"
        pairs = list(zip(node.ros_args, node.ros_args[1:], strict=False))
        assert all(("--params-file", str(path)) in pairs for path in node.parameter_files)


def _write(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "x.launch.yaml"
    path.write_text(body)
    return path


NODE = "  - node:\n      pkg: pandahrc\n      exec: hardware_node\n"


def test_arguments_substitutions_params_remaps_and_namespace(tmp_path):
    path = _write(
        tmp_path,
        "launch:\n"
        "  - arg: {name: mode, default: realtime, choice: [{value: lockstep}, {value: realtime}]}\n"
        "  - arg: {name: k}\n"
        "  - let: {name: ns, value: robot_$(var k)}\n" + NODE + "      name: hw\n"
        "      namespace: $(var ns)\n"
        "      param:\n"
        "        - {name: clock_mode, value: $(var mode)}\n"
        "        - {name: observer_gain, value: $(var k)}\n"
        "        - {name: q0, value: [0.0, 1.0]}\n"
        "        - {name: group, param: [{name: inner, value: 'true'}]}\n"
        "      remap: [{from: /a, to: /b_$(var k)}]\n",
    )
    plan = load_launch_file(path, {"k": "2"})
    (node,) = plan.nodes
    assert node.name == "hw" and node.namespace == "/robot_2"
    assert node.parameters == {
        "clock_mode": "realtime",
        "observer_gain": 2,
        "q0": [0.0, 1.0],
        "group.inner": True,
    }
    args = list(node.ros_args)
    assert args[:5] == ["--ros-args", "-r", "__node:=hw", "-r", "__ns:=/robot_2"]
    assert args[5:7] == ["-p", "clock_mode:=realtime"] and "/a:=/b_2" in args and "group.inner:=true" in args
    assert plan.values == {"mode": "realtime", "k": "2", "ns": "robot_2"}


@pytest.mark.parametrize(
    ("body", "arguments", "reason"),
    [
        ("  - include: {file: x}\n", {}, ":2: action 'include' is not implemented"),
        (NODE + "      env: [{name: A, value: '1'}]\n", {}, ":5: 'node' has 'env'"),
        (NODE + "      param: [{name: a, value: $(env HOME)}]\n", {}, "'$(env HOME)' is not implemented"),
        (NODE + "      output: log\n", {}, "only 'output: screen'"),
        ("  - node: {pkg: demo_nodes_py, exec: talker}\n", {}, "starts only pandahrc nodes"),
        ("  - node: {pkg: pandahrc, exec: nope}\n", {}, "unknown exec 'nope'"),
        ("  - arg: {name: a}\n" + NODE, {}, "'a' has no default: give a:=VALUE"),
        ("  - arg: {name: a, default: x, choice: [{value: x}]}\n" + NODE, {"a": "y"}, "must be one of ['x']"),
        (NODE, {"b": "1"}, "unknown launch argument(s) ['b']"),
        (NODE + "      param: [{name: a, value: $(var z)}]\n", {}, "no launch argument 'z' declared"),
        (NODE + "      param: [{from: /nonexistent.yaml}]\n", {}, "does not exist"),
    ],
)
def test_what_is_not_implemented_is_refused_with_its_line(tmp_path, body, arguments, reason):
    path = _write(tmp_path, "launch:\n" + body)
    with pytest.raises(LaunchFileError, match=None) as info:
        load_launch_file(path, arguments)
    assert reason in str(info.value) and str(path) in str(info.value)
    r = subprocess.run(
        [*CLI, "launch", str(path), *(f"{k}:={v}" for k, v in arguments.items())],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and reason in r.stderr and r.stderr.count("\n") == 1, r.stderr


#: launch arguments that keep a file from opening a window (test_interactive_viewer.py opens it under Xvfb)
WINDOWLESS = {"interactive.launch.yaml": {"viewer": "false"}}


def _graph_names(ros, timeout: float, want: set[str], present: bool = True) -> set[str]:
    """The node names in the graph once all of ``want`` are there (``present``) or none is."""
    probe = ros.create_node("launch_probe")
    try:
        end = time.monotonic() + timeout
        while True:
            ros.spin_once(probe, timeout_sec=0.2)
            seen = {f"{ns.rstrip('/')}/{n}" for n, ns in probe.get_node_names_and_namespaces()}
            done = want <= seen if present else not want & seen
            if done or time.monotonic() > end:
                return seen
    finally:
        probe.destroy_node()


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "layout"),
    [(f, "composed") for f in FILES] + [("impedance.launch.yaml", "processes")],
)
def test_pandahrc_launch_runs_each_file(ros, name, layout):
    """Start the file (the hardware stops at 0.2 s of simulated time), see its nodes, stop it."""
    arguments = {"max_sim_time": "0.2", **WINDOWLESS.get(name, {})}
    plan = load_launch_file(LAUNCH / name, arguments)
    want = {f"{n.namespace or ''}/{n.name}" for n in plan.nodes}
    given = [f"{k}:={v}" for k, v in arguments.items()]
    cmd = [*CLI, "launch", name, *given, *(["--processes"] if layout == "processes" else [])]
    # the previous file's nodes (same names) must have left the graph before this one starts
    assert not want & _graph_names(ros, 30.0, want, present=False)
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=os.environ.copy()
    )
    try:
        seen = _graph_names(ros, 90.0, want)
        assert proc.poll() is None, proc.communicate()[0]
        assert want <= seen, (want - seen, seen)
    finally:
        proc.send_signal(signal.SIGINT)
        out = proc.communicate(timeout=60)[0]
    assert proc.returncode == 0, out
    assert "Traceback" not in out, out


def test_teach_session_launch_file_carries_the_scenario_s_values():
    """teach_session.launch.yaml starts the chain the teach_session scenario composes, with its values."""
    import yaml

    from pandahrc.experiments.learning.tasks import load_task
    from pandahrc.experiments.teach.session import chain_spec, session_scene
    from pandahrc.scenarios.loader import load_scenario

    spec = load_scenario("teach_session")
    task = load_task(str(spec["task"]), dof=7)
    expected = chain_spec(spec, task, session_scene(task, spec))
    plan = load_launch_file(LAUNCH / "teach_session.launch.yaml")
    got = {n.executable: dict(n.parameters) for n in plan.nodes}
    hardware = got.pop("hardware_node")
    assert yaml.safe_load(hardware.pop("scene")) == {"scene": expected["scene"]}
    assert hardware.pop("max_sim_time") == expected["duration"]
    assert hardware.pop("clock_mode") == "lockstep"
    assert hardware == expected["hardware"]
    assert list(got) == [n["type"] for n in expected["nodes"]]
    for entry in expected["nodes"]:
        params = got[entry["type"]]
        want = dict(entry["parameters"])
        if "script" in want:
            assert yaml.safe_load(params.pop("script")) == yaml.safe_load(want.pop("script"))
        if "profiles_file" in want:
            assert Path(params.pop("profiles_file")).resolve() == Path(want.pop("profiles_file")).resolve()
        assert params == want, entry["type"]
    (controller,) = (n for n in plan.nodes if n.executable == "cartesian_impedance_controller")
    remap = next(iter(expected["nodes"][0]["remap"].items()))
    assert "{}:={}".format(*remap) in controller.ros_args

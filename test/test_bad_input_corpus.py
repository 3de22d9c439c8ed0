"""The bad-input corpus: every CLI verb on bad input answers in exactly one line on stderr with
the documented exit code (doc/cli.md: 2 bad input, 1 a damaged bag used up to the damage), no
traceback, no hang, and no harmful value accepted.

The fast tier calls ``main()`` in this process (file descriptors captured, so rcl's own logging
counts as a line too) under an alarm that turns a hang into a failure; the slow tier runs the
CLI as a process against real nodes (``param set`` of the values the nodes must refuse) and
plays the damaged bags.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from bad_bags import small_bag, variants
from conftest import side_domain

REPO = Path(__file__).resolve().parents[1]
DEMO = REPO / "bags" / "demo_peg_in_hole"
ONE_LINE = re.compile(r"^(pandahrc[\w -]*: )?error: \S")
HANG_S = 60  # an in-process case still running after this is a hang


class Hang(Exception):
    pass


def _alarm(signum: int, frame: Any) -> None:
    raise Hang


def run_main(args: list[str], capfd: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    """``main(args)`` -> (exit code, stdout, stderr); SystemExit counts as its code."""
    from pandahrc.cli.main import main

    capfd.readouterr()
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(HANG_S)
    try:
        try:
            code = main(args)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 2
        except Hang:
            pytest.fail(f"hang: pandahrc {' '.join(args)} still running after {HANG_S} s")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    out, err = capfd.readouterr()
    return code, out, err


def assert_one_line(code: int, err: str, expected_code: int, fragment: str = "") -> None:
    lines = err.strip().splitlines()
    assert "Traceback" not in err, err
    assert code == expected_code, (code, err)
    assert len(lines) == 1 and ONE_LINE.match(lines[0]), err
    assert fragment in lines[0], (fragment, lines[0])


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("corpus")
    launch = {
        "non_mapping": "launch:\n  - 5\n",
        "int_param": "launch:\n  - node: {pkg: pandahrc, exec: hardware_node, param: [{name: observer_gain, "
        "value: -5}]}\n",
        "missing_params": "launch:\n  - node: {pkg: pandahrc, exec: hardware_node, param: [{from: "
        "/nonexistent/p.yaml}]}\n",
        "bad_yaml": "launch: [\n",
        "no_root": "x: 1\n",
        "empty": "",
        "bad_exec": "launch:\n  - node: {pkg: pandahrc, exec: nope}\n",
        "binary": "\x00\x01\x02launch",
    }
    for name, text in launch.items():
        (d / f"{name}.launch.yaml").write_text(text)
    (d / "existing_file").write_text("hi\n")
    (d / "not_yaml.yaml").write_text("a: [\n")
    (d / "used").mkdir()
    (d / "used" / "x").write_text("x")
    (d / "random.mcap").write_bytes(os.urandom(2048))
    return d


def _cases(d: Path) -> list[tuple[list[str], int, str]]:
    """(arguments, exit code, a fragment of the line) for every verb."""
    scenario = ["scenario", "run", "impedance_push", "--quiet"]
    irlc = ["irlc", "run", "--demo", str(DEMO), "--task", "peg_in_hole", "--out", str(d / "irlc_out")]
    return [
        # usage errors of any verb: one line
        ([], 2, "required"),
        (["no_such_verb"], 2, "invalid choice"),
        (["run"], 2, "required"),
        # run
        (["run", "no_such_node"], 2, "unknown node"),
        (["run", "hardware_node", "-r"], 2, "only ROS arguments"),
        (["run", "hardware_node", "--ros-args", "-r"], 2, "-r needs a remap"),
        (["run", "hardware_node", "--ros-args", "-p"], 2, "-p needs a parameter"),
        (["run", "hardware_node", "--ros-args", "-p", "observer_gain"], 2, "NAME:=VALUE"),
        (["run", "hardware_node", "--ros-args", "--params-file", "/nonexistent.yaml"], 2, "No such file"),
        (["run", "hardware_node", "--ros-args", "--params-file", str(d / "not_yaml.yaml")], 2, "not YAML"),
        (["run", "hardware_node", "--ros-args", "-p", "observer_gain:=-1"], 2, "must be in"),
        (["run", "hardware_node", "--ros-args", "-p", "observer_gain:=.nan"], 2, "finite"),
        (["run", "hardware_node", "--ros-args", "-p", "clock_mode:=bogus"], 2, "must be one of"),
        (["run", "contact_classifier", "--ros-args", "-p", "N:=100000"], 2, "N"),
        # launch
        (["launch", str(d / "non_mapping.launch.yaml")], 2, "mapping"),
        (["launch", str(d / "int_param.launch.yaml")], 2, "observer_gain"),
        (["launch", str(d / "missing_params.launch.yaml")], 2, "does not exist"),
        (["launch", str(d / "bad_yaml.launch.yaml")], 2, "not YAML"),
        (["launch", str(d / "no_root.launch.yaml")], 2, "root key"),
        (["launch", str(d / "empty.launch.yaml")], 2, "root key"),
        (["launch", str(d / "bad_exec.launch.yaml")], 2, "unknown exec"),
        (["launch", str(d / "binary.launch.yaml")], 2, ""),
        (["launch", "/nonexistent.launch.yaml"], 2, "no launch file"),
        (["launch", "impedance.launch.yaml", "bogus"], 2, "NAME:=VALUE"),
        (["launch", "impedance.launch.yaml", "nosuch:=1"], 2, "unknown launch argument"),
        # scenario run: the --set values of the issue, and more
        ([*scenario, "--set", "duration=[1,2]"], 2, "duration"),
        ([*scenario, "--set", "nodes=5"], 2, "nodes must be a list"),
        ([*scenario, "--set", "nodes.0.type=x"], 2, "unknown node"),
        ([*scenario, "--set", "hardware.q0=[0,0]"], 2, "q0"),
        ([*scenario, "--record", str(d / "existing_file")], 2, "exists"),
        ([*scenario, "--output", str(d / "existing_file")], 2, ""),
        ([*scenario, "--set", "duration=0"], 2, "duration"),
        ([*scenario, "--set", "duration=-1"], 2, "duration"),
        ([*scenario, "--set", "duration=.nan"], 2, "finite"),
        ([*scenario, "--set", "duration=1e9"], 2, "duration"),
        ([*scenario, "--set", "script.0.force=[.nan,0,0]"], 2, "finite"),
        ([*scenario, "--set", "script.0.force=[1,2]"], 2, "3 numbers"),
        ([*scenario, "--set", "script.0.body=no_such_body"], 2, "no_such_body"),
        ([*scenario, "--set", "script.0.t=-1"], 2, "script.0.t"),
        ([*scenario, "--set", "script=5"], 2, "script"),
        ([*scenario, "--set", "kind=builtins:print"], 2, "unknown scenario kind"),
        ([*scenario, "--set", "metrics=builtins:print"], 2, "unknown scenario metrics"),
        (
            [*scenario, "--set", "nodes.0.parameters.translational_stiffness=1e12"],
            2,
            "translational_stiffness",
        ),
        ([*scenario, "--set", "nodes.0.parameters.no_such=1"], 2, "unknown key"),
        ([*scenario, "--set", "noequals"], 2, "key=value"),
        ([*scenario, "--set", "nodes.99.type=x"], 2, "nodes"),
        ([*scenario, "--mode", "bogus"], 2, "invalid choice"),
        ([*scenario, "--seed", "x"], 2, "invalid int"),
        ([*scenario, "--min-success-rate", "2"], 2, "[0, 1]"),
        (["scenario", "run", "../../etc/passwd"], 2, "no scenario"),
        # irlc
        ([*irlc[:3], "/nonexistent", *irlc[4:]], 2, ""),
        ([*irlc[:3], str(d / "random.mcap"), *irlc[4:]], 2, ""),
        ([*irlc[:5], "no_such_task", *irlc[6:]], 2, "no_such_task"),
        ([*irlc[:7], str(d / "used")], 2, ""),
        ([*irlc, "--iterations", "0"], 2, "--iterations"),
        ([*irlc, "--record-every", "0"], 2, "--record-every"),
        ([*irlc, "--duration", "0"], 2, "--duration"),
        (["irlc", "record-demo", "--task", "no_such_task", "-o", str(d / "demo_out")], 2, "no_such_task"),
        # topic pub / service call: refused before any traffic
        (["topic", "pub", "/t", "std_msgs/msg/Float64", "{data: .nan}"], 2, "non-finite"),
        (["topic", "pub", "/t", "std_msgs/msg/Float64", "{data: [}"], 2, "not YAML"),
        (["topic", "pub", "/t", "std_msgs/msg/Float64", "{x: 1}"], 2, "no such field"),
        (["topic", "pub", "/t", "no_pkg/msg/X"], 2, "unknown msg type"),
        (["topic", "pub", "/t", "std_msgs/msg/Float64", "--rate", "0"], 2, "--rate"),
        (["topic", "pub", "/t", "std_msgs/msg/Float64", "--times", "0"], 2, "--times"),
        (["topic", "echo", "/t", "--wait", "-1"], 2, "--wait"),
        (["topic", "echo", "/t", "--once", "--count", "2"], 2, "not allowed with"),
        (["topic", "info", "/t", "--wait", "0"], 2, "--wait"),
        (["node", "info"], 2, "required"),
        (["node", "list", "--wait", "-1"], 2, "--wait"),
        (["topic", "hz", "/t", "--window", ".nan"], 2, "--window"),
        (["service", "call", "/hardware/error_recovery", "std_srvs/srv/NoSuch"], 2, "unknown srv type"),
        (["service", "call", "/hardware/user_stop", "std_srvs/srv/SetBool", "{data: 2}"], 2, "not a bool"),
        (["service", "call", "/hardware/user_stop", "std_srvs/srv/SetBool", "- [x"], 2, "not YAML"),
        (["service", "call", "/no_such", "std_srvs/srv/Trigger", "--timeout", "0.3"], 2, "not found"),
        (["service", "call", "/x", "std_srvs/srv/Trigger", "--timeout", "-1"], 2, "--timeout"),
        # param / sim: bounded waits, values checked before the graph is asked
        (["param", "get", "/hardware", "observer_gain", "--timeout", "-1"], 2, "--timeout"),
        (["param", "set", "/no_such_node", "x", "1", "--timeout", "0.3"], 2, "not found"),
        (["sim", "step", "0"], 2, "> 0"),
        (["sim", "step", "2.5"], 2, "whole number"),
        (["sim", "speed"], 2, "takes a factor"),
        (["sim", "speed", ".nan"], 2, "number"),
        (["sim", "speed", "nan"], 2, "finite"),
        (["sim", "pause", "--timeout", "-1"], 2, "--timeout"),
        (["sim", "pause", "3"], 2, "takes no value"),
        (["sim", "bogus"], 2, "invalid choice"),
        # bench arguments
        (["bench", "no_such"], 2, "invalid choice"),
        (["bench", "loop", "--lockstep-time", "0"], 2, "--lockstep-time"),
        (["bench", "loop", "--json", str(d)], 2, "folder"),
        (["bench", "direct-loop", "--seed", "x"], 2, "invalid int"),
        (["bench", "soak", "--minutes", "0"], 2, "--minutes"),
        (["bench", "soak", "--minutes", ".nan"], 2, "--minutes"),
        (["bench", "soak", "--json", "/proc/no/such/x.json"], 2, "--json"),
        # bag / report arguments
        (["bag", "info", "/nonexistent"], 2, ""),
        (["bag", "info", str(d / "random.mcap")], 2, "not an MCAP"),
        (["bag", "play", str(d / "random.mcap"), "--rate", "0"], 2, "--rate"),
        (["bag", "play", str(d / "random.mcap"), "--clock", "0"], 2, "--clock"),
        (["bag", "play", str(d / "random.mcap"), "--start-offset", "-1"], 2, "--start-offset"),
        (["bag", "record", "-o", str(d / "rec")], 2, "nothing to record"),
        (["bag", "record", "-o", str(d / "rec"), "/t", "--duration", "0"], 2, "--duration"),
        (["report", "/nonexistent", "-o", str(d / "rep")], 2, ""),
        (["interactive", "--speed", "0"], 2, "--speed"),
        (["interactive", "--duration", "-1"], 2, "--duration"),
    ]


def _case_ids() -> list[str]:
    return [" ".join(a)[:70] or "(none)" for a, _c, _f in _cases(Path("/d"))]


@pytest.mark.parametrize("index", range(len(_cases(Path("/d")))), ids=_case_ids())
def test_bad_arguments_are_one_line(index: int, files: Path, capfd: pytest.CaptureFixture[str]) -> None:
    args, expected, fragment = _cases(files)[index]
    code, _out, err = run_main(args, capfd)
    assert_one_line(code, err, expected, fragment)


@pytest.fixture(scope="module")
def bad_bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("bad_bags")
    data = small_bag(d / "good").read_bytes()
    out = {}
    for name, content in variants(data).items():
        out[name] = d / f"{name}.mcap"
        out[name].write_bytes(content)
    return out


def _bag_names() -> list[str]:
    """The variant names (of a bag built once for the ids: the layout is the same every time)."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        return list(variants(small_bag(Path(tmp) / "b").read_bytes()))


BAG_NAMES = _bag_names()


def _assert_bag_answer(code: int, err: str, name: str, play: bool = False) -> None:
    """0 (the damage is not in what was read, e.g. a header size the index makes unneeded),
    1 (damaged, used up to the damage) or 2 (not a bag; for ``play``, also a bag whose damage
    leaves no topic to play): never anything else, one line."""
    if play and code == 2 and "the bag has no topics" in err:
        assert_one_line(code, err, 2)
        return
    assert "Traceback" not in err, err
    assert code in (0, 1, 2), (name, code, err)
    if code:
        assert_one_line(code, err, code, "")
    else:
        assert err.strip() == "", err
    if name.startswith(("truncated", "bit_rot", "zeroed")) or name.endswith("_no_summary"):
        assert code == 1, (name, code, err)  # the damage is found and said
    if name in ("random_bytes", "empty", "half_magic"):
        assert code == 2 and "not an MCAP file" in err, err


@pytest.mark.parametrize("name", BAG_NAMES)
def test_bag_info_on_damaged_files(
    name: str, bad_bags: dict[str, Path], capfd: pytest.CaptureFixture[str]
) -> None:
    code, _out, err = run_main(["bag", "info", str(bad_bags[name])], capfd)
    assert "Traceback" not in err and code in (0, 1, 2), (code, err)
    if code:
        assert_one_line(code, err, code)
    if name.startswith("truncated") or name.endswith("_no_summary"):
        assert code == 1, err  # info reads the summary: a bit-rotted chunk behind it is play's/report's


@pytest.mark.parametrize("name", BAG_NAMES)
def test_report_on_damaged_files(
    name: str, bad_bags: dict[str, Path], tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    code, _out, err = run_main(["report", str(bad_bags[name]), "-o", str(tmp_path / "r")], capfd)
    _assert_bag_answer(code, err, name)


# -- slow tier: processes and real nodes ----------------------------------------------------------

DOMAIN = side_domain(13)
CLI = [sys.executable, "-m", "pandahrc.cli.main"]


def _cli(*args: str, timeout: float = 90.0) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(REPO), "ROS_DOMAIN_ID": DOMAIN}
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout, env=env)


@pytest.mark.slow
@pytest.mark.parametrize(
    "args",
    [
        ["run", "hardware_node", "--ros-args", "-r"],
        ["run", "hardware_node", "--ros-args", "-r", "__node:=1bad"],
        ["scenario", "run", "impedance_push", "--set", "duration=[1,2]"],
        ["launch", "/nonexistent.launch.yaml"],
    ],
)
def test_bad_input_as_a_process_is_one_line(args: list[str]) -> None:
    """The same answers from a fresh interpreter (nothing of this test process helps)."""
    r = _cli(*args)
    assert_one_line(r.returncode, r.stderr, 2)


@pytest.fixture
def nodes(ros: Any) -> Iterator[dict[str, Any]]:
    """Hardware, impedance, contact classifier and CBF filter composed in this process."""
    from pandahrc.nodes.composition import make_executor
    from pandahrc.nodes.registry import node_class

    names = ("hardware_node", "cartesian_impedance_controller", "contact_classifier", "cbf_safety_filter")
    made = {n: node_class(n)(use_global_arguments=False) for n in names}
    ex = make_executor()
    for node in made.values():
        ex.add_node(node)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.01)

    t = threading.Thread(target=spin, daemon=True)
    t.start()
    yield made
    stop.set()
    t.join(timeout=5)
    for node in made.values():
        ex.remove_node(node)
        node.destroy_node()


HARMFUL = [
    ("/cartesian_impedance_controller", "damping", "[.nan, 1, 1, 1, 1, 1]", "non-finite"),
    ("/cartesian_impedance_controller", "damping", "{a: .nan}", "not a parameter value"),
    ("/cartesian_impedance_controller", "q_nullspace", "[1e12, 0, 0, 0, 0, 0, 0]", "q_nullspace"),
    ("/cartesian_impedance_controller", "translational_stiffness", "1e12", "refused"),
    ("/contact_classifier", "N", "100000", "refused"),
    ("/cbf_safety_filter", "stiffness", "[1e12, 1e12, 1e12, 10, 10, 10]", "refused"),
    ("/cbf_safety_filter", "damping", "[1e12, 1, 1, 1, 1, 1]", "refused"),
    ("/cbf_safety_filter", "fallback_joint_damping", "[1e12, 40, 40, 40, 10, 10, 5]", "refused"),
    ("/hardware", "torque_thresholds_upper", "[0, 0, 0, 0, 0, 0, 0]", "refused"),
    ("/hardware", "force_thresholds_upper", "[0, 0, 0, 0, 0, 0]", "refused"),
    ("/hardware", "observer_gain", ".nan", "refused"),
    ("/hardware", "observer_gain", "abc", "refused"),
]


@pytest.mark.slow
def test_param_set_refuses_harmful_values_in_one_line(nodes: dict[str, Any]) -> None:
    """One process runs every ``param set`` (a fresh rclpy context each): one line, exit 2, and
    the node's value is unchanged."""
    import json

    before = {(n, p): nodes_value(nodes, n, p) for n, p, _v, _f in HARMFUL}
    script = (
        "import contextlib, io, json, sys\n"
        "from pandahrc.cli.main import main\n"
        "out = []\n"
        "for node, name, value in json.loads(sys.argv[1]):\n"
        "    err = io.StringIO()\n"
        "    with contextlib.redirect_stderr(err):\n"
        "        code = main(['param', 'set', node, name, value, '--timeout', '20'])\n"
        "    out.append([code, err.getvalue()])\n"
        "print(json.dumps(out))\n"
    )
    cases = [[n, p, v] for n, p, v, _f in HARMFUL]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    r = subprocess.run(
        [sys.executable, "-c", script, json.dumps(cases)],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert r.returncode == 0, r.stderr
    answers = json.loads(r.stdout.strip().splitlines()[-1])
    for (node, name, value, fragment), (code, err) in zip(HARMFUL, answers, strict=True):
        assert_one_line(code, err, 2, fragment)
        assert nodes_value(nodes, node, name) == before[(node, name)], (node, name, value)


def nodes_value(nodes: dict[str, Any], node: str, name: str) -> Any:
    by_name = {n.get_name(): n for n in nodes.values()}
    value = by_name[node.lstrip("/")].get_parameter(name).value
    return list(value) if hasattr(value, "__len__") and not isinstance(value, str) else value


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n in BAG_NAMES if not n.startswith("truncated_in_chunk")])
def test_bag_play_on_damaged_files(
    name: str, bad_bags: dict[str, Path], capfd: pytest.CaptureFixture[str]
) -> None:
    args = ["bag", "play", str(bad_bags[name]), "--rate", "50", "--wait-for-subscribers", "0"]
    code, _out, err = run_main(args, capfd)
    _assert_bag_answer(code, err, name, play=True)

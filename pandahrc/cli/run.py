"""``pandahrc run NODE [--ros-args ...]`` and ``pandahrc launch FILE [NAME:=VALUE ...] [--processes]``.

A launch file is a ROS 2 launch file in the YAML frontend format (``launch/*.launch.yaml``, which
``ros2 launch pandahrc FILE`` runs on a Jazzy install); :mod:`pandahrc.nodes.launch_file` reads
it and refuses, with the line, what it does not implement. ``FILE`` is a path or the name of a
file in the package's ``launch/``.

Composed (default): every node in this process on one EventsExecutor. ``--processes``:
one process per node (``pandahrc run``), stopped together on Ctrl-C/SIGTERM.
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import time
from typing import Any

import yaml

from pandahrc.cli.errors import CliError
from pandahrc.nodes.launch_file import (
    LaunchFileError,
    LaunchPlan,
    find_launch_file,
    load_launch_file,
    parse_launch_arguments,
)
from pandahrc.nodes.registry import NODE_TYPES, node_class, node_main

#: ROS arguments that take the next argument as their value
_ROS_FLAGS_WITH_VALUE = {
    "-r": "a remap FROM:=TO",
    "--remap": "a remap FROM:=TO",
    "-p": "a parameter NAME:=VALUE",
    "--param": "a parameter NAME:=VALUE",
    "--params-file": "a parameter file",
    "-e": "an enclave",
    "--enclave": "an enclave",
    "--log-level": "a log level",
    "--log-config-file": "a log configuration file",
}


def check_ros_arguments(ros_args: list[str]) -> None:
    """What rcl would refuse with a traceback-shaped error, refused first in one line: a flag with
    nothing after it, a remap or parameter without ``:=``, a parameter file that is missing or not
    YAML."""
    from pandahrc.ros.yaml_values import load_yaml

    in_ros = False
    for i, arg in enumerate(ros_args):
        if arg in ("--ros-args", "--"):
            in_ros = arg == "--ros-args"
            continue
        if not in_ros or arg not in _ROS_FLAGS_WITH_VALUE:
            continue
        value = ros_args[i + 1] if i + 1 < len(ros_args) else None
        if value is None or value in ("--ros-args", "--"):
            raise CliError(f"{arg} needs {_ROS_FLAGS_WITH_VALUE[arg]} after it")
        if arg in ("-r", "--remap", "-p", "--param") and ":=" not in value:
            raise CliError(f"{arg} takes {_ROS_FLAGS_WITH_VALUE[arg]}, got {value!r}")
        if arg == "--params-file":
            try:
                with open(value, "rb") as f:
                    load_yaml(f)
            except OSError as exc:
                raise CliError(f"parameter file {value!r}: {exc.strerror}") from None
            except yaml.YAMLError as exc:
                problem = getattr(exc, "problem", None) or type(exc).__name__
                raise CliError(f"parameter file {value!r} is not YAML ({problem})") from None


def cmd_run(args: argparse.Namespace) -> int:
    try:
        main = node_main(args.node)
    except KeyError as exc:
        raise CliError(str(exc.args[0])) from None
    if args.ros_args and args.ros_args[0] != "--ros-args":
        raise CliError(
            f"{args.node} takes only ROS arguments, after --ros-args (got {args.ros_args[0]!r}), "
            "e.g. pandahrc run hardware_node --ros-args -p clock_mode:=realtime"
        )
    check_ros_arguments(args.ros_args)
    main([sys.argv[0], *args.ros_args])
    return 0


def _launch_plan(args: argparse.Namespace) -> LaunchPlan:
    try:
        plan = load_launch_file(find_launch_file(args.file), parse_launch_arguments(args.arguments))
    except LaunchFileError as exc:
        raise CliError(str(exc)) from None
    if args.show_args:
        for a in plan.arguments:
            default = "(required)" if a.default is None else f"default {a.default!r}"
            choices = f", one of {list(a.choices)}" if a.choices else ""
            print(f"{a.name}: {a.description} [{default}{choices}]")
    return plan


def _end_with_parent() -> None:
    """In a launched node process: end it (SIGTERM) when the launcher ends, even by SIGKILL
    (Linux ``PR_SET_PDEATHSIG``; elsewhere nothing), so no node outlives its launch."""
    if sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG = 1


def _stop(procs: list[subprocess.Popen[bytes]], grace: float = 10.0) -> None:
    """Wait ``grace`` s for the nodes told to stop, then terminate, then kill what is left."""
    deadline = time.monotonic() + grace
    for p in procs:
        try:
            p.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def cmd_launch(args: argparse.Namespace) -> int:
    plan = _launch_plan(args)
    if args.show_args:
        return 0
    nodes = plan.nodes
    if args.processes:
        procs = [
            subprocess.Popen(
                [sys.executable, "-m", "pandahrc.cli.main", "run", n.executable, *n.ros_args],
                preexec_fn=_end_with_parent,
            )
            for n in nodes
        ]

        def _forward(signum: int, frame: Any) -> None:
            for p in procs:
                if p.poll() is None:
                    p.send_signal(signal.SIGINT)

        signal.signal(signal.SIGTERM, _forward)
        try:
            for p in procs:
                p.wait()
        except KeyboardInterrupt:
            _forward(signal.SIGINT, None)
            _stop(procs)
        return max((p.returncode or 0) for p in procs) if procs else 0

    return run_composed(plan)


def run_composed(plan: LaunchPlan, until_finished: bool = False) -> int:
    """Every node of ``plan`` in this process on one EventsExecutor, until Ctrl-C/SIGTERM or shutdown
    (with ``until_finished``, also once a node with ``finished`` (the hardware at ``max_sim_time``) is)."""
    import rclpy

    from pandahrc.nodes.composition import rcl_error_text, spin_until_shutdown
    from pandahrc.nodes.process_settings import freeze_after_start_up, scheduling_from_environment
    from pandahrc.ros.environment import configure_dds_environment

    configure_dds_environment()
    try:
        settings = scheduling_from_environment()
    except ValueError as exc:
        raise CliError(str(exc)) from None
    rclpy.init(args=[])
    instances = []
    try:
        for n in plan.nodes:
            instances.append(node_class(n.executable)(cli_args=list(n.ros_args), use_global_arguments=False))
        freeze_after_start_up(settings)
    except RuntimeError as exc:  # rcl refused the node's ROS arguments
        for node in instances:
            node.destroy_node()
        rclpy.try_shutdown()
        raise CliError(rcl_error_text(exc)) from None
    except ValueError as exc:
        for node in instances:
            node.destroy_node()
        rclpy.try_shutdown()
        raise CliError(str(exc)) from None
    except KeyboardInterrupt:  # Ctrl-C while the nodes start: a stop like any other
        for node in instances:
            node.destroy_node()
        rclpy.try_shutdown()
        return 0

    def finished() -> bool:
        return until_finished and any(getattr(node, "finished", False) for node in instances)

    try:
        spin_until_shutdown(instances, until=finished)
    finally:
        rclpy.try_shutdown()
    return 0


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("run", help="run one node (ros2 run)")
    p.add_argument("node", help=f"one of: {', '.join(sorted(NODE_TYPES))}")
    p.add_argument("ros_args", nargs=argparse.REMAINDER, help="--ros-args ... (remaps, -p, --params-file)")
    p.set_defaults(func=cmd_run)
    p = subparsers.add_parser("launch", help="start the nodes of a ROS 2 launch file (launch/*.launch.yaml)")
    p.add_argument("file", help="a path, or a file name in the package's launch/ (impedance.launch.yaml)")
    p.add_argument("arguments", nargs="*", metavar="NAME:=VALUE", help="launch arguments")
    p.add_argument("--show-args", action="store_true", help="list the file's launch arguments and exit")
    p.add_argument("--processes", action="store_true", help="one process per node (default: composed)")
    p.set_defaults(func=cmd_launch)

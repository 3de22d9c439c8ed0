"""``pandahrc interactive [SCENE] [--speed X] [--no-viewer] [--duration S]``: push the robot by hand.

Runs ``launch/interactive.launch.yaml`` composed: the realtime hardware node with MuJoCo's passive
viewer, the impedance controller behind the SCBF safety filter, the contact classifier. ``SCENE``
is a YAML file with a ``scene`` block, or the name of one in the package's ``config/scenes/``
(default ``teach_cell``) or of a scenario in ``config/scenarios/`` that has one; its spheres
marked ``obstacle: true`` are the safety filter's obstacles. Without a display it says so in one
line (exit code 2).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import yaml

from pandahrc.cli.argument_types import positive_float
from pandahrc.cli.errors import CliError

DEFAULT_SCENE = "teach_cell"


def scene_file(name: str) -> Path:
    """A path as given, else ``config/scenes/NAME.yaml``, else ``config/scenarios/NAME.yaml``."""
    from pandahrc.nodes.launch_file import package_share_dir

    path = Path(name)
    if path.is_file():
        return path
    config = package_share_dir() / "config"
    for folder in ("scenes", "scenarios"):
        candidate = config / folder / f"{name.removesuffix('.yaml')}.yaml"
        if candidate.is_file():
            return candidate
    known = sorted(p.stem for p in (config / "scenes").glob("*.yaml"))
    raise CliError(f"no scene {name!r}: give a YAML file with a 'scene' block, or one of {known}")


def scene_obstacles(path: Path) -> tuple[list[float], list[str]]:
    """``[x, y, z, r] * n`` and the names of the scene's spheres marked ``obstacle: true``."""
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise CliError(f"cannot read scene {str(path)!r}: {exc}") from None
    scene = data.get("scene") if isinstance(data, dict) else None
    if not isinstance(scene, dict):
        raise CliError(f"{path}: no 'scene' block")
    spheres: list[float] = []
    names: list[str] = []
    for obj in scene.get("objects") or []:
        if obj.get("obstacle") and obj.get("type") == "sphere":
            spheres += [float(v) for v in obj["pos"]] + [float(obj["size"][0])]
            names.append(str(obj["name"]))
    if not names:
        raise CliError(f"{path}: no sphere marked 'obstacle: true' for the safety filter")
    return spheres, names


def cmd_interactive(args: argparse.Namespace) -> int:
    from pandahrc.cli.run import run_composed
    from pandahrc.nodes.launch_file import LaunchFileError, find_launch_file, load_launch_file
    from pandahrc.nodes.viewer import display_problem

    if not 0.1 <= args.speed <= 10.0:
        raise CliError(f"--speed must be in [0.1, 10], got {args.speed}")
    if args.duration is not None and args.duration <= 0:
        raise CliError(f"--duration must be positive, got {args.duration}")
    if not args.no_viewer:
        reason = display_problem()
        if reason:
            raise CliError(reason)
    path = scene_file(args.scene).resolve()
    spheres, names = scene_obstacles(path)
    arguments = {
        "scene": str(path),
        "sphere_obstacles": yaml.safe_dump(spheres, default_flow_style=True).strip(),
        "obstacle_names": yaml.safe_dump(names, default_flow_style=True).strip(),
        "viewer": "false" if args.no_viewer else "true",
        "speed_factor": repr(float(args.speed)),
        "max_sim_time": repr(float(args.duration or 0.0)),
    }
    try:
        plan = load_launch_file(find_launch_file("interactive.launch.yaml"), arguments)
    except LaunchFileError as exc:
        raise CliError(str(exc)) from None
    return run_composed(plan, until_finished=args.duration is not None)


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "interactive", help="push the simulated robot in MuJoCo's viewer (impedance + classifier + CBF)"
    )
    p.add_argument("scene", nargs="?", default=DEFAULT_SCENE, help="scene YAML file or name (teach_cell)")
    p.add_argument("--speed", type=positive_float, default=1.0, help="simulated time per wall time, 0.1-10")
    p.add_argument("--no-viewer", action="store_true", help="the same nodes without a window")
    p.add_argument("--duration", type=positive_float, default=None, help="stop after this simulated time [s]")
    p.set_defaults(func=cmd_interactive)

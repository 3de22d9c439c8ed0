"""``pandahrc irlc run|record-demo``: iterative reference learning (Paper III) on the simulated Panda.

``pandahrc irlc record-demo --task peg_in_hole -o bags/demo_peg_in_hole [--seed 0]`` records a
kinesthetic demonstration (EE pose on ``/franka_robot_state_broadcaster/current_pose``), on the
direct closed loop or ``--via nodes``.

``pandahrc irlc run --demo BAG --task peg_in_hole [--method irlc|ilc] [--iterations N] [--seed S]
[--via direct|nodes] --out DIR`` replays the demonstration as the impedance reference (iteration
0), updates the reference after each execution (IRLC Eq. 13 or linear ILC Eq. 35) and runs the
next: ``cartesian_impedance_controller`` following the reference on the direct closed loop
(``direct``, default) or the real nodes composed over loopback DDS (``nodes``); the same seed
gives the same joint-state stream (each iteration's ``digest`` in the summary). Each iteration
is recorded to its own bag ``DIR/iteration_NN`` (EE pose and the executed reference,
``/cartesian_impedance_controller/equilibrium_pose``); ``DIR/summary.json`` is written once,
atomically, at the end. It stops after the first completed iteration unless ``--continue``.

Failures (a demo bag without the pose topic, a truncated bag, an unknown task, an output folder
in use) are one line on stderr and exit code 2; nothing in ``DIR`` then looks like a finished run.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from pandahrc.cli.errors import CliError
from pandahrc.plant.sensing.profile import profile_names

EXIT_BAD_INPUT = 2
VIA = ("direct", "nodes")
REFERENCE_TOPIC = "/cartesian_impedance_controller/equilibrium_pose"


def _errors() -> tuple[type[BaseException], ...]:
    from pandahrc.experiments.learning.tasks import TaskError
    from pandahrc.learning.demonstration_bag import BagError, DemonstrationError

    return (BagError, DemonstrationError, TaskError)


def _check_out_dir(out: Path) -> None:
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise CliError(
            f"output folder {str(out)!r} exists and is not empty (choose a new one)", EXIT_BAD_INPUT
        )


def _write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(json.dumps(data, indent=2, allow_nan=True) + "\n")
    os.replace(tmp, path)


def _record_iteration(folder: Path, rec: Any, reference: Any, every: int) -> None:
    from pandahrc.learning.demonstration_bag import DEMO_TOPIC
    from pandahrc.learning.pose_bag import PoseBagWriter

    t0_ns = int(round(reference.t0 * 1e9))
    with PoseBagWriter(folder, [DEMO_TOPIC, REFERENCE_TOPIC]) as bag:
        for k in range(0, len(reference), every):
            stamp = t0_ns + k * 1_000_000
            bag.write(DEMO_TOPIC, stamp, rec.positions[k], rec.quaternions[k])
            p, q = reference.pose(k)
            bag.write(REFERENCE_TOPIC, stamp, p, q)


def _load_reference_bag(path: str, demo: Any) -> Any:
    """The executed reference of an iteration bag, on the demonstration's grid and chart."""
    from pandahrc.learning.pose_bag import read_poses
    from pandahrc.learning.pose_trajectory import PoseTrajectory

    series = read_poses(path, REFERENCE_TOPIC)
    ref = PoseTrajectory.from_samples(
        series.stamps_ns * 1e-9, series.positions, series.quaternions, demo.chart
    )
    if abs(ref.t0 - demo.t0) > 1e-6 or abs(len(ref) - len(demo)) > 10:
        raise CliError(
            f"initial reference {path!r} spans {ref.duration:.3f} s from {ref.t0:.3f} s; the demonstration "
            f"{demo.duration:.3f} s from {demo.t0:.3f} s (use a reference learned on the same demonstration)",
            EXIT_BAD_INPUT,
        )
    xi = ref.xi[: len(demo)]
    if len(xi) < len(demo):
        xi = np.vstack([xi, np.repeat(xi[-1:], len(demo) - len(xi), axis=0)])
    return demo.with_values(xi)


def _prerequisite_reference(
    task: Any, demo: Any, seed: int, progress: bool, via: str
) -> tuple[Any, dict[str, Any]]:
    """Run the task named by ``initial_reference`` and return the reference of its last iteration."""
    from tqdm import tqdm

    from pandahrc.experiments.learning.campaign import LearningCampaign
    from pandahrc.experiments.learning.tasks import load_task

    spec = task.spec.get("initial_reference") or {}
    base = load_task(str(spec["task"]), dof=task.dof).with_sensing(task.sensing)
    n = int(spec.get("iterations", 7))
    camp = LearningCampaign(base, demo, str(spec.get("method", "irlc")), seed=seed, via=via)
    bar = tqdm(total=n, desc=f"{base.name} (initial reference)", unit="it", disable=not progress)
    for _ in range(n):
        report, _ = camp.step()
        bar.update(1)
        bar.set_postfix(completed=report.completed, err_mm=f"{report.tracking_error * 1e3:.1f}")
        line = _iteration_line(report)
        if progress:
            tqdm.write(line)
        else:
            print(line, flush=True)
    bar.close()
    info = {
        "task": base.name,
        "method": camp.method,
        "iterations": n,
        "completed": [r.completed for r in camp.reports],
        "reference_of_iteration": n - 1,
    }
    return camp.last_executed_reference, info


def _iteration_line(r: Any) -> str:
    dv = "" if r.dV is None else f" dV={r.dV:+.4f} J"
    return (
        f"iteration {r.iteration}: {'completed' if r.completed else 'not completed'} ({r.detail}); "
        f"tracking error {r.tracking_error * 1e3:.2f} mm RMS, V={r.V:.4f} J{dv}, "
        f"|dF| mean {r.dF_mean:.2f} N max {r.dF_max:.2f} N, conditions (18)-(20) "
        f"{'hold' if r.conditions_hold else 'violated'}; {r.wall_time:.1f} s wall"
    )


def cmd_run(args: argparse.Namespace) -> int:
    """``irlc run``: the learning loop; see the module docstring."""
    try:
        return _run(args)
    except _errors() as exc:
        raise CliError(str(exc), EXIT_BAD_INPUT) from None


def _run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from pandahrc.experiments.learning.campaign import LearningCampaign
    from pandahrc.experiments.learning.tasks import load_task
    from pandahrc.learning.demonstration_bag import load_demonstration

    out = Path(args.out)
    _check_out_dir(out)
    if args.iterations < 1:
        raise CliError("--iterations must be >= 1", EXIT_BAD_INPUT)
    if args.record_every < 1:
        raise CliError("--record-every must be >= 1 ms", EXIT_BAD_INPUT)
    task = load_task(args.task, dof=args.dof).with_sensing(args.sensing)
    demo = load_demonstration(args.demo)
    if args.duration is not None:
        if args.duration <= 0.1:
            raise CliError("--duration must be > 0.1 s", EXIT_BAD_INPUT)
        demo = demo.first(args.duration)
    progress = not args.no_progress
    initial_info: dict[str, Any] | None = None
    initial = None
    if args.initial_reference:
        initial = _load_reference_bag(args.initial_reference, demo)
        initial_info = {"bag": str(args.initial_reference)}
    elif task.initial_reference_task:
        initial, initial_info = _prerequisite_reference(task, demo, args.seed, progress, args.via)
    camp = LearningCampaign(task, demo, args.method, seed=args.seed, initial_reference=initial, via=args.via)
    out.mkdir(parents=True, exist_ok=True)
    n_samples = len(demo)
    bar = tqdm(
        total=args.iterations * n_samples,
        desc=f"{task.name} {args.method}",
        unit="ms",
        unit_scale=False,
        disable=not progress,
    )
    t_start = time.perf_counter()
    completed_at: int | None = None
    done = 0
    for i in range(args.iterations):
        bar.set_description(f"{task.name} {args.method} iteration {i}")

        def tick(k: int, n: int, base: int = done) -> None:
            bar.n = base + k
            bar.refresh()

        report, rec = camp.step(on_progress=tick if progress else None)
        done += n_samples
        bar.n = done
        bar.set_postfix(completed=report.completed, err_mm=f"{report.tracking_error * 1e3:.1f}")
        line = _iteration_line(report)
        if progress:
            tqdm.write(line)
        else:
            print(line, flush=True)
        _record_iteration(out / f"iteration_{i:02d}", rec, camp.last_executed_reference, args.record_every)
        if report.completed and completed_at is None:
            completed_at = i
            if not args.continue_after:
                break
    bar.close()
    wall = time.perf_counter() - t_start
    reports = [r.as_dict() for r in camp.reports]
    gains = camp.gains
    summary: dict[str, Any] = {
        "task": task.name,
        "kind": task.kind,
        "method": args.method,
        "via": args.via,
        "dof": task.dof,
        "seed": args.seed,
        "sensing": task.sensing,
        "demonstration": str(args.demo),
        "demonstration_duration": demo.duration,
        "initial_reference": initial_info,
        "completed_at": completed_at,
        "completed_iterations": [r["iteration"] for r in reports if r["completed"]],
        "iterations": reports,
        "gains": {
            "stiffness": gains.stiffness.tolist(),
            "damping": gains.damping.tolist(),
            "beta": gains.beta,
            "position_gain": gains.position_gain.tolist(),
            "upsilon": gains.upsilon.tolist(),
        },
        "ilc": camp.ilc_criterion or None,
        "wall_time": wall,
        "wall_time_per_iteration": wall / max(1, len(reports)),
        "bags": [f"iteration_{r['iteration']:02d}" for r in reports],
    }
    _write_json_atomic(out / "summary.json", summary)
    verdict = f"completed at iteration {completed_at}" if completed_at is not None else "not completed"
    print(
        f"{task.name} ({args.method}): {verdict}; {len(reports)} iterations, "
        f"{summary['wall_time_per_iteration']:.1f} s wall per iteration; summary: {out / 'summary.json'}"
    )
    return 0


def cmd_record_demo(args: argparse.Namespace) -> int:
    """``irlc record-demo``: one simulated kinesthetic demonstration into a bag folder."""
    from tqdm import tqdm

    from pandahrc.experiments.learning.demonstration import record_demonstration
    from pandahrc.experiments.learning.tasks import load_task

    try:
        out = Path(args.output)
        _check_out_dir(out)
        task = load_task(args.task)
        if task.demonstration_task != task.name:
            raise CliError(
                f"task {task.name!r} replays the demonstration of {task.demonstration_task!r}; "
                f"record that one (pandahrc irlc record-demo --task {task.demonstration_task} ...)",
                EXIT_BAD_INPUT,
            )
        bar = tqdm(
            desc=f"demonstration {task.name}",
            unit="s sim",
            disable=args.no_progress,
            bar_format="{desc}: {n:.1f} {unit} [{elapsed}]",
        )

        def tick(t: float) -> None:
            bar.n = t
            bar.refresh()

        summary = record_demonstration(task, out, seed=args.seed, on_progress=tick, via=args.via)
        bar.close()
    except _errors() as exc:
        raise CliError(str(exc), EXIT_BAD_INPUT) from None
    print(
        f"{summary.path}: {summary.duration:.2f} s, {summary.messages} poses, "
        f"{summary.corrections} corrections, "
        f"{summary.size_bytes / 1024:.0f} KiB; {summary.detail} (via {summary.via}, digest "
        f"{summary.digest[:12]})"
    )
    return 0


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("irlc", help="iterative reference learning for Cartesian impedance (Paper III)")
    sub = p.add_subparsers(dest="irlc_cmd", required=True)
    sp = sub.add_parser("run", help="learn a reference from a demonstration bag, one bag per iteration")
    sp.add_argument("--demo", required=True, help="demonstration bag (folder or .mcap)")
    sp.add_argument("--task", required=True, help="task name (config/tasks/<name>.yaml) or path")
    sp.add_argument("--method", choices=("irlc", "ilc"), default="irlc")
    sp.add_argument("--iterations", type=int, default=10, help="at most N executions, iteration 0 included")
    sp.add_argument(
        "--seed", type=int, default=0, help="plant seed of iteration 0 (iteration i uses seed + i)"
    )
    sp.add_argument("--out", required=True, help="output folder (must not exist or be empty)")
    sp.add_argument(
        "--sensing",
        choices=profile_names(),
        default=None,
        help="sensing profile of the plant (default: the task's plant 'sensing', else ideal)",
    )
    sp.add_argument(
        "--dof",
        type=int,
        choices=(6, 7),
        default=None,
        help="6: joint 7 held at pi/2 (paper); 7: all joints with null-space posture",
    )
    sp.add_argument(
        "--continue",
        dest="continue_after",
        action="store_true",
        help="keep iterating after the first completed iteration",
    )
    sp.add_argument(
        "--initial-reference",
        default=None,
        help="an iteration bag whose reference starts this run (else the task's initial_reference)",
    )
    sp.add_argument(
        "--duration", type=float, default=None, help="use only the first S seconds of the demonstration"
    )
    sp.add_argument("--record-every", type=int, default=4, help="ms between recorded poses in iteration bags")
    sp.add_argument(
        "--via",
        choices=VIA,
        default="direct",
        help="the impedance controller on the direct closed loop (direct, default) or the real "
        "nodes composed over DDS (nodes); same seed, same digest",
    )
    sp.add_argument("--no-progress", action="store_true", help="no progress bar")
    sp.set_defaults(func=cmd_run)
    sp = sub.add_parser("record-demo", help="record a simulated kinesthetic demonstration")
    sp.add_argument("--task", required=True)
    sp.add_argument("-o", "--output", required=True, help="bag folder (must not exist or be empty)")
    sp.add_argument("--seed", type=int, default=0)
    sp.add_argument("--via", choices=VIA, default="direct", help="direct closed loop or the real nodes")
    sp.add_argument("--no-progress", action="store_true")
    sp.set_defaults(func=cmd_record_demo)

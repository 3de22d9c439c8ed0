"""``pandahrc bench irlc-ilc``: IRLC (Eq. 13) against the linear ILC (Eqs. 35-38), over seeds.

Paper III Sec. 4.2 compares the two on one real peg-in-hole run: IRLC completed at iteration 2,
the ILC at 14, with a mean input-force variation |dF| of 4.4 N against 21.2 N at the completing
iterations (Fig. 7). One run per method cannot show how much of such a difference is the
method and how much the run, so this benchmark runs both methods from the same demonstration on
the same plant seeds and reports the spread. For each seed and each method (the ILC once per
``--h-cutoff``; Paper III does not give H's cut-off, the task file's is the default) it runs
``--iterations`` executions *without stopping at the first completion* and records, per
iteration, completion, the impact/reflex verdict, the lateral peg offset at hole entry, the
tracking error, V^i (Eq. 21) and |dF| (mean over t, against iteration 0).

Per configuration it reports the first completing iteration on every seed, the share of the
iterations after the first completion that complete too ("kept"), the reflex count, whether V^i
fell strictly up to the first completion, and |dF| at the first completion. Side by side against
IRLC, per ILC configuration: on how many seeds the ILC first completes later than IRLC, and the
ratio ILC / IRLC of |dF| at the completing iterations (the paper's 21.2 / 4.4 = 4.8; the
project's target >= 3). The paper's figures are in the JSON next to the measured ones.

Every run is independent; ``--jobs`` runs them in that many processes. Each execution runs
``cartesian_impedance_controller`` on the direct closed loop (``--via direct``, default) or the
real nodes (``--via nodes``, one chain at a time); the JSON says which.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pandahrc.bench.machine import machine_info
from pandahrc.cli.argument_types import output_file, positive_float, positive_int
from pandahrc.plant.sensing.profile import profile_names

if TYPE_CHECKING:
    from pandahrc.experiments.learning.tasks import Task

PAPER = {
    "irlc_first_completion": 2,
    "ilc_first_completion": 14,
    "irlc_dF_mean_at_completion": 4.4,  # N
    "ilc_dF_mean_at_completion": 21.2,  # N
    "dF_ratio_target": 3.0,  # the project's: IRLC's |dF| at most a third of the ILC's
}


def config_label(method: str, h_cutoff: float | None) -> str:
    return "irlc" if method == "irlc" else f"ilc f_H={h_cutoff:g} Hz"


def run_campaign(
    task_name: str,
    demo: str,
    method: str,
    seed: int,
    iterations: int,
    h_cutoff: float | None = None,
    duration: float | None = None,
    sensing: str | None = None,
    via: str = "direct",
) -> dict[str, Any]:
    """``iterations`` executions of one method from ``demo`` on plants seeded ``seed + i``,
    ``via`` the nodes or the direct closed loop.

    Returns the per-iteration figures (lists over iterations) of this benchmark.
    """
    from pandahrc.experiments.learning.campaign import LearningCampaign
    from pandahrc.experiments.learning.tasks import load_task
    from pandahrc.learning.demonstration_bag import load_demonstration

    task = load_task(task_name).with_sensing(sensing)
    if h_cutoff is not None:
        task = task.with_overrides({"ilc": {"h_cutoff_hz": float(h_cutoff)}})
    trajectory = load_demonstration(demo)
    if duration is not None:
        trajectory = trajectory.first(duration)
    t0 = time.perf_counter()
    camp = LearningCampaign(task, trajectory, method, seed=seed, via=via)
    reports = camp.run(iterations, stop_when_completed=False)
    return {
        "method": method,
        "h_cutoff_hz": task.ilc_options["h_cutoff_hz"] if method == "ilc" else None,
        "seed": seed,
        "completed": [r.completed for r in reports],
        "reflex": ["reflex" in r.detail for r in reports],
        "hit": [r.hit for r in reports],
        "entry_lateral": [r.entry_lateral for r in reports],
        "tracking_error": [r.tracking_error for r in reports],
        "V": [r.V for r in reports],
        "dF_mean": [r.dF_mean for r in reports],
        "dF_max": [r.dF_max for r in reports],
        "digest": [r.digest for r in reports],
        "ilc_model": camp.ilc_criterion.get("translation") if camp.ilc_criterion else None,
        "wall_time": time.perf_counter() - t0,
    }


def _job(kwargs: dict[str, Any]) -> dict[str, Any]:
    return run_campaign(**kwargs)


def first_completion(completed: Sequence[bool]) -> int | None:
    """Index of the first completed iteration, None if none completed."""
    return next((i for i, c in enumerate(completed) if c), None)


def run_figures(run: dict[str, Any]) -> dict[str, Any]:
    """One run's headline figures (see the module docstring)."""
    completed = run["completed"]
    first = first_completion(completed)
    end = first if first is not None else len(completed) - 1
    V = run["V"]
    later = completed[first + 1 :] if first is not None else []
    return {
        "first_completion": first,
        "later_iterations": len(later),
        "later_completed": int(sum(later)),
        "reflexes": int(sum(run["reflex"])),
        "V_decreasing_until_completion": bool(all(V[i] < V[i - 1] for i in range(1, end + 1))),
        "dF_mean_at_completion": None if first is None else float(run["dF_mean"][first]),
    }


def summarize(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Per configuration and, for each ILC configuration, side by side with IRLC on the same seeds."""
    configs: dict[str, list[dict[str, Any]]] = {}
    for run in runs:
        configs.setdefault(config_label(run["method"], run["h_cutoff_hz"]), []).append(run)
    per_config: dict[str, Any] = {}
    figures: dict[str, dict[int, dict[str, Any]]] = {}
    for label, group in configs.items():
        figs = {run["seed"]: run_figures(run) for run in sorted(group, key=lambda r: r["seed"])}
        figures[label] = figs
        firsts = [f["first_completion"] for f in figs.values()]
        later = sum(f["later_iterations"] for f in figs.values())
        dfs = [f["dF_mean_at_completion"] for f in figs.values() if f["dF_mean_at_completion"] is not None]
        per_config[label] = {
            "seeds": list(figs),
            "first_completion": firsts,
            "first_completion_median": (
                float(np.median([f for f in firsts if f is not None]))
                if any(f is not None for f in firsts)
                else None
            ),
            "never_completed": sum(f is None for f in firsts),
            "kept_after_first_completion": (
                None if later == 0 else sum(f["later_completed"] for f in figs.values()) / later
            ),
            "reflexes": sum(f["reflexes"] for f in figs.values()),
            "V_decreasing_until_completion": [f["V_decreasing_until_completion"] for f in figs.values()],
            "dF_mean_at_completion": [f["dF_mean_at_completion"] for f in figs.values()],
            "dF_mean_at_completion_mean": float(np.mean(dfs)) if dfs else None,
        }
    comparisons: dict[str, Any] = {}
    base = figures.get("irlc")
    for label, figs in figures.items():
        if label == "irlc" or base is None:
            continue
        seeds = [s for s in figs if s in base]
        later, ratios = [], []
        for s in seeds:
            a, b = base[s], figs[s]
            if a["first_completion"] is not None and b["first_completion"] is not None:
                later.append(b["first_completion"] > a["first_completion"])
                if a["dF_mean_at_completion"] and a["dF_mean_at_completion"] > 0:
                    ratios.append(b["dF_mean_at_completion"] / a["dF_mean_at_completion"])
            elif a["first_completion"] is not None:
                later.append(True)  # the ILC never completed
        comparisons[label] = {
            "seeds": seeds,
            "ilc_later_than_irlc": int(sum(later)),
            "seeds_compared": len(later),
            "dF_ratio_ilc_to_irlc": ratios,
            "dF_ratio_mean": float(np.mean(ratios)) if ratios else None,
            "dF_ratio_at_least_target": int(sum(r >= PAPER["dF_ratio_target"] for r in ratios)),
        }
    return {"configs": per_config, "comparisons": comparisons}


def default_demo(task: Task) -> Path:
    """``bags/demo_<task>`` next to the configuration folder (the shipped demonstrations)."""
    from pandahrc.scenarios.loader import config_dir

    return config_dir().parent / "bags" / f"demo_{task.demonstration_task}"


def campaign(
    task_name: str,
    demo: str,
    seeds: list[int],
    iterations: int,
    h_cutoffs: list[float | None],
    duration: float | None = None,
    jobs: int = 1,
    progress: bool = True,
    sensing: str | None = None,
    via: str = "direct",
) -> list[dict[str, Any]]:
    """Every (method, seed) run; IRLC once per seed, the ILC once per seed and cut-off."""
    work = [
        {
            "task_name": task_name,
            "demo": demo,
            "method": m,
            "seed": s,
            "iterations": iterations,
            "h_cutoff": f,
            "duration": duration,
            "sensing": sensing,
            "via": via,
        }
        for s in seeds
        for m, f in [("irlc", None), *(("ilc", f) for f in h_cutoffs)]
    ]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(work) * iterations, desc="IRLC / ILC campaigns", unit="iteration", leave=False)
    runs: list[dict[str, Any]] = []
    if jobs <= 1:
        for kwargs in work:
            runs.append(_job(kwargs))
            if bar is not None:
                bar.update(iterations)
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = [pool.submit(_job, kwargs) for kwargs in work]
            for fut in as_completed(futures):
                runs.append(fut.result())
                if bar is not None:
                    bar.update(iterations)
    if bar is not None:
        bar.close()
    return sorted(runs, key=lambda r: (r["method"] != "irlc", r["h_cutoff_hz"] or 0.0, r["seed"]))


def figure(runs: list[dict[str, Any]], clearance: float | None, path: Path) -> Path:
    """Per iteration and run: tracking error, |dF|, entry offset, V (log scales: a diverging run
    spans decades); filled dots completed, crosses not."""
    from pandahrc.report.plotting import new_figure, save

    fig = new_figure(12.0, 7.5)
    axes = fig.subplots(2, 2)
    labels = list(dict.fromkeys(config_label(r["method"], r["h_cutoff_hz"]) for r in runs))
    palette = ["tab:blue", "tab:red", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink"]
    colors = {label: palette[i % len(palette)] for i, label in enumerate(labels)}
    panels = (
        (axes[0, 0], "tracking_error", 1e3, "tracking error RMS [mm]"),
        (axes[0, 1], "dF_mean", 1.0, "mean |dF| against iteration 0 [N]"),
        (axes[1, 0], "entry_lateral", 1e3, "peg offset at hole entry [mm]"),
        (axes[1, 1], "V", 1.0, "V^i (Eq. 21) [J]"),
    )
    for ax, key, scale, ylabel in panels:
        seen: set[str] = set()
        for run in runs:
            label = config_label(run["method"], run["h_cutoff_hz"])
            it = np.arange(len(run[key]))
            y = np.array([np.nan if v is None or v <= 0 else v * scale for v in run[key]])
            legend = None if label in seen else label
            ax.plot(it, y, "-", color=colors[label], lw=0.8, alpha=0.6, label=legend)
            seen.add(label)
            done = np.array(run["completed"])
            ax.plot(it[done], y[done], "o", color=colors[label], ms=4)
            ax.plot(it[~done], y[~done], "x", color=colors[label], ms=5)
        ax.set_xlabel("iteration")
        ax.set_ylabel(ylabel)
        ax.set_yscale("log")
    if clearance is not None:
        axes[1, 0].axhline(clearance * 1e3, color="grey", ls="--", lw=0.8, label="clearance")
    axes[0, 0].legend(fontsize=8)
    axes[1, 0].legend(fontsize=8)
    fig.suptitle("o completed, x not (box hit or reflex); one line per seed")
    return save(fig, path)


def handler(args: argparse.Namespace) -> int:
    from pandahrc.cli.errors import CliError
    from pandahrc.experiments.learning.tasks import TaskError, load_task
    from pandahrc.learning.demonstration_bag import BagError, DemonstrationError

    try:
        task = load_task(args.task).with_sensing(args.sensing)
        demo = Path(args.demo) if args.demo else default_demo(task)
        if task.initial_reference_task:
            raise CliError(
                f"task {task.name!r} starts from the reference learned on {task.initial_reference_task!r}; "
                "this benchmark compares the methods from the demonstration (use pandahrc irlc run)",
                2,
            )
        if args.via == "nodes" and args.jobs > 1:
            raise CliError(
                "--via nodes runs one node chain at a time (their topics share the DDS domain): use --jobs 1",
                2,
            )
        if len(set(args.h_cutoff)) != len(args.h_cutoff):
            raise CliError(f"--h-cutoff has repeated values: {args.h_cutoff}", 2)
        from pandahrc.learning.demonstration_bag import load_demonstration

        load_demonstration(demo)  # refuse an unusable bag before any run
        cutoffs: list[float | None] = list(args.h_cutoff) or [None]
        for f in cutoffs:
            if f is not None:
                task.with_overrides({"ilc": {"h_cutoff_hz": f}})  # refuses a cut-off out of range
        info = machine_info()
        t0 = time.perf_counter()
        runs = campaign(
            task.name,
            str(demo),
            args.seeds,
            args.iterations,
            cutoffs,
            args.duration,
            args.jobs,
            progress=not args.no_progress,
            sensing=task.sensing,
            via=args.via,
        )
    except (BagError, DemonstrationError, TaskError) as exc:
        raise CliError(str(exc), 2) from None
    result = summarize(runs)
    hole = task.hole
    clearance = hole.half_width - hole.peg_radius if task.kind == "peg_in_hole" else None
    out = {
        "benchmark": "irlc-ilc",
        "task": task.name,
        "sensing": task.sensing,
        "via": args.via,
        "demonstration": str(demo),
        "machine": info,
        "seeds": args.seeds,
        "iterations": args.iterations,
        "duration": args.duration,
        "jobs": args.jobs,
        "task_h_cutoff_hz": task.ilc_options["h_cutoff_hz"],
        "paper": PAPER,
        "wall_time": time.perf_counter() - t0,
        **result,
        "runs": runs,
    }
    print(
        f"IRLC vs linear ILC, {task.name}, seeds {args.seeds}, {args.iterations} iterations each "
        f"(paper: first completion 2 vs 14, |dF| 4.4 vs 21.2 N)"
    )
    for label, c in result["configs"].items():
        kept = c["kept_after_first_completion"]
        df = c["dF_mean_at_completion_mean"]
        print(
            f"  {label:>18s}: first completion {c['first_completion']}, kept after it "
            f"{'-' if kept is None else f'{100 * kept:.0f} %'}, reflexes {c['reflexes']}, "
            f"|dF| at completion {'-' if df is None else f'{df:.2f} N'}, "
            f"V falling to completion {sum(c['V_decreasing_until_completion'])}/{len(c['seeds'])}"
        )
    for label, c in result["comparisons"].items():
        ratio = c["dF_ratio_mean"]
        later = f"{c['ilc_later_than_irlc']}/{c['seeds_compared']}"
        met = f"{c['dF_ratio_at_least_target']}/{len(c['dF_ratio_ilc_to_irlc'])}"
        print(
            f"  {label} vs irlc: ILC completes later on {later} seeds; "
            f"|dF| ratio ILC/IRLC {'-' if ratio is None else f'{ratio:.2f}'} "
            f"(>= {PAPER['dF_ratio_target']:g} on {met})"
        )
    print(f"  wall time {out['wall_time']:.0f} s with {args.jobs} process(es)")
    if args.figure:
        print(f"  figure: {figure(runs, clearance, Path(args.figure))}")
    if args.json:
        from pandahrc.scenarios.runner import write_summary

        write_summary(out, args.json)
        print(f"  JSON: {args.json}")
    return 0


def register(bench_subparsers: Any) -> None:
    p = bench_subparsers.add_parser(
        "irlc-ilc", help="Paper III: IRLC vs the linear ILC over seeds (first completion, |dF| ratio)"
    )
    p.add_argument("--task", default="peg_in_hole", help="task name or file (default peg_in_hole)")
    p.add_argument("--demo", help="demonstration bag (default bags/demo_<task>)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    p.add_argument(
        "--iterations", type=positive_int, default=8, help="executions per run, iteration 0 included"
    )
    p.add_argument(
        "--h-cutoff",
        type=positive_float,
        nargs="+",
        default=[],
        metavar="HZ",
        help="ILC cut-offs of H to run (default: the task file's)",
    )
    p.add_argument(
        "--duration", type=positive_float, help="use only the first S seconds of the demonstration"
    )
    p.add_argument("--jobs", type=positive_int, default=2, help="processes running campaigns (default 2)")
    p.add_argument(
        "--via",
        choices=("direct", "nodes"),
        default="direct",
        help="the impedance controller on the direct closed loop (direct, default) or the real "
        "nodes composed over DDS (nodes, with --jobs 1); same seed, same digest",
    )
    p.add_argument(
        "--sensing",
        choices=profile_names(),
        default=None,
        help="sensing profile of the plant (default: the task's plant 'sensing', else ideal)",
    )
    p.add_argument("--json", type=output_file, metavar="FILE")
    p.add_argument("--figure", type=output_file, metavar="PNG")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=handler)

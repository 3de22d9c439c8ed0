"""``pandahrc bench mpvi-predictor``: when does the linear force predictor beat the constant one?

Paper VI Fig. 9 reports the linear model (Eqs. 45, 76-77) slightly better than the constant one
for an operator moving the robot away from its nominal trajectory. In simulation the answer
depends on how fast the hand moves. This benchmark runs the ``mpvi_force_prediction`` scenario
(operator_1, hand at the TCP, 0.2 m below the moving Sec. 6.2 reference, held to the end) with the
hand's minimum-jerk move duration overridden to each of ``--durations``, for each of ``--seeds``.
Every run is the scenario on the direct closed loop (``--via direct``: the same digest and
metrics as through the nodes, tested). It reports, per duration, the Eq. 78 MAE along z (mean
over the leads j = 1..h_p) of the zero, constant, linear and jerk models, the ratio linear /
constant per seed, the leads where linear is better on every seed, and the force's 10-90 % rise
time.

``crossover_duration`` is where the seed-mean ratio crosses 1, found by linear interpolation
between the swept durations (``None`` if it does not cross). operator_1 as shipped draws its
moves from 0.5-0.9 s (``mpvi_force_prediction_pull``, ``mpvi_assembly_camera``). Optionally
writes a PNG: the ratio against the move duration, and the per-lead MAE at the shortest and
longest duration.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from pandahrc.bench.machine import machine_info
from pandahrc.cli.argument_types import output_file, positive_float

MODELS = ("zero", "constant", "linear", "jerk")
SCENARIO = "mpvi_force_prediction"
#: Paper VI's form of the scenario (the EE point, the ball seen and not touched): the predictor is
#: compared on the paper's motion, not on the path a protected hand takes around the ball
PAPERS_FORM = ["protect.robot=tcp", "scene.objects.0.collide=false"]


def run_one(duration: float, seed: int) -> dict[str, Any]:
    """One scenario run with the hand's move lasting ``duration`` [s]; the metrics this bench uses."""
    from pandahrc.scenarios.runner import run_scenario

    override = f"operator.overrides={{move_duration: [{duration}, {duration}]}}"
    overrides = [*PAPERS_FORM, override]
    m = run_scenario(SCENARIO, seed=seed, overrides=overrides, progress=False, via="direct")["metrics"]
    return {
        "mae": {k: float(m[f"force_mae_{k}"]) for k in MODELS},
        "mae_per_lead": {k: [float(v) for v in m["force_mae_per_step"][k]] for k in MODELS},
        "ratio_linear_to_constant": float(m["force_mae_linear"] / m["force_mae_constant"]),
        "rise_time": m["pull_force_rise_time"],
        "peak_force": float(m["peak_pull_force"]),
        "min_h": m["min_h"],
    }


def crossover(durations: list[float], ratios: list[float]) -> float | None:
    """First duration [s] where ``ratios`` falls through 1, linearly interpolated; None if never."""
    for i in range(len(ratios) - 1):
        (d0, r0), (d1, r1) = (durations[i], ratios[i]), (durations[i + 1], ratios[i + 1])
        if r0 >= 1.0 > r1:
            return float(d0 + (r0 - 1.0) * (d1 - d0) / (r0 - r1))
    return float(durations[0]) if ratios and ratios[0] < 1.0 else None


def _mean_or_none(values: list[float | None]) -> float | None:
    known = [v for v in values if v is not None]
    return float(np.mean(known)) if known else None


def sweep(durations: list[float], seeds: list[int], progress: bool = True) -> dict[str, Any]:
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(durations) * len(seeds), desc="force-prediction runs", unit="run", leave=False)
    rows: list[dict[str, Any]] = []
    for duration in durations:
        runs = {}
        for seed in seeds:
            runs[str(seed)] = run_one(duration, seed)
            if bar is not None:
                bar.update(1)
        ratios = [r["ratio_linear_to_constant"] for r in runs.values()]
        n_leads = len(next(iter(runs.values()))["mae_per_lead"]["linear"])
        wins = [
            j + 1
            for j in range(n_leads)
            if all(r["mae_per_lead"]["linear"][j] < r["mae_per_lead"]["constant"][j] for r in runs.values())
        ]
        rows.append(
            {
                "move_duration": duration,
                "mae_mean": {k: float(np.mean([r["mae"][k] for r in runs.values()])) for k in MODELS},
                "ratio_linear_to_constant_mean": float(np.mean(ratios)),
                "ratio_linear_to_constant_max": float(np.max(ratios)),
                "linear_better_on_every_seed": bool(max(ratios) < 1.0),
                "linear_better_leads_every_seed": wins,
                "rise_time_mean": _mean_or_none([r["rise_time"] for r in runs.values()]),
                "runs": runs,
            }
        )
    if bar is not None:
        bar.close()
    from pandahrc.mpvi.parameters import MpviParameters

    return {
        "step": MpviParameters().step,  # T_s [s]: the scenario keeps the MPVI default
        "rows": rows,
        "crossover_duration": crossover(durations, [r["ratio_linear_to_constant_mean"] for r in rows]),
    }


def figure(result: dict[str, Any], path: Path) -> Path:
    from pandahrc.report.plotting import new_figure, save

    rows = result["rows"]
    fig = new_figure(11.0, 4.2)
    ax, ax2 = fig.subplots(1, 2)
    d = [r["move_duration"] for r in rows]
    for seed in rows[0]["runs"]:
        ax.plot(d, [r["runs"][seed]["ratio_linear_to_constant"] for r in rows], "o", ms=3, alpha=0.5)
    ax.plot(d, [r["ratio_linear_to_constant_mean"] for r in rows], "k-", label="mean over seeds")
    ax.axhline(1.0, color="grey", lw=0.8, ls="--")
    ax.set_xlabel("hand move duration [s]")
    ax.set_ylabel("MAE linear / MAE constant (Eq. 78, mean over leads)")
    ax.set_title("below 1: the linear predictor wins")
    ax.legend()
    n_leads = len(next(iter(rows[0]["runs"].values()))["mae_per_lead"]["linear"])
    lead = result["step"] * np.arange(1, n_leads + 1)
    for row, style in ((rows[0], "--"), (rows[-1], "-")):
        run = next(iter(row["runs"].values()))
        for model, color in (("constant", "tab:blue"), ("linear", "tab:red"), ("zero", "tab:grey")):
            label = f"{model}, {row['move_duration']:g} s"
            ax2.plot(lead, run["mae_per_lead"][model], style, color=color, label=label)
    ax2.set_xlabel("lead time j T_s [s]")
    ax2.set_ylabel("force MAE along z [N]")
    ax2.set_title("per lead, first seed")
    ax2.legend(fontsize=7)
    return save(fig, path)


def handler(args: argparse.Namespace) -> int:
    from pandahrc.cli.errors import CliError

    if len(set(args.durations)) != len(args.durations):
        raise CliError(f"--durations has repeated values: {args.durations}")
    info = machine_info()
    t0 = time.perf_counter()
    result = sweep(sorted(args.durations), args.seeds, progress=not args.no_progress)
    out = {
        "benchmark": "mpvi-predictor",
        "scenario": SCENARIO,
        "via": "direct",
        "machine": info,
        "seeds": args.seeds,
        "wall_time": time.perf_counter() - t0,
        **result,
    }
    print(f"force prediction along z, {SCENARIO}, seeds {args.seeds} (MAE mean over the horizon, N)")
    header = " ".join(f"{m:>8s}" for m in MODELS)
    print(f"  {'move [s]':>8s} {'rise [s]':>8s} {header}  lin/const  leads lin better")
    for r in result["rows"]:
        print(
            f"  {r['move_duration']:8.2f} {r['rise_time_mean'] or float('nan'):8.2f} "
            + " ".join(f"{r['mae_mean'][m]:8.2f}" for m in MODELS)
            + f"  {r['ratio_linear_to_constant_mean']:9.2f}  {r['linear_better_leads_every_seed']}"
        )
    c = result["crossover_duration"]
    print(f"  crossover (ratio 1): {'none in the sweep' if c is None else f'{c:.2f} s'}")
    if args.figure:
        print(f"  figure: {figure(result, Path(args.figure))}")
    if args.json:
        from pandahrc.scenarios.runner import write_summary

        write_summary(out, args.json)  # strict JSON (no NaN), written atomically
        print(f"  JSON: {args.json}")
    return 0


def register(bench_subparsers: Any) -> None:
    p = bench_subparsers.add_parser(
        "mpvi-predictor", help="MPVI force prediction: linear vs constant against the hand's move duration"
    )
    p.add_argument(
        "--durations",
        type=positive_float,
        nargs="+",
        default=[0.5, 0.7, 0.9, 1.2, 1.5, 2.0, 2.5, 3.0, 4.0],
        help="hand move durations to sweep [s]",
    )
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--json", type=output_file, metavar="FILE")
    p.add_argument("--figure", type=output_file, metavar="PNG")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=handler)

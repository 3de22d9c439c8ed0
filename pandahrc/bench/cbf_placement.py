"""``pandahrc bench cbf-placement``: the egg scenario over a grid of egg placements, TCP vs hand geometry.

The fragile object of ``cbf_egg_guidance`` (Paper IV Sec. 4) is moved over a grid of offsets from
its shipped position (default 5 x 5 x 3: x, y in +-6 cm, z in +-2 cm), and the scenario (filter
on, no baseline) is run at each placement with the paper's TCP sphere (``protect.robot: tcp``) and
with the hand and finger capsules (``hand``). Per placement and geometry: the time any robot geom
touched the object, the minimum surface distance of the hand capsules to it, ``min h`` over the
protected rows, the tank minimum, fallbacks and the operator's largest force. A placement is
*infeasible* when the object already intersects the hand capsules at the start (no barrier can
start from ``h < 0``; the filter can only push back). Summary: per geometry the share of feasible
placements with zero contact and the placements that touched.
"""

from __future__ import annotations

import argparse
import copy
import itertools
import time
from pathlib import Path
from typing import Any

import numpy as np

from pandahrc.cli.argument_types import output_file, positive_float, positive_int
from pandahrc.scenarios.runner import write_summary

SCENARIO = "cbf_egg_guidance"
GEOMETRIES = ("tcp", "hand")


def grid(
    n_xy: int = 5, n_z: int = 3, span_xy: float = 0.06, span_z: float = 0.02, dz: list[float] | None = None
) -> list[tuple[float, ...]]:
    """Offsets ``(dx, dy, dz)`` [m]: ``n_xy`` values in ``[-span_xy, span_xy]`` on x and y, ``n_z`` on z
    (or the given ``dz`` values)."""
    xy = np.linspace(-span_xy, span_xy, n_xy) if n_xy > 1 else np.zeros(1)
    z = np.asarray(dz, dtype=float) if dz else (np.linspace(-span_z, span_z, n_z) if n_z > 1 else np.zeros(1))
    return [(float(a), float(b), float(c)) for a, b, c in itertools.product(xy, xy, z)]


def _object_index(spec: dict[str, Any], name: str) -> int:
    objects = list((spec.get("scene") or {}).get("objects") or [])
    for i, o in enumerate(objects):
        if str(o.get("name")) == name:
            return i
    raise ValueError(f"scenario {spec.get('name')!r} has no scene object {name!r}")


def placement_spec(
    base: dict[str, Any], offset: tuple[float, ...], geometry: str, duration: float | None
) -> dict[str, Any]:
    """The scenario spec with the first protected object moved by ``offset`` and ``geometry`` protected."""
    spec = copy.deepcopy(base)
    protect = dict(spec.get("protect") or {})
    name = str((protect.get("objects") or ["egg"])[0])
    protect["robot"] = geometry
    spec["protect"] = protect
    obj = spec["scene"]["objects"][_object_index(spec, name)]
    obj["pos"] = (np.asarray(obj["pos"], dtype=float) + np.asarray(offset, dtype=float)).tolist()
    spec["params"] = {**(spec.get("params") or {}), "compare_baseline": False, "filter_enabled": True}
    if duration is not None:
        spec["duration"] = float(duration)
    return spec


def start_distance(spec: dict[str, Any]) -> float:
    """Surface distance of the hand capsules to the protected object at the initial posture [m]."""
    from pandahrc.model.dynamics import RobotModel
    from pandahrc.safety.capsules import RobotCapsules
    from pandahrc.safety.obstacle_tracking import MovingObstacle
    from pandahrc.safety.protected import hand_geometry, protected_objects

    model = RobotModel()
    q0 = np.asarray(spec["plant"]["q0"], dtype=float)
    protect = dict(spec.get("protect") or {})
    (obj,) = protected_objects(spec.get("scene"), [str((protect.get("objects") or ["egg"])[0])])
    caps = RobotCapsules(model, geometry=hand_geometry(model.description.urdf).primitives)
    caps.update(q0, np.zeros(model.nv))
    return min(p.surface_distance for p in caps.closest_points(MovingObstacle(obj), np.zeros(model.nv)))


def run_placement(job: dict[str, Any]) -> dict[str, Any]:
    """One scenario run (``job``: ``spec``, ``seed``, ``offset``, ``geometry``); its figures."""
    from pandahrc.experiments.safety.egg import egg_trial
    from pandahrc.scenarios.context import ScenarioContext

    spec = job["spec"]
    t0 = time.perf_counter()
    ctx = ScenarioContext(SCENARIO, spec, seed=int(job["seed"]), progress=False)
    m = egg_trial(ctx, True, job.get("via", "direct"))
    return {
        "offset": list(job["offset"]),
        "geometry": job["geometry"],
        "start_hand_distance": job["start_hand_distance"],
        "feasible": job["start_hand_distance"] > 0.0,
        "contact_time": m["contact_time"],
        "min_hand_distance": m["min_hand_distance"],
        "min_h": m["min_h"],
        "min_h_hand": m["min_h_hand"],
        "h_nonnegative": m["h_nonnegative"],
        "passed": m["passed"],
        "min_tank_energy": m["min_tank_energy"],
        "fallback_count": m["fallback_count"],
        "max_operator_force": m["max_operator_force"],
        "robot_mode": m["robot_mode"],
        "solve_time_median": m["solve_time_median"],
        "wall_time": time.perf_counter() - t0,
    }


def summarize(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Per geometry: placements, feasible ones, the share of feasible ones with zero contact, and
    the offsets that touched or had ``h < 0``."""
    out: dict[str, Any] = {}
    for g in GEOMETRIES:
        rs = [r for r in runs if r["geometry"] == g]
        if not rs:
            continue
        feasible = [r for r in rs if r["feasible"]]
        clean = [r for r in feasible if r["contact_time"] == 0.0]
        out[g] = {
            "placements": len(rs),
            "feasible": len(feasible),
            "zero_contact": len(clean),
            "zero_contact_share": len(clean) / len(feasible) if feasible else None,
            "h_nonnegative": sum(bool(r["h_nonnegative"]) for r in feasible),
            "fallbacks": int(sum(r["fallback_count"] for r in rs)),
            "min_tank_energy": float(min(r["min_tank_energy"] for r in rs)),
            "touched": [r["offset"] for r in feasible if r["contact_time"] > 0.0],
            "infeasible": [r["offset"] for r in rs if not r["feasible"]],
            "solve_time_median_median": float(np.median([r["solve_time_median"] for r in rs])),
        }
    return out


def figure(runs: list[dict[str, Any]], path: Path) -> Path:
    """Top view (x, y offsets), one panel per geometry and z layer: filled = zero contact, cross =
    contact, grey square = infeasible (the object intersects the hand at the start)."""
    from pandahrc.report.plotting import new_figure, save

    zs = sorted({r["offset"][2] for r in runs})
    geoms = [g for g in GEOMETRIES if any(r["geometry"] == g for r in runs)]
    fig = new_figure(3.0 * len(zs) + 1.0, 3.0 * len(geoms) + 0.6)
    axes = np.atleast_2d(fig.subplots(len(geoms), len(zs), squeeze=False))
    for gi, g in enumerate(geoms):
        for zi, z in enumerate(zs):
            ax = axes[gi, zi]
            for r in runs:
                if r["geometry"] != g or r["offset"][2] != z:
                    continue
                x, y = 100 * r["offset"][0], 100 * r["offset"][1]
                if not r["feasible"]:
                    ax.plot(x, y, "s", color="0.6", ms=9)
                elif r["contact_time"] > 0.0:
                    ax.plot(x, y, "x", color="tab:red", ms=9, mew=2)
                else:
                    ax.plot(x, y, "o", color="tab:green", ms=8)
            ax.set_title(f"{g}, dz = {100 * z:+.0f} cm", fontsize=9)
            ax.set_xlabel("dx [cm]")
            ax.set_ylabel("dy [cm]")
            ax.set_aspect("equal")
            ax.margins(0.15)
    fig.suptitle("egg placements: o no contact, x contact, grey infeasible", fontsize=10)
    return save(fig, path)


def campaign(
    offsets: list[tuple[float, ...]],
    seed: int,
    duration: float | None,
    geometries: tuple[str, ...] = GEOMETRIES,
    jobs: int = 1,
    progress: bool = True,
    via: str = "direct",
) -> list[dict[str, Any]]:
    """Every (placement, geometry) run, in grid order, ``via`` the direct closed loop (default) or
    the nodes (one run at a time: parallel node chains would share the DDS domain)."""
    from pandahrc.scenarios.loader import load_scenario

    if via == "nodes" and jobs > 1:
        raise ValueError("--via nodes runs one placement at a time (--jobs 1)")

    base = load_scenario(SCENARIO)
    work = []
    for off in offsets:
        start = start_distance(placement_spec(base, off, "hand", duration))
        for g in geometries:
            spec = placement_spec(base, off, g, duration)
            job = {
                "spec": spec,
                "seed": seed,
                "offset": off,
                "geometry": g,
                "start_hand_distance": start,
                "via": via,
            }
            work.append(job)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(work), desc="egg placements", unit="run", leave=False)
    runs: list[dict[str, Any]] = []
    if jobs <= 1:
        for job in work:
            runs.append(run_placement(job))
            if bar is not None:
                bar.update(1)
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
            for r in pool.map(run_placement, work):
                runs.append(r)
                if bar is not None:
                    bar.update(1)
    if bar is not None:
        bar.close()
    return runs


def handler(args: argparse.Namespace) -> int:
    from pandahrc.bench.machine import machine_info

    info = machine_info()
    t0 = time.perf_counter()
    offsets = grid(args.n_xy, args.n_z, args.span_xy, args.span_z, args.dz)
    try:
        runs = campaign(
            offsets, args.seed, args.duration, jobs=args.jobs, progress=not args.no_progress, via=args.via
        )
    except ValueError as exc:
        print(f"error: {exc}")
        return 2
    summary = summarize(runs)
    out = {
        "benchmark": "cbf-placement",
        "scenario": SCENARIO,
        "via": args.via,
        "seed": args.seed,
        "duration": args.duration,
        "grid": {"n_xy": args.n_xy, "span_xy": args.span_xy, "dz": sorted({o[2] for o in offsets})},
        "machine": info,
        "wall_time": time.perf_counter() - t0,
        "summary": summary,
        "runs": runs,
    }
    print(f"egg placements ({len(offsets)}), seed {args.seed}: contact / min hand distance per geometry")
    for g, s in summary.items():
        share = "-" if s["zero_contact_share"] is None else f"{100 * s['zero_contact_share']:.0f} %"
        print(
            f"  {g:4s}: {s['zero_contact']}/{s['feasible']} feasible placements without contact ({share}), "
            f"h >= 0 on {s['h_nonnegative']}, infeasible {len(s['infeasible'])}, fallbacks {s['fallbacks']}, "
            f"min tank {s['min_tank_energy']:.2f} J"
        )
    print(f"  wall time {out['wall_time']:.0f} s")
    if args.figure:
        print(f"  figure: {figure(runs, Path(args.figure))}")
    if args.json:
        write_summary(out, args.json)
        print(f"  JSON: {args.json}")
    return 0


def register(bench_subparsers: Any) -> None:
    p = bench_subparsers.add_parser(
        "cbf-placement", help="Paper IV egg over a grid of placements: contact with TCP vs hand geometry"
    )
    p.add_argument("--n-xy", type=positive_int, default=5, help="placements per horizontal axis")
    p.add_argument("--n-z", type=positive_int, default=3, help="placements on the vertical axis")
    p.add_argument("--span-xy", type=positive_float, default=0.06, help="largest x / y offset [m]")
    p.add_argument("--span-z", type=positive_float, default=0.02, help="largest z offset [m]")
    p.add_argument("--dz", type=float, nargs="+", help="explicit z offsets [m] (instead of --n-z, --span-z)")
    p.add_argument("--duration", type=positive_float, help="simulated s per run (default: the scenario's)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--jobs", type=positive_int, default=1, help="worker processes")
    p.add_argument(
        "--via",
        choices=("direct", "nodes"),
        default="direct",
        help="the direct closed loop (default; equal to the nodes, tested) or the real nodes",
    )
    p.add_argument("--figure", type=output_file, default=None, help="write the top-view figure here (PNG)")
    p.add_argument("--json", type=output_file, default=None, help="write the figures to this JSON file")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=handler)

"""``pandahrc bench cbf-step``: per-step cost of both SCBF filters, before / after, in one run.

"Before" is :mod:`pandahrc.safety.reference` (the plain oracle implementation), "after" the filters of
:mod:`pandahrc.safety.cartesian_filter` and :mod:`pandahrc.safety.nullspace_filter`. For each of
``cbf_egg_guidance`` (Cartesian, Paper IV) and ``cbf_head_nullspace`` (null space, Paper V):

1. **in the loop**: the scenario (filter on, no baseline) once with each implementation; the
   figures are the scenario's own ``solve_time`` metrics (QP solve + assembly per step, wall
   clock) over all steps and over the steps where the constraint was active. Both protect the
   paper's TCP point; the Cartesian filter is also run with the hand and finger capsules
   protected (``hand``: one row per capsule, their cost against the TCP row in ``hand_ratio``);
2. **replay**: the inputs the "after" filter saw in its run are fed, step by step, to a fresh
   instance of each implementation, alternating which goes first; per step its ``solve_time`` and
   the wall time of the whole ``compute`` call (incl. the compliance/tank bookkeeping after the QP).
   Both see the same inputs, so the ratios are robust to the machine's load; the replay also
   reports the largest output differences (the optimised filter must agree within the QP tolerance)
   and whether both were active on the same steps;
3. **solvers** (``<filter>.solvers``; ``nullspace.closed_form`` the same for the null-space QP's
   exact two-variable solution against proxsuite): the same two measures for each QP solver of
   :data:`pandahrc.safety.qp_solver.QP_SOLVERS`, side by side: ``in_loop.proxsuite`` is the
   "after" run above, ``in_loop.daqp`` the scenario once more with ``params.solver: daqp``; the
   replay feeds the "after" run's inputs to a proxsuite and a daqp filter, alternating which goes
   first. ``ratio`` is daqp / proxsuite (median and p99).

Timings are wall clock on a shared machine: the load average is reported with them.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from pandahrc.cli.argument_types import output_file, positive_float
from pandahrc.scenarios.runner import write_summary


def _stats(values: list[float]) -> dict[str, float | None]:
    arr = np.asarray(values, dtype=float)
    if not arr.size:
        return {"median": None, "p99": None, "n": 0}
    return {"median": float(np.median(arr)), "p99": float(np.percentile(arr, 99)), "n": int(arr.size)}


def _ratio(after: dict[str, Any], before: dict[str, Any]) -> dict[str, float | None]:
    return {
        key: (after[key] / before[key] if after.get(key) and before.get(key) else None)
        for key in ("median", "p99")
    }


def _in_loop(metrics: dict[str, Any]) -> dict[str, Any]:
    return {
        "all": {"median": metrics["solve_time_median"], "p99": metrics["solve_time_p99"]},
        "active": {"median": metrics["active_solve_time_median"], "p99": metrics["active_solve_time_p99"]},
        "min_h": metrics["min_h"],
        "min_tank_energy": metrics["min_tank_energy"],
        "fallback_count": metrics["fallback_count"],
        "load_average_1min": os.getloadavg()[0],
    }


def _replay(
    inputs: list[Any],
    make_after: Callable[[], Any],
    make_before: Callable[[], Any],
    fields: tuple[str, ...],
    names: tuple[str, str] = ("after", "before"),
) -> dict[str, Any]:
    """Both filters on the same inputs, alternating which goes first; ``ratio`` is
    ``names[0] / names[1]``."""
    first, second = names
    after, before = make_after(), make_before()
    window: dict[str, list[float]] = {first: [], second: []}
    window_active: dict[str, list[float]] = {first: [], second: []}
    whole: dict[str, list[float]] = {first: [], second: []}
    diff = dict.fromkeys(fields, 0.0)
    mismatched = 0
    for i, x in enumerate(inputs):
        order = ((first, after), (second, before)) if i % 2 == 0 else ((second, before), (first, after))
        out = {}
        for name, flt in order:
            t0 = time.perf_counter()
            out[name] = flt.compute(x)
            whole[name].append(time.perf_counter() - t0)
        a, b = out[first], out[second]
        for name in names:
            window[name].append(out[name].solve_time)
        if b.active:
            window_active[first].append(a.solve_time)
            window_active[second].append(b.solve_time)
        mismatched += int(a.active != b.active or a.fallback != b.fallback)
        for f in fields:
            va, vb = np.asarray(getattr(a, f), dtype=float), np.asarray(getattr(b, f), dtype=float)
            d = float(np.max(np.abs(va - vb))) if va.shape == vb.shape and va.size else 0.0
            if va.shape != vb.shape:
                d = float("inf")
            diff[f] = max(diff[f], d)
    res: dict[str, Any] = {"steps": len(inputs), "active_steps": len(window_active[second])}
    for label, data in (("all", window), ("active", window_active), ("whole_compute", whole)):
        st = {name: _stats(v) for name, v in data.items()}
        res[label] = {**st, "ratio": _ratio(st[first], st[second])}
    res["max_abs_difference"] = diff
    res["steps_with_different_active_or_fallback"] = mismatched
    res["load_average_1min"] = os.getloadavg()[0]
    return res


def _solvers(
    in_loop: dict[str, dict[str, Any]], replay: dict[str, Any], other: str = "daqp"
) -> dict[str, Any]:
    """The per-solver block: in-loop figures per solver and the replay, ratios ``other`` / proxsuite."""
    prox, alt = in_loop["proxsuite"], in_loop[other]
    return {
        "in_loop": {**in_loop, "ratio": {k: _ratio(alt[k], prox[k]) for k in ("all", "active")}},
        "replay": replay,
    }


def run(egg_duration: float, head_duration: float, seed: int, progress: bool) -> dict[str, Any]:
    from pandahrc.experiments.safety import head
    from pandahrc.experiments.safety.egg import bench_tap, egg_trial, papers_parameters
    from pandahrc.experiments.safety.settings import barrier_parameters, tank_parameters
    from pandahrc.model.dynamics import RobotModel
    from pandahrc.safety.capsules import RobotCapsules
    from pandahrc.safety.cartesian_filter import CartesianSafetyFilter
    from pandahrc.safety.nullspace_filter import NullspaceSafetyFilter
    from pandahrc.safety.parameters import CartesianFilterParameters, NullspaceFilterParameters
    from pandahrc.safety.protected import protected_geometry
    from pandahrc.safety.reference import ReferenceCartesianFilter, ReferenceNullspaceFilter
    from pandahrc.scenarios.context import ScenarioContext
    from pandahrc.scenarios.loader import load_scenario

    out: dict[str, Any] = {}
    # Paper IV, egg
    spec = load_scenario("cbf_egg_guidance")
    spec["duration"] = float(egg_duration)
    spec["protect"] = {**(spec.get("protect") or {}), "robot": "tcp"}  # the reference knows the TCP only
    p = dict(spec["params"])
    K = np.asarray(p.get("stiffness", [250.0] * 3 + [10.0] * 3), dtype=float)
    D = np.asarray(p["damping"], dtype=float) if p.get("damping") else None
    cparams = CartesianFilterParameters(
        barrier=barrier_parameters(p),
        tank=tank_parameters(p),
        dof=int(p.get("dof", 6)),
        stiffness=K,
        damping=D,
        protected=protected_geometry(spec["protect"]),
    )
    ctx = ScenarioContext("cbf_egg_guidance", spec, seed=seed, progress=progress)
    trace: list[Any] = []
    # both runs keep a trace (its copying is part of the loop's cache traffic in both)
    before = _in_loop(egg_trial(ctx, True, "direct", bench_tap(trace=[], reference=True)))
    after = _in_loop(egg_trial(ctx, True, "direct", bench_tap(trace=trace)))
    # the same scenario with the hand and finger capsules protected: three rows per obstacle
    hand_spec = {**spec, "protect": {**spec["protect"], "robot": "hand"}}
    hand_ctx = ScenarioContext("cbf_egg_guidance", hand_spec, seed=seed, progress=progress)
    hand = _in_loop(egg_trial(hand_ctx, True, "direct", bench_tap(trace=[])))
    daqp_spec = {**spec, "params": {**p, "solver": "daqp"}}
    daqp_ctx = ScenarioContext("cbf_egg_guidance", daqp_spec, seed=seed, progress=progress)
    on_daqp = _in_loop(egg_trial(daqp_ctx, True, "direct", bench_tap(trace=[])))
    out["cartesian"] = {
        "scenario": "cbf_egg_guidance",
        "duration": egg_duration,
        "in_loop": {
            "before": before,
            "after": after,
            "ratio": {k: _ratio(after[k], before[k]) for k in ("all", "active")},
            "hand": hand,
            "hand_ratio": {k: _ratio(hand[k], after[k]) for k in ("all", "active")},
        },
        "replay": _replay(
            trace,
            lambda: CartesianSafetyFilter(cparams),
            lambda: ReferenceCartesianFilter(papers_parameters(cparams)),
            ("tau", "correction", "h", "stiffness", "damping", "tank_energy"),
        ),
        "solvers": _solvers(
            {"proxsuite": after, "daqp": on_daqp},
            _replay(
                trace,
                lambda: CartesianSafetyFilter(dataclasses.replace(cparams, solver="daqp")),
                lambda: CartesianSafetyFilter(cparams),
                ("tau", "correction", "h", "stiffness", "damping", "tank_energy"),
                ("daqp", "proxsuite"),
            ),
        ),
    }
    # Paper V, head
    spec = load_scenario("cbf_head_nullspace")
    spec["duration"] = float(head_duration)
    p = dict(spec["params"])
    k_n = float(p.get("nullspace_stiffness", 10.0))
    nparams = NullspaceFilterParameters(
        barrier=barrier_parameters(p),
        tank=tank_parameters(p),
        nullspace_stiffness=k_n,
        nullspace_damping=float(p.get("nullspace_damping", 2.0 * np.sqrt(k_n))),
        beta=float(p.get("beta", 1.0)),
        activation_distance=float(p.get("activation_distance", 0.6)),
    )
    ctx = ScenarioContext("cbf_head_nullspace", spec, seed=seed, progress=progress)
    trace = []
    before = _in_loop(head.head_trial(ctx, True, via="direct", tap=head.bench_tap(trace=[], reference=True)))
    after = _in_loop(head.head_trial(ctx, True, via="direct", tap=head.bench_tap(trace=trace)))

    def in_loop_on(solver: str) -> dict[str, Any]:
        solver_spec = {**spec, "params": {**p, "solver": solver}}
        solver_ctx = ScenarioContext("cbf_head_nullspace", solver_spec, seed=seed, progress=progress)
        return _in_loop(head.head_trial(solver_ctx, True, via="direct", tap=head.bench_tap(trace=[])))

    on_daqp, on_closed = in_loop_on("daqp"), in_loop_on("closed_form")
    model = RobotModel()
    fields = ("tau", "variation", "h", "stiffness", "damping")

    def against_proxsuite(solver: str) -> dict[str, Any]:
        return _replay(
            trace,
            lambda: NullspaceSafetyFilter(dataclasses.replace(nparams, solver=solver), RobotCapsules(model)),
            lambda: NullspaceSafetyFilter(nparams, RobotCapsules(model)),
            fields,
            (solver, "proxsuite"),
        )

    out["nullspace"] = {
        "scenario": "cbf_head_nullspace",
        "duration": head_duration,
        "in_loop": {
            "before": before,
            "after": after,
            "ratio": {k: _ratio(after[k], before[k]) for k in ("all", "active")},
        },
        "replay": _replay(
            trace,
            lambda: NullspaceSafetyFilter(nparams, RobotCapsules(model)),
            lambda: ReferenceNullspaceFilter(nparams, RobotCapsules(model)),
            fields,
        ),
        "solvers": _solvers({"proxsuite": after, "daqp": on_daqp}, against_proxsuite("daqp")),
        "closed_form": _solvers(
            {"proxsuite": after, "closed_form": on_closed}, against_proxsuite("closed_form"), "closed_form"
        ),
    }
    return out


def _us(x: float | None) -> str:
    return "-" if x is None else f"{x * 1e6:8.1f}"


def _r(x: float | None) -> str:
    return "-" if x is None else f"{x:5.2f}"


def _print_against_proxsuite(name: str, block: dict[str, Any], other: str, title: str) -> None:
    """The in-loop and replayed lines of one solver against proxsuite (``block`` as :func:`run`'s)."""
    il = block["in_loop"]
    lines = [
        (f"{title}, in loop, {key}", il["proxsuite"][key], il[other][key], il["ratio"][key])
        for key in ("all", "active")
    ]
    for key, label in (("all", "all"), ("active", "active"), ("whole_compute", "compute()")):
        rk = block["replay"][key]
        lines.append((f"{title}, replay, {label}", rk["proxsuite"], rk[other], rk["ratio"]))
    for label, b, a, ratio in lines:
        print(
            f"{name:10s} {label:28s} {_us(b['median'])}  {_us(b['p99'])} {_us(a['median'])}  "
            f"{_us(a['p99'])} {_r(ratio['median'])} {_r(ratio['p99'])}   [before: proxsuite, after: {other}]"
        )


def handler(args: argparse.Namespace) -> int:
    from pandahrc.bench.machine import CpuSteal, machine_info

    t0 = time.perf_counter()
    steal = CpuSteal()
    machine = machine_info()
    result = run(args.egg_duration, args.head_duration, args.seed, not args.no_progress)
    result["seed"] = args.seed
    result["wall_time"] = time.perf_counter() - t0
    result["machine"] = machine
    result["load_average_1min_at_end"] = os.getloadavg()[0]
    machine["cpu_steal_fraction"] = steal.fraction()
    print(
        f"{'filter':10s} {'measure':28s} {'before med':>10s} {'p99':>8s} {'after med':>10s} {'p99':>8s} "
        f"{'x med':>6s} {'x p99':>6s}   [us; x = after / before]"
    )
    for name in ("cartesian", "nullspace"):
        r = result[name]
        il, rp = r["in_loop"], r["replay"]
        lines = [
            ("in loop, all steps", il["before"]["all"], il["after"]["all"], il["ratio"]["all"]),
            ("in loop, active steps", il["before"]["active"], il["after"]["active"], il["ratio"]["active"]),
        ]
        for key, label in (("all", "all"), ("active", "active"), ("whole_compute", "whole compute()")):
            lines.append((f"replay, {label}", rp[key]["before"], rp[key]["after"], rp[key]["ratio"]))
        for label, b, a, ratio in lines:
            print(
                f"{name:10s} {label:28s} {_us(b['median'])}  {_us(b['p99'])} {_us(a['median'])}  "
                f"{_us(a['p99'])} {_r(ratio['median'])} {_r(ratio['p99'])}"
            )
        if "hand" in il:
            h, ratio = il["hand"], il["hand_ratio"]
            for key in ("all", "active"):
                print(
                    f"{name:10s} {'hand rows, in loop, ' + key:28s} {_us(il['after'][key]['median'])}  "
                    f"{_us(il['after'][key]['p99'])} {_us(h[key]['median'])}  {_us(h[key]['p99'])} "
                    f"{_r(ratio[key]['median'])} {_r(ratio[key]['p99'])}   [TCP row -> hand rows]"
                )
        _print_against_proxsuite(name, r["solvers"], "daqp", "solvers")
        if "closed_form" in r:
            _print_against_proxsuite(name, r["closed_form"], "closed_form", "closed form")
        print(
            f"{name:10s} min h before/after {il['before']['min_h']:.4f}/{il['after']['min_h']:.4f}, "
            f"replay: {rp['steps_with_different_active_or_fallback']} steps with a different active flag, "
            "max |after - before| " + ", ".join(f"{k} {v:.1e}" for k, v in rp["max_abs_difference"].items())
        )
    print(
        f"load average (1 min): {machine['load_average_1min_at_start']:.2f} at start, "
        f"{result['load_average_1min_at_end']:.2f} at end"
    )
    if args.json:
        write_summary(result, args.json)  # strict JSON, written atomically
        print(f"wrote {args.json}")
    return 0


def register(bench_subparsers: Any) -> None:
    p = bench_subparsers.add_parser(
        "cbf-step",
        help="SCBF filters (Papers IV, V): per-step solve + assembly time, before / after, proxsuite / daqp "
        "(/ closed_form for Paper V)",
    )
    p.add_argument("--egg-duration", type=positive_float, default=6.0, help="simulated s of cbf_egg_guidance")
    p.add_argument(
        "--head-duration", type=positive_float, default=5.0, help="simulated s of cbf_head_nullspace"
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", type=output_file, default=None, help="write the figures to this JSON file")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=handler)

"""``pandahrc bench mpvi-qp``: the MPVI QP (Paper VI Eq. 44) on proxsuite vs other PyPI QP solvers.

One closed-loop run of the free-motion avoidance (Sec. 6.2-6.3 geometry, started closer to the
obstacle so that the run is short) records every active QP ``(H, C, u)`` and the whole-step time
breakdown of :class:`pandahrc.mpvi.MpviController` (model update, condensing, QP, other). Then,
in the same process, every recorded problem is solved in sequence by:

- ``proxsuite`` dense, created once, ``update`` + ``solve`` warm-started from the previous result
  (what the controller does), and cold (``init`` + ``solve`` per problem);
- ``osqp`` (sparse ADMM), set up once, ``update`` + ``solve`` warm-started;
- ``quadprog`` (Goldfarb-Idnani dual active set, dense, no warm start);
- ``daqp`` (dual active set, dense, no warm start: ``daqp.solve``), and ``daqp_warm`` (one
  ``daqp.Model`` set up once, ``update`` + ``solve`` from the last solve's working set: what the
  controller does with ``solver: daqp``).

Reported: per solver the median / p99 solve wall time (Python call included, as the controller
pays it), the ratio of its median to proxsuite-warm's, the largest distance of its solution to
quadprog's (exact active-set solution; [N], the decision variable is a force) and the largest
constraint violation (rows have unit norm: [m]).

The whole step per QP solver (``solvers_in_loop``): the same closed-loop run once with each of
:data:`pandahrc.safety.qp_solver.QP_SOLVERS` as the controller's ``solver``, its step breakdown
under ``solvers_in_loop.<solver>`` (``step_breakdown`` is proxsuite's) and
``solvers_in_loop.ratio`` daqp / proxsuite of the medians and p99s of the whole step's CPU time
(all and active steps) and of each part on the active steps. The machine is shared: the JSON
records the load average; numbers move with it.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any

import numpy as np

from pandahrc.bench.machine import machine_info
from pandahrc.cli.argument_types import output_file, positive_float

_INF = 1e20


def _stats(values: list[float] | np.ndarray) -> dict[str, float | None]:
    arr = np.asarray(values, dtype=float)
    if arr.size == 0:
        return {"median": None, "p99": None, "mean": None, "min": None}
    return {
        "median": float(np.median(arr)),
        "p99": float(np.percentile(arr, 99)),
        "mean": float(np.mean(arr)),
        "min": float(np.min(arr)),
    }


def record(
    sim_time: float, seed: int = 0, progress: bool = True, solver: str = "proxsuite"
) -> tuple[list[tuple[Any, ...]], dict[str, Any]]:
    """Closed-loop MPVI run on the direct closed loop (the ``mpvi_controller`` stage on the
    plant, :func:`pandahrc.experiments.closed_loop.run_closed_loop`, its QP on ``solver``);
    returns the recorded problems and the step-time breakdown."""
    from pandahrc.experiments.closed_loop import run_closed_loop
    from pandahrc.experiments.mpvi.start_posture import ee_start_configuration
    from pandahrc.geometry import Sphere
    from pandahrc.model.dynamics import RobotModel
    from pandahrc.mpvi import MpviParameters, QpStatus
    from pandahrc.mpvi.controller import orientation_of
    from pandahrc.stages.mpvi_controller import values_from_parameters

    rho0 = np.array([0.358, -0.2, 0.395])
    delta = np.array([0.1, 0.5, 0.1])
    start = rho0 + 0.3 * delta
    params = MpviParameters(
        obstacles=(Sphere("obstacle", np.array([0.4, 0.0, 0.45]), 0.0),), gamma=5.0, solver=solver
    )
    model = RobotModel()
    q0 = ee_start_configuration(model, start)
    orientation = orientation_of(model.compute(q0, np.zeros(7)))
    n = int(round(sim_time * 1000))
    status, dyn_times, cpu_times = np.zeros(n, dtype=int), np.zeros(n), np.zeros(n)
    got: dict[str, Any] = {}

    def prepare(stages: dict[str, Any]) -> None:
        stage = stages["mpvi_controller"]
        stage.set_reference([0, 7_000_000_000], [start, rho0 + delta], [orientation, orientation])
        stage.law.timings = {}
        stage.law._problem.recorded = []
        got["stage"] = stage
        step = stage.step

        def tapped(inputs: Any) -> Any:
            out = step(inputs)
            k = len(got.setdefault("cycles", []))
            got["cycles"].append(k)
            if k < n:
                status[k] = int(out.law.status)
                dyn_times[k] = out.dynamics_time
                cpu_times[k] = out.law.step_cpu_time
            return out

        stage.step = tapped

    hardware = {"q0": [float(v) for v in q0], "seed": int(seed), "clock_mode": "lockstep"}
    run_closed_loop(
        hardware,
        [("mpvi_controller", values_from_parameters(params))],
        sim_time,
        progress=progress,
        prepare=prepare,
    )
    law = got["stage"].law
    # the states the plant stepped from (the last state is answered too, never stepped)
    timings = {key: np.asarray(v[:n]) for key, v in law.timings.items()}
    active = status == int(QpStatus.SOLVED)
    breakdown = {
        "all_steps": {key: _stats(v) for key, v in timings.items()},
        "active_steps": {key: _stats(v[active]) for key, v in timings.items()},
        "dynamics": _stats(dyn_times),
        # CPU time of the whole step (excludes the time the shared cores spent on other processes)
        "step_cpu_time_all": _stats(cpu_times),
        "step_cpu_time_active": _stats(cpu_times[active]),
        "active_fraction": float(np.mean(active)),
        "steps": int(n),
        "condensed_rebuilds": int(law._problem.builds),
        "fallbacks": int(law.fallbacks),
    }
    return list(law._problem.recorded), breakdown


def _proxsuite(problems: list[tuple[Any, ...]], warm: bool) -> tuple[list[float], list[np.ndarray]]:
    import proxsuite

    from pandahrc.mpvi import MpviParameters

    H0, C0, _ = problems[0]
    n, m = H0.shape[0], C0.shape[0]
    lower = np.full(m, -_INF)
    g = np.zeros(n)
    times, xs = [], []
    qp = None
    for i, (H, C, u) in enumerate(problems):
        t0 = time.perf_counter()
        if qp is None or not warm:
            qp = proxsuite.proxqp.dense.QP(n, 0, m)
            qp.settings.eps_abs, qp.settings.eps_rel = MpviParameters().solver_eps, 0.0  # the controller's
            qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            qp.init(H, g, None, None, C, lower, u)
        else:
            same_H = np.array_equal(H, problems[i - 1][0])
            if same_H:
                qp.update(C=C, u=u, update_preconditioner=False)
            else:
                qp.update(H=H, C=C, u=u, update_preconditioner=False)
        qp.solve()
        times.append(time.perf_counter() - t0)
        xs.append(qp.results.x.copy())
    return times, xs


def _osqp(problems: list[tuple[Any, ...]]) -> tuple[list[float], list[np.ndarray]]:
    import osqp
    import scipy.sparse as sp

    H0, C0, u0 = problems[0]
    n, m = H0.shape[0], C0.shape[0]
    P = sp.csc_matrix(np.triu(H0) + 1e-30 * np.triu(np.ones((n, n))))
    A = sp.csc_matrix(C0 + 1e-30)
    solver = osqp.OSQP()
    solver.setup(
        P=P,
        q=np.zeros(n),
        A=A,
        l=np.full(m, -np.inf),
        u=u0,
        eps_abs=1e-6,
        eps_rel=0.0,
        verbose=False,
        warm_starting=True,
        polishing=True,
        max_iter=20000,
    )
    times, xs = [], []
    for H, C, u in problems:
        Px = sp.csc_matrix(np.triu(H) + 1e-30 * np.triu(np.ones((n, n)))).data
        Ax = sp.csc_matrix(C + 1e-30).data
        t0 = time.perf_counter()
        solver.update(Px=Px, Ax=Ax, u=u)
        res = solver.solve()
        times.append(time.perf_counter() - t0)
        xs.append(np.asarray(res.x, dtype=float))
    return times, xs


def _quadprog(problems: list[tuple[Any, ...]]) -> tuple[list[float], list[np.ndarray]]:
    import quadprog

    times, xs = [], []
    for H, C, u in problems:
        n = H.shape[0]
        t0 = time.perf_counter()
        x = quadprog.solve_qp(H, np.zeros(n), -C.T, -u)[0]  # C.T x >= b form
        times.append(time.perf_counter() - t0)
        xs.append(x)
    return times, xs


def _daqp(problems: list[tuple[Any, ...]]) -> tuple[list[float], list[np.ndarray]]:
    import daqp

    times, xs = [], []
    for H, C, u in problems:
        n, m = H.shape[0], C.shape[0]
        lower = np.full(m, -1e30)
        sense = np.zeros(m, dtype=np.int32)
        t0 = time.perf_counter()
        x, _, flag, _ = daqp.solve(H, np.zeros(n), C, u, lower, sense)
        times.append(time.perf_counter() - t0)
        xs.append(np.asarray(x, dtype=float) if flag >= 1 else np.full(n, np.nan))
    return times, xs


def _daqp_warm(problems: list[tuple[Any, ...]]) -> tuple[list[float], list[np.ndarray]]:
    import daqp

    from pandahrc.safety.qp_solver import DAQP_INF, DAQP_MAX_ITER

    H0, C0, u0 = problems[0]
    n, m = H0.shape[0], C0.shape[0]
    model = daqp.Model()
    model.settings = {"primal_tol": 1e-6, "iter_limit": DAQP_MAX_ITER}
    flag, _ = model.setup(H0, np.zeros(n), C0, u0, np.full(m, -DAQP_INF))
    if flag < 0:
        raise RuntimeError(f"daqp set-up exit flag {flag}")
    times, xs = [], []
    for i, (H, C, u) in enumerate(problems):
        t0 = time.perf_counter()
        if i and not np.array_equal(H, problems[i - 1][0]):
            model.update(H=H, A=C, bupper=u)
        else:
            model.update(A=C, bupper=u)
        x, _, flag, _ = model.solve()
        times.append(time.perf_counter() - t0)
        xs.append(np.asarray(x, dtype=float) if flag >= 1 else np.full(n, np.nan))
    return times, xs


def _ratio(a: dict[str, float | None], b: dict[str, float | None]) -> dict[str, float | None]:
    """``a / b`` of the median and the p99 (None where either is missing)."""
    out: dict[str, float | None] = {}
    for k in ("median", "p99"):
        x, y = a.get(k), b.get(k)
        out[k] = x / y if x and y else None
    return out


def solver_ratios(daqp: dict[str, Any], prox: dict[str, Any]) -> dict[str, Any]:
    """daqp / proxsuite of two :func:`record` step breakdowns: the whole step's CPU time (all and
    active steps) and every part on the active steps."""
    out: dict[str, Any] = {
        scope: _ratio(daqp[scope], prox[scope]) for scope in ("step_cpu_time_all", "step_cpu_time_active")
    }
    out["active_steps"] = {
        key: _ratio(daqp["active_steps"][key], value) for key, value in prox["active_steps"].items()
    }
    return out


def compare(problems: list[tuple[Any, ...]]) -> dict[str, Any]:
    ref_t, prox_x = _proxsuite(problems, warm=True)
    _, ref_x = _quadprog(problems)  # exact active-set solutions: the accuracy reference
    results: dict[str, Any] = {}
    runners = {
        "proxsuite_warm": lambda: (ref_t, prox_x),
        "proxsuite_cold": lambda: _proxsuite(problems, warm=False),
        "osqp_warm": lambda: _osqp(problems),
        "quadprog": lambda: _quadprog(problems),
        "daqp": lambda: _daqp(problems),
        "daqp_warm": lambda: _daqp_warm(problems),
    }
    base = float(np.median(ref_t))
    for name, run in runners.items():
        try:
            times, xs = run()
        except Exception as exc:  # a solver that is missing or fails is reported, not fatal
            results[name] = {"error": f"{type(exc).__name__}: {exc}"}
            continue
        dist = [float(np.max(np.abs(x - r))) for x, r in zip(xs, ref_x, strict=True)]
        viol = [float(np.max(C @ x - u)) for x, (_, C, u) in zip(xs, problems, strict=True)]
        stats = _stats(times)
        results[name] = {
            "solve_time": stats,
            "ratio_to_proxsuite_warm": (stats["median"] / base) if stats["median"] and base > 0 else None,
            "max_distance_to_quadprog": float(np.nanmax(dist)),
            "median_distance_to_quadprog": float(np.nanmedian(dist)),
            "max_constraint_violation": float(np.nanmax(viol)),
            "failures": int(np.sum(~np.isfinite(dist))),
        }
    return results


def handler(args: argparse.Namespace) -> int:
    info = machine_info()
    problems, breakdown = record(args.sim_time, args.seed, progress=not args.no_progress)
    if not problems:
        print("no active QP recorded")
        return 1
    _, on_daqp = record(args.sim_time, args.seed, progress=not args.no_progress, solver="daqp")
    in_loop = {"proxsuite": breakdown, "daqp": on_daqp, "ratio": solver_ratios(on_daqp, breakdown)}
    n, m = problems[0][0].shape[0], problems[0][1].shape[0]
    solvers = compare(problems)
    load = os.getloadavg()[0]
    out = {
        "benchmark": "mpvi-qp",
        "machine": info,
        "load_average_1min_at_end": load,
        "note": "2 shared cores; other processes load them while this runs (see load averages)",
        "problems": len(problems),
        "variables": n,
        "constraints": m,
        "step_breakdown": breakdown,
        "solvers": solvers,
        "solvers_in_loop": in_loop,
    }
    print(
        f"MPVI QP: {len(problems)} recorded problems, {n} variables, {m} inequality rows "
        f"(load {info['load_average_1min_at_start']:.1f} -> {load:.1f})"
    )
    for name, r in solvers.items():
        if "error" in r:
            print(f"  {name:16s} error: {r['error']}")
            continue
        st = r["solve_time"]
        print(
            f"  {name:16s} median {st['median'] * 1e6:8.1f} us  p99 {st['p99'] * 1e6:8.1f} us  "
            f"x{r['ratio_to_proxsuite_warm']:.2f}  |x - x_quadprog| {r['max_distance_to_quadprog']:.1e}  "
            f"viol {r['max_constraint_violation']:.1e}"
        )
    for scope in ("step_cpu_time_all", "step_cpu_time_active"):
        for name in ("proxsuite", "daqp"):
            v = in_loop[name][scope]
            if v["median"] is None:
                print(f"  {scope} ({name}): no steps")
                continue
            print(f"  {scope} ({name}): median {v['median'] * 1e6:.1f} us  p99 {v['p99'] * 1e6:.1f} us")
        r = in_loop["ratio"][scope]
        print(f"  {scope} daqp / proxsuite: median {_fmt_ratio(r['median'])}  p99 {_fmt_ratio(r['p99'])}")
    for scope in ("all_steps", "active_steps"):
        parts = breakdown[scope]
        print(
            f"  step ({scope}): "
            + ", ".join(
                f"{k} {v['median'] * 1e6:.1f}/{v['p99'] * 1e6:.1f} us"
                for k, v in parts.items()
                if v["median"] is not None
            )
        )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)
    return 0


def _fmt_ratio(x: float | None) -> str:
    return "-" if x is None else f"{x:.2f}"


def register(bench_subparsers: Any) -> None:
    p = bench_subparsers.add_parser(
        "mpvi-qp", help="MPVI QP: proxsuite vs osqp/quadprog/daqp; step breakdown per QP solver"
    )
    p.add_argument("--json", type=output_file, metavar="FILE")
    p.add_argument(
        "--sim-time", type=positive_float, default=4.0, help="simulated seconds of the recording run"
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=handler)

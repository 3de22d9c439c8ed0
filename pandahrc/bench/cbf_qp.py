"""``pandahrc bench cbf-qp``: the Cartesian SCBF QP (Paper IV Eq. 47) with proxsuite vs other PyPI solvers.

The QPs are recorded from one run of the ``cbf_egg_guidance`` scenario (every problem the filter
actually solved, with its proxsuite solution), then re-solved in the same process, problem by
problem in the recorded order, by

- ``proxsuite`` (dense, created once, ``update`` + warm start: what the filter does),
- ``osqp`` (created once, ``update`` + warm start; eps 1e-9, polishing),
- ``quadprog`` (Goldfarb-Idnani, dense, no warm start),
- ``daqp`` (dual active set, dense: ``daqp.solve`` per problem), and ``daqp_warm``
  (:class:`pandahrc.safety.qp_solver.DaqpQP`, one ``daqp.Model`` per row count, ``update`` + warm
  start: what the filter does with ``solver: daqp``).

Reported per solver: median / p99 / max wall time of the solve call [s], the ratio of each to
proxsuite's, the largest distance of its solution to proxsuite's recorded one [N] and the
largest row violation ``max(C x - u)``. Timings are wall clock on a shared machine: run with
nothing else heavy, or read the ratios (all solvers see the same load pattern in interleaved runs).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from pandahrc.cli.argument_types import output_file, positive_float, positive_int
from pandahrc.safety.qp_solver import DaqpQP, RecordedProblem, WarmStartedQP
from pandahrc.scenarios.runner import write_summary

Solver = Callable[[RecordedProblem], np.ndarray]


def record_problems(duration: float, seed: int, progress: bool) -> list[RecordedProblem]:
    """The QPs the Cartesian filter solved in one ``cbf_egg_guidance`` run (``duration`` s)."""
    from pandahrc.experiments.safety.egg import bench_tap, egg_trial
    from pandahrc.scenarios.context import ScenarioContext
    from pandahrc.scenarios.loader import load_scenario

    spec = load_scenario("cbf_egg_guidance")
    spec["duration"] = float(duration)
    record: list[RecordedProblem] = []
    ctx = ScenarioContext("cbf_egg_guidance", spec, seed=seed, progress=progress)
    egg_trial(ctx, True, "direct", bench_tap(record=record))
    return record


def _proxsuite(n: int, n_in: int) -> Solver:
    qp = WarmStartedQP(np.eye(n), n_in)

    def solve(p: RecordedProblem) -> np.ndarray:
        return qp.solve(p.C, p.u, p.g).x

    return solve


def _osqp(n: int, n_in: int) -> Solver:
    import osqp
    from scipy import sparse

    state: dict[str, Any] = {}

    def solve(p: RecordedProblem) -> np.ndarray:
        k = p.C.shape[0]
        C = np.zeros((n_in, n))
        C[:k] = p.C
        u = np.ones(n_in)
        u[:k] = p.u
        if "m" not in state:
            m = osqp.OSQP()
            pattern = sparse.csc_matrix(np.ones((n_in, n)))
            pattern.data[:] = C.T.reshape(-1)  # csc: column-major order of the dense pattern
            m.setup(
                P=sparse.csc_matrix(p.H),
                q=p.g,
                A=pattern,
                l=np.full(n_in, -np.inf),
                u=u,
                eps_abs=1e-9,
                eps_rel=0.0,
                polishing=True,
                warm_starting=True,
                verbose=False,
            )
            state["m"] = m
        else:
            state["m"].update(q=p.g, Ax=C.T.reshape(-1), u=u)
        return np.asarray(state["m"].solve().x)

    return solve


def _quadprog(n: int, n_in: int) -> Solver:
    import quadprog

    def solve(p: RecordedProblem) -> np.ndarray:
        # quadprog: min 1/2 x^T G x - a^T x  s.t.  C^T x >= b
        return quadprog.solve_qp(p.H, -p.g, -p.C.T, -p.u, 0)[0]

    return solve


def _daqp(n: int, n_in: int) -> Solver:
    import daqp

    def solve(p: RecordedProblem) -> np.ndarray:
        x, _, flag, _ = daqp.solve(p.H, p.g, p.C, p.u, np.full(p.u.shape, -1e30))
        if flag < 1:
            raise RuntimeError(f"daqp exit flag {flag}")
        return np.asarray(x)

    return solve


def _daqp_warm(n: int, n_in: int) -> Solver:
    qp = DaqpQP(np.eye(n), n_in)

    def solve(p: RecordedProblem) -> np.ndarray:
        res = qp.solve(p.C, p.u, p.g)
        if not res.ok:
            raise RuntimeError(f"daqp: {res.status}")
        return res.x

    return solve


SOLVERS: dict[str, Callable[[int, int], Solver]] = {
    "proxsuite": _proxsuite,
    "osqp": _osqp,
    "quadprog": _quadprog,
    "daqp": _daqp,
    "daqp_warm": _daqp_warm,
}


def compare(problems: list[RecordedProblem], repeats: int = 1) -> dict[str, Any]:
    """Solve every recorded problem with every solver (interleaved per problem); statistics."""
    if not problems:
        raise ValueError("no recorded QP (the constraint never became active)")
    n = problems[0].H.shape[0]
    n_in = max(p.C.shape[0] for p in problems)
    solvers = {name: make(n, n_in) for name, make in SOLVERS.items()}
    times: dict[str, list[float]] = {name: [] for name in solvers}
    dist: dict[str, float] = {name: 0.0 for name in solvers}
    viol: dict[str, float] = {name: -np.inf for name in solvers}
    failures: dict[str, int] = {name: 0 for name in solvers}
    for _ in range(repeats):
        for p in problems:
            for name, solve in solvers.items():
                t0 = time.perf_counter()
                try:
                    x = solve(p)
                except Exception:  # noqa: BLE001 - a solver's failure is a result, counted
                    failures[name] += 1
                    continue
                times[name].append(time.perf_counter() - t0)
                dist[name] = max(dist[name], float(np.linalg.norm(x - p.x)))
                viol[name] = max(viol[name], float(np.max(p.C @ x - p.u)))
    out: dict[str, Any] = {
        "problems": len(problems),
        "variables": n,
        "rows_max": n_in,
        "repeats": repeats,
        "solvers": {},
    }
    ref = np.asarray(times["proxsuite"])
    ref_med, ref_p99 = float(np.median(ref)), float(np.percentile(ref, 99))
    for name, ts in times.items():
        arr = np.asarray(ts)
        med = float(np.median(arr)) if arr.size else None
        p99 = float(np.percentile(arr, 99)) if arr.size else None
        out["solvers"][name] = {
            "solve_time_median": med,
            "solve_time_p99": p99,
            "solve_time_max": float(arr.max()) if arr.size else None,
            "median_ratio_to_proxsuite": med / ref_med if med is not None else None,
            "p99_ratio_to_proxsuite": p99 / ref_p99 if p99 is not None else None,
            "max_distance_to_proxsuite": dist[name],
            "max_row_violation": viol[name],
            "failures": failures[name],
        }
    return out


def handler(args: argparse.Namespace) -> int:
    from pandahrc.bench.machine import machine_info

    t0 = time.perf_counter()
    problems = record_problems(args.duration, args.seed, not args.no_progress)
    result = compare(problems, args.repeats)
    result["recorded_from"] = {
        "scenario": "cbf_egg_guidance",
        "duration": args.duration,
        "seed": args.seed,
        "record_wall_time": time.perf_counter() - t0,
    }
    result["machine"] = machine_info()
    print(
        f"{result['problems']} recorded QPs ({result['variables']} variables, <= {result['rows_max']} rows)"
    )
    print(
        f"{'solver':10s} {'median [us]':>12s} {'p99 [us]':>10s} {'x median':>9s} {'x p99':>7s} "
        f"{'|x - x_prox|':>13s} {'violation':>10s}"
    )
    for name, r in result["solvers"].items():
        if r["solve_time_median"] is None:
            print(f"{name:10s} failed on every problem")
            continue
        print(
            f"{name:10s} {r['solve_time_median'] * 1e6:12.1f} {r['solve_time_p99'] * 1e6:10.1f} "
            f"{r['median_ratio_to_proxsuite']:9.2f} {r['p99_ratio_to_proxsuite']:7.2f} "
            f"{r['max_distance_to_proxsuite']:13.2e} {r['max_row_violation']:10.2e}"
        )
    if args.json:
        write_summary(result, args.json)  # strict JSON, written atomically
        print(f"wrote {args.json}")
    return 0


def register(bench_subparsers: Any) -> None:
    p = bench_subparsers.add_parser(
        "cbf-qp", help="Paper IV QP: proxsuite vs osqp, quadprog, daqp on recorded problems"
    )
    p.add_argument(
        "--duration", type=positive_float, default=6.0, help="simulated seconds of cbf_egg_guidance to record"
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--repeats", type=positive_int, default=3, help="passes over the recorded problems")
    p.add_argument("--json", type=output_file, default=None, help="write the figures to this JSON file")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=handler)

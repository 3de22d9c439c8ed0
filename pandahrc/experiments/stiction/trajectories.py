"""Paper I Exps. 1-3: null-space drift per sampling period, CL vs OL initial state, the static joint."""

from __future__ import annotations

from typing import Any

import numpy as np

from pandahrc.experiments.stiction.common import (
    DEFAULT_PAIRS,
    Q_EXP1,
    TRAJECTORY_DEFAULTS,
    LimitMonitor,
    angle_between,
    combined_digest,
    controller_values,
    mean_std,
    progress_bar,
    rotation_of,
    scenario_params,
    sensing_profile,
    solve_time_stats,
    trajectory_run,
)
from pandahrc.experiments.stiction.motion import run_motion
from pandahrc.model.dynamics import RobotModel
from pandahrc.scenarios.context import ScenarioContext, ScenarioOutcome


# -- Exp. 1 ----------------------------------------------------------------------------------
def stiction_nullspace_drift(ctx: ScenarioContext) -> ScenarioOutcome:
    """Exp. 1: pure null-space motion, open loop; EE drift per null-space sampling period.

    With alpha = 3 rad/s at 1 Hz from Eq. 22, joint 1's share of the unit vector (|n_1| ~ 0.72) asks
    for 2.16 rad/s (0.99 dq_max) and 13.6 rad/s^2 (0.91 ddq_max), and Eq. 18 starts at that slope
    (1.8x the jerk limit in one cycle). The controller's scale limiter
    (:class:`~pandahrc.stiction.rate_limit.NullSpaceScaleLimiter`) follows Eq. 18 within the
    command limits instead (uniformly, so the motion stays in the null space), and brings it to
    rest after the last cycle. ``velocity_limit_scale: 0.9`` leaves room for the velocity loop's
    overshoot at the held peaks (realised ~0.94 dq_max). At 5 and 10 ms sampling the held vector's
    steps are rate limited per joint (they asked 1.3x / 2.8x ddq_max of the command before), which
    delays the new vector a few ms and adds to the drift.
    """
    p = scenario_params(
        ctx,
        {
            **TRAJECTORY_DEFAULTS,
            "q0": Q_EXP1,
            "alpha": 3.0,
            "frequency": 1.0,
            "duration": 10.0,
            "settle": 0.2,
            "samplings": [0.001, 0.002, 0.005, 0.01],
            "velocity_limit_scale": 0.9,
        },
    )
    monitor = LimitMonitor()
    out: dict[str, Any] = {}
    digests: list[str] = []
    sim = 0.0
    q0 = np.asarray(p["q0"], dtype=float)
    with progress_bar(ctx, len(p["samplings"]), f"null-space sampling ({ctx.via})") as bar:
        for k in p["samplings"]:
            period = 1.0 / float(p["frequency"])
            controller = controller_values(
                p, "OL", float(p["alpha"]), sampling=float(k), period=period, bound_floor=0.1
            )
            # goal = start: the MPC is idle, only Eq. 18 moves the robot
            controller.update(goal=q0.tolist(), duration=float(p["computation_delay"]) + float(p["duration"]))
            t_end = float(controller["duration"]) + float(p["settle"])
            run = run_motion(
                q0,
                ctx.seed,
                controller,
                t_end,
                ctx.via,
                ctx.get("scene", {}),
                ctx.transport,
                sensing=sensing_profile(ctx),
            )
            digests.append(run.digest)
            tr, state = run.trace(), run.final
            p0 = tr["ee_position"][0]
            R0 = rotation_of(tr["ee_quaternion"][0])
            dev = np.linalg.norm(tr["ee_position"] - p0, axis=1)
            ang = [angle_between(R0, rotation_of(qq)) for qq in tr["ee_quaternion"][::10]]
            monitor.add(tr["q"], tr["dq"], tr["command"], tr["torque_mode"], bool(state.current_errors))
            out[f"{round(float(k) * 1000)}ms"] = {
                "position_drift": float(np.linalg.norm(state.ee_position - p0)),  # [m]
                "orientation_drift": angle_between(R0, rotation_of(state.ee_quaternion)),  # [rad]
                "position_deviation_max": float(np.max(dev)),
                "orientation_deviation_max": float(np.max(ang)),
                "joint_excursion_max": float(np.max(np.abs(tr["q"] - q0))),
                "nullspace_scaled_cycles": run.stats.nullspace_scaled,
            }
            sim += state.time
            bar.update()
    drifts = [out[k]["position_drift"] for k in out]
    orient = [out[k]["orientation_drift"] for k in out]
    metrics = {
        "drift": out,
        "drift_grows_with_sampling": bool(np.all(np.diff(drifts) > 0)),
        "orientation_drift_grows_with_sampling": bool(np.all(np.diff(orient) > 0)),
        "limits": monitor.metrics(),
    }
    return ScenarioOutcome(metrics=metrics, sim_duration=sim, digest=combined_digest(digests))


stiction_nullspace_drift.runs_via = True  # type: ignore[attr-defined]


# -- Exp. 2 ----------------------------------------------------------------------------------
def stiction_cl_ol(ctx: ScenarioContext) -> ScenarioOutcome:
    """Exp. 2 / Table 1: final EE position error, CL vs OL, with and without null-space motion."""
    p = scenario_params(
        ctx,
        {
            **TRAJECTORY_DEFAULTS,
            "pairs": DEFAULT_PAIRS,
            "runs": 5,
            "variants": ["CL-NS", "CL", "OL-NS", "OL"],
        },
    )
    model = RobotModel()
    monitor = LimitMonitor()
    solve_times: list[float] = []
    errors: dict[str, list[float]] = {v: [] for v in p["variants"]}
    per_pair: dict[str, dict[str, float]] = {}
    late = failed = 0
    digests: list[str] = []
    n_runs = len(p["pairs"]) * int(p["runs"]) * len(p["variants"])
    with progress_bar(ctx, n_runs, f"Exp. 2 runs ({ctx.via})") as bar:
        for i, (q0, qf) in enumerate(p["pairs"]):
            for variant in p["variants"]:
                strategy = variant.split("-")[0]
                alpha = float(p["alpha"]) if variant.endswith("-NS") else 0.0
                errs = []
                for r in range(int(p["runs"])):
                    seed = ctx.seed * 1000 + i * 100 + r
                    res = trajectory_run(ctx, p, q0, qf, seed, strategy, alpha, monitor, solve_times, model)
                    digests.append(res["digest"])
                    errs.append(res["error"])
                    late += res["late_plans"]
                    failed += res["failed_solves"]
                    bar.update()
                errors[variant].extend(errs)
                per_pair.setdefault(f"pair{i}", {})[variant] = float(np.mean(errs))
    metrics: dict[str, Any] = {v: mean_std(e) for v, e in errors.items()}
    if all(k in errors for k in ("CL-NS", "CL", "OL-NS", "OL")):
        m = {k: metrics[k]["mean"] for k in ("CL-NS", "CL", "OL-NS", "OL")}
        metrics["ordering"] = {
            "cl_better_than_ol": bool(m["CL"] < m["OL"] and m["CL-NS"] < m["OL-NS"]),
            "nullspace_costs_accuracy": bool(m["CL-NS"] > m["CL"] and m["OL-NS"] > m["OL"]),
            "cl_ns_within_1_5mm": bool(m["CL-NS"] <= 1.5e-3),
        }
    metrics["per_pair_mean"] = per_pair
    metrics["mpc_solve_time"] = solve_time_stats(solve_times)
    metrics["late_plans"] = late
    metrics["failed_solves"] = failed
    metrics["limits"] = monitor.metrics()
    sim = n_runs * (float(p["duration"]) + float(p["settle"]))
    return ScenarioOutcome(metrics=metrics, sim_duration=sim, digest=combined_digest(digests))


stiction_cl_ol.runs_via = True  # type: ignore[attr-defined]
stiction_cl_ol.default_via = "direct"  # type: ignore[attr-defined]  # 20 runs: the campaign's own default


# -- Exp. 3 ----------------------------------------------------------------------------------
def stiction_static_joint(ctx: ScenarioContext) -> ScenarioOutcome:
    """Exp. 3: a CL plan that leaves joint 3 still, with and without null-space motion."""
    p = scenario_params(
        ctx,
        {
            **TRAJECTORY_DEFAULTS,
            "q0": DEFAULT_PAIRS[0][0],
            "goal": DEFAULT_PAIRS[0][1],
            "joint": 3,
            "speed_threshold": 0.01,
        },
    )
    model = RobotModel()
    monitor = LimitMonitor()
    solve_times: list[float] = []
    j = int(p["joint"]) - 1
    runs = {}
    with progress_bar(ctx, 2, f"Exp. 3 runs ({ctx.via})") as bar:
        for name, alpha in (("without", 0.0), ("with", float(p["alpha"]))):
            runs[name] = trajectory_run(
                ctx, p, p["q0"], p["goal"], ctx.seed, "CL", alpha, monitor, solve_times, model
            )
            bar.update()
    T = float(p["duration"])
    out: dict[str, Any] = {"joint": j + 1, "speed_threshold": float(p["speed_threshold"])}
    for name, res in runs.items():
        tr = res["trace"]
        during = (tr["t"] >= 0.0) & (tr["t"] <= T)
        slow = np.abs(tr["dq"][during, j]) < float(p["speed_threshold"])
        out[f"time_below_{name}"] = float(np.sum(slow) * 1e-3)  # [s]
        out[f"fraction_below_{name}"] = float(np.mean(slow))
        out[f"joint_speed_max_{name}"] = float(np.max(np.abs(tr["dq"][during, j])))
        out[f"final_error_{name}"] = res["error"]
    a, b = runs["with"]["trace"], runs["without"]["trace"]
    n = min(len(a["t"]), len(b["t"]))
    diff = np.linalg.norm(a["ee_position"][:n] - b["ee_position"][:n], axis=1)
    ang = [
        angle_between(rotation_of(x), rotation_of(y))
        for x, y in zip(a["ee_quaternion"][:n:10], b["ee_quaternion"][:n:10], strict=True)
    ]
    out["ee_path_difference_max"] = float(np.max(diff))  # [m]
    out["ee_path_difference_rms"] = float(np.sqrt(np.mean(diff**2)))
    out["ee_orientation_difference_max"] = float(np.max(ang))  # [rad]
    out["mpc_solve_time"] = solve_time_stats(solve_times)
    out["limits"] = monitor.metrics()
    digest = combined_digest([runs["without"]["digest"], runs["with"]["digest"]])
    return ScenarioOutcome(metrics=out, sim_duration=2 * (T + float(p["settle"])), digest=digest)


stiction_static_joint.runs_via = True  # type: ignore[attr-defined]

"""Paper V Sec. 5 on the node suite: the null-space SCBF filter keeps the elbow off an operator's head.

The node graph: ``hardware_node`` -> ``cartesian_impedance_controller`` (a stiff 7-DOF
assembly-like motion on a minimum-jerk path, ``nullspace_target: mid_range``: Paper V's nominal,
Eq. 15 toward ``q_D`` of Eq. 16, decoupled) -> ``cbf_safety_filter`` (``mode: nullspace``: varies
``k_n``, ``d_n``) -> the hardware, and the operator's head as a moving obstacle
(:class:`~pandahrc.experiments.safety.operators.MovingHead`) whose pose the filter receives on
``~/obstacle_poses/head`` (velocity estimated from the stamps). The head collides in MuJoCo (a
mocap body: kinematic, it pushes the robot and is not pushed); ``contact_time`` counts the steps
any robot geom touches it (the simulator's contacts) and a run passes on ``h >= 0`` and no
contact; ``min_surface_distance`` (the link capsules, the geometry MuJoCo collides with) shows
how close each run came.
``via`` nodes or direct as :mod:`pandahrc.experiments.safety.egg`: same seed, same digest.

``params.filter_enabled: false`` gives the unfiltered baseline; ``params.compare_baseline: true``
(default) also runs the baseline (``baseline_*``) and the "no null-space motion" run (``k_n`` = 0).
Truth for the metrics (``h`` with the head's true velocity, distances) is computed from the
plant state after each step.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from pandahrc.control.orientation import quat_from_matrix
from pandahrc.experiments.safety.metrics import bench_tap as metrics_tap
from pandahrc.experiments.safety.metrics import stats
from pandahrc.experiments.safety.node_graph import reference_path, run_filtered
from pandahrc.experiments.safety.operators import MovingHead, head_position
from pandahrc.experiments.safety.settings import barrier_parameters, tank_parameters
from pandahrc.geometry import Sphere
from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import PANDA_LIMITS
from pandahrc.safety.barrier import barrier_value
from pandahrc.safety.capsules import RobotCapsules
from pandahrc.safety.nullspace_filter import NullspaceFilterInputs
from pandahrc.safety.obstacle_tracking import MovingObstacle
from pandahrc.safety.qp_solver import RecordedProblem
from pandahrc.safety.reference import ReferenceNullspaceFilter
from pandahrc.scenarios.context import ScenarioContext, ScenarioOutcome


def swivel(model: RobotModel, q: np.ndarray, angle: float, steps: int = 200) -> np.ndarray:
    """Move ``q`` along the null space (``dq = Z``, EE pose held) by ``angle`` [rad of |dq|]."""
    from pandahrc.safety.nullspace_coordinates import nullspace_vector
    from pandahrc.safety.posture import MidRangePosture

    post = MidRangePosture(model)
    p, R = model.ee_pose(q)
    z_prev = None
    q = q.copy()
    for _ in range(steps):
        z = nullspace_vector(model.jacobian(q), z_prev)
        z_prev = z
        q = q + (angle / steps) * z
        # re-project onto the EE pose (Newton on the constraint only)
        import pinocchio as pin

        pin.framesForwardKinematics(post.model, post.data, q)
        oMf = post.data.oMf[post.fid]
        e = np.concatenate([p - oMf.translation, pin.log3(R @ oMf.rotation.T)])
        J = model.jacobian(q)
        q = q + J.T @ np.linalg.solve(J @ J.T, e)
    return q


def start_configuration(p: dict[str, Any], model: RobotModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(q0, p_start, R_start)``: ``q_D`` of Eq. 16 for the pose of ``start.q_reference``, swivelled
    along the null space by ``start.swivel`` (the elbow toward the head's path)."""
    from pandahrc.safety.posture import MidRangePosture

    start = dict(p.get("start") or {})
    q_ref = np.asarray(start.get("q_reference", [0.0, -0.5, 0.0, -2.2, 0.0, 1.75, 0.785]), dtype=float)
    p_start, R_start = model.ee_pose(q_ref)
    q_D0 = MidRangePosture(model).solve(p_start, R_start, q_ref).q
    return swivel(model, q_D0, float(start.get("swivel", 0.6))), p_start, R_start


def filter_values(p: dict[str, Any], enabled: bool, head: MovingHead) -> dict[str, Any]:
    """The ``cbf_safety_filter`` parameters of the head scenario (``mode: nullspace``)."""
    k_n = float(p.get("nullspace_stiffness", 10.0))
    tank = tank_parameters(p)
    return {
        "enabled": bool(enabled),
        "mode": "nullspace",
        "gamma": float(p.get("gamma", 1.0)),
        "exponent": int(p.get("exponent", 3)),
        "safety_distance": float(p.get("safety_distance", 0.05)),
        "braking_acceleration": float(p.get("braking_acceleration", 10.0)),
        "nullspace_stiffness": k_n,
        "nullspace_damping": float(p.get("nullspace_damping", 2.0 * np.sqrt(k_n))),
        "beta": float(p.get("beta", 1.0)),
        "activation_distance": float(p.get("activation_distance", 0.6)),
        "tank_initial_energy": tank.initial_energy,
        "tank_floor": tank.floor,
        "tank_ceiling": tank.ceiling,
        "solver": str(p.get("solver", "proxsuite")),
        "sphere_obstacles": [*map(float, head.at(0).position), head.radius],
        "obstacle_names": [head.name],
    }


def bench_tap(
    record: list[RecordedProblem] | None = None,
    trace: list[NullspaceFilterInputs] | None = None,
    reference: bool = False,
) -> Callable[[Any], None]:
    """The benches' tap on the null-space filter (:func:`~pandahrc.experiments.safety.metrics.bench_tap`);
    ``reference`` puts :class:`pandahrc.safety.reference.ReferenceNullspaceFilter` in its place."""

    def oracle(flt: Any, rec: list[RecordedProblem] | None) -> Any:
        return ReferenceNullspaceFilter(flt.params, flt.capsules, record=rec)

    return metrics_tap("nullspace", record, trace, oracle if reference else None)


def head_trial(
    ctx: ScenarioContext,
    filter_enabled: bool,
    nullspace_motion: bool = True,
    via: str | None = None,
    tap: Callable[[Any], None] | None = None,
) -> dict[str, Any]:
    """One run of the head scenario ``via`` nodes or direct (default ``ctx.via``); its metrics, the
    hardware's digest under ``_digest`` and the EE / joint traces under ``_trace``.

    ``nullspace_motion`` false: the nominal's ``k_n`` is 0 (only its null-space damping acts);
    ``tap(stage)`` sees the filter's stage before the first state (:func:`bench_tap`).
    """
    p = dict(ctx.get("params", {}) or {})
    duration = float(ctx.get("duration", 5.0))
    ns_start = dict(p.get("nullspace_start") or {})
    ramp = [float(ns_start.get("at", 0.0)), float(ns_start.get("ramp", 0.0))] if ns_start else []
    model = RobotModel()
    q0, p_start, R_start = start_configuration(p, model)
    K = [float(v) for v in p.get("stiffness", [800.0] * 3 + [40.0] * 3)]
    k_n = float(p.get("nullspace_stiffness", 10.0))
    d_n = float(p.get("nullspace_damping", 2.0 * np.sqrt(k_n)))
    impedance: dict[str, Any] = {
        "stiffness": K,
        "nullspace_target": "mid_range",
        "nullspace_stiffness": k_n if nullspace_motion else 0.0,
        "nullspace_damping": d_n,
        "nullspace_ramp": ramp,
        "delta_tau_max": 10.0,  # the node's bound; the stiff task's first cycles change faster than 1 Nm/ms
    }
    if p.get("damping"):
        impedance["damping"] = [float(v) for v in p["damping"]]
    head = MovingHead(dict(p["head"]))
    values = {**filter_values(p, filter_enabled, head), "nullspace_ramp": ramp}
    barrier = barrier_parameters(p)
    a_br, D_s = barrier.braking_acceleration, barrier.safety_distance
    traj = dict(p.get("trajectory") or {})
    times, poses = reference_path(p_start, quat_from_matrix(R_start), traj, duration)
    probe = RobotCapsules(model)
    h_min_t: list[float] = []
    dist_t: list[float] = []
    ttc_t: list[float] = []
    ee: list[np.ndarray] = []
    qdev: list[float] = []
    touched = [0]  # steps any robot geom touched the head (the simulator's contacts)

    def observe(s: Any) -> None:
        """Truth after the step: per-link h, surface distance, time to collision, EE, q - q_mid."""
        c1, v1, _ = head_position(head.spec, s.time_ns * 1e-9)
        head1 = MovingObstacle(Sphere(head.name, c1, head.radius), v1)
        probe.update(s.q, s.dq)
        hs = []
        best = (np.inf, np.inf)
        for lp in probe.closest_points(head1, s.dq):
            drho = lp.point - lp.obstacle_point
            vrel = lp.velocity - v1
            hs.append(barrier_value(drho, vrel, D_s + lp.radius + head.radius, a_br))
            closing = -float(drho @ vrel) / float(np.linalg.norm(drho))
            ttc = lp.surface_distance / closing if closing > 1e-9 else np.inf
            if lp.surface_distance < best[0]:
                best = (lp.surface_distance, ttc)
        h_min_t.append(min(hs))
        dist_t.append(best[0])
        ttc_t.append(best[1])
        ee.append(model.ee_pose(s.q)[0].copy())
        qdev.append(float(np.linalg.norm(s.q - PANDA_LIMITS.q_mid)))
        touched[0] += int(any(g == head.name for _, g in s.gt_contact_bodies))

    done = run_filtered(ctx, impedance, values, q0, (times, poses), observe, via, tap, obstacle=head)
    run, stage, filter_tap = done.run, done.filter, done.tap
    i = int(np.argmin(h_min_t))
    metrics: dict[str, Any] = {
        "filter_enabled": filter_enabled,
        "nullspace_motion": nullspace_motion,
        "min_h": float(h_min_t[i]),
        "h_nonnegative": bool(h_min_t[i] >= 0.0),
        "highest_risk_time": (i + 1) * 1e-3,
        "D_min": float(dist_t[i]),
        "TTC": float(ttc_t[i]) if np.isfinite(ttc_t[i]) else None,
        "min_surface_distance": float(np.min(dist_t)),
        "contact_time": touched[0] * 1e-3,
        "passed": bool(h_min_t[i] >= 0.0 and touched[0] == 0),
        "q_mid_distance_final": qdev[-1],
        "q_mid_distance_mean": float(np.mean(qdev)),
        "robot_mode": run.robot_mode,
        "_digest": run.digest,
        "_trace": {"ee": np.array(ee), "q_mid_distance": np.array(qdev)},
    }
    if filter_enabled:
        outs = filter_tap.nullspace
        metrics.update(
            {
                "constraint_active_time": sum(o.active for o in outs) * 1e-3,
                "min_tank_energy": float(min(o.tank.energy for o in outs)),
                "tank_floor": float(values["tank_floor"]),
                "nullspace_stiffness_range": [
                    float(min(o.stiffness for o in outs)),
                    float(max(o.stiffness for o in outs)),
                ],
                "nullspace_damping_range": [
                    float(min(o.damping for o in outs)),
                    float(max(o.damping for o in outs)),
                ],
                "fallback_count": stage.fallback_count,
                "qp_solves": stage.nullspace.qp.solves,
            }
        )
        metrics.update(stats([o.solve_time for o in outs], "solve_time"))
        metrics.update(stats([o.solve_cpu_time for o in outs], "solve_cpu_time"))
        metrics.update(stats([o.solve_time for o in outs if o.active], "active_solve_time"))
    return metrics


def cbf_head_nullspace(ctx: ScenarioContext) -> ScenarioOutcome:
    p = ctx.get("params", {}) or {}
    enabled = bool(p.get("filter_enabled", True))
    duration = float(ctx.get("duration", 5.0))
    metrics = head_trial(ctx, enabled)
    digest = metrics.pop("_digest")
    runs = 1
    if bool(p.get("compare_baseline", True)):
        base = head_trial(ctx, not enabled)
        free = head_trial(ctx, False, nullspace_motion=False)
        metrics["baseline_digest"] = base.pop("_digest")
        runs = 3
        with_f, without_f = (metrics, base) if enabled else (base, metrics)
        dev = np.linalg.norm(with_f["_trace"]["ee"] - without_f["_trace"]["ee"], axis=1)
        metrics["ee_deviation"] = float(dev.max())
        metrics["ee_deviation_rms"] = float(np.sqrt(np.mean(dev**2)))
        metrics.update(
            {f"baseline_{k}": v for k, v in base.items() if not k.startswith("_") and k != "filter_enabled"}
        )
        metrics["no_nullspace_q_mid_distance_final"] = free["q_mid_distance_final"]
        metrics["no_nullspace_q_mid_distance_mean"] = free["q_mid_distance_mean"]
        metrics["no_nullspace_min_h"] = free["min_h"]
    metrics.pop("_trace", None)
    return ScenarioOutcome(metrics=metrics, sim_duration=duration * runs, digest=digest)


cbf_head_nullspace.runs_via = True  # type: ignore[attr-defined]

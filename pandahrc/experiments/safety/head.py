"""Paper V Sec. 5: the null-space SCBF filter keeps the elbow off an operator's head.

7-DOF assembly-like EE motion with the null-space posture task of Eq. 15 toward ``q_D`` of
Eq. 16 (:class:`pandahrc.safety.nullspace_impedance.NullspaceImpedance`, decoupled), while an
operator's head (a moving sphere, :func:`~pandahrc.experiments.safety.operators.head_position`;
not colliding in MuJoCo so the runs stay comparable: the baseline shows how deep the robot
would enter it) comes near the elbow; the null-space filter varies ``k_n``, ``d_n``. The nominal
ramps ``k_n`` in with the assembly step and hands the filter its ``k_n`` and ``q_D`` of every
cycle, which the ``cbf_safety_filter`` node does not receive: this experiment steps the plant
with the cores itself.

``params.filter_enabled: false`` gives the unfiltered baseline; ``params.compare_baseline: true``
(default) also runs the baseline (``baseline_*``) and the "no null-space motion" run. Truth for
the metrics (``h``, distances) is computed from the plant state after each step.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

from pandahrc.control.orientation import quat_from_matrix
from pandahrc.experiments.safety.metrics import stats
from pandahrc.experiments.safety.operators import head_position
from pandahrc.experiments.safety.settings import barrier_parameters, tank_parameters
from pandahrc.geometry import Sphere
from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import PANDA_LIMITS
from pandahrc.operator import minimum_jerk
from pandahrc.plant.simulated_panda import PlantConfig, SimulatedPanda
from pandahrc.safety.barrier import barrier_value
from pandahrc.safety.capsules import RobotCapsules
from pandahrc.safety.nullspace_filter import NullspaceFilterInputs, NullspaceSafetyFilter
from pandahrc.safety.nullspace_impedance import NullspaceImpedance
from pandahrc.safety.obstacle_tracking import MovingObstacle
from pandahrc.safety.parameters import NullspaceFilterParameters
from pandahrc.safety.qp_solver import RecordedProblem
from pandahrc.safety.reference import ReferenceNullspaceFilter
from pandahrc.scenarios.context import ScenarioContext, ScenarioOutcome


def _ramp(s: float) -> float:
    """Raised cosine 0 -> 1 on ``s`` in [0, 1] (a step for a zero-length ramp)."""
    if not np.isfinite(s):
        return 1.0 if s > 0 else 0.0
    s = min(max(s, 0.0), 1.0)
    return float(0.5 - 0.5 * np.cos(np.pi * s))


def progress_bar(ctx: ScenarioContext, total: int, desc: str) -> Any:
    if not ctx.progress:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="ms", leave=False)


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


def run_head(
    ctx: ScenarioContext,
    filter_enabled: bool,
    nullspace_motion: bool = True,
    record: list[RecordedProblem] | None = None,
    trace: list[NullspaceFilterInputs] | None = None,
    reference: bool = False,
) -> dict[str, Any]:
    """One run of the head scenario; returns metrics and the EE / joint traces under ``_trace``.

    ``trace`` and ``reference`` as in :func:`run_egg` (with
    :class:`pandahrc.safety.reference.ReferenceNullspaceFilter`).
    """
    p = dict(ctx.get("params", {}) or {})
    duration = float(ctx.get("duration", 5.0))
    model = RobotModel()
    K = np.asarray(p.get("stiffness", [800.0] * 3 + [40.0] * 3), dtype=float)
    D = np.asarray(p["damping"], dtype=float) if p.get("damping") else None
    k_n = float(p.get("nullspace_stiffness", 10.0))
    d_n = float(p.get("nullspace_damping", 2.0 * np.sqrt(k_n)))
    start = dict(p.get("start") or {})
    from pandahrc.safety.posture import MidRangePosture

    posture = MidRangePosture(model)
    q_ref = np.asarray(start.get("q_reference", [0.0, -0.5, 0.0, -2.2, 0.0, 1.75, 0.785]), dtype=float)
    p_start, R_start = model.ee_pose(q_ref)
    q_D0 = posture.solve(p_start, R_start, q_ref).q
    q0 = swivel(model, q_D0, float(start.get("swivel", 0.6)))
    plant_spec = {**(ctx.get("plant") or {}), "seed": ctx.seed, "q0": q0.tolist()}
    plant = SimulatedPanda(PlantConfig.from_mapping(plant_spec, scene=ctx.get("scene")))
    nominal = NullspaceImpedance(
        K, D, k_n if nullspace_motion else 0.0, d_n, posture, decouple=bool(p.get("decouple", True))
    )
    fparams = NullspaceFilterParameters(
        barrier=barrier_parameters(p),
        tank=tank_parameters(p),
        nullspace_stiffness=k_n,
        nullspace_damping=d_n,
        beta=float(p.get("beta", 1.0)),
        activation_distance=float(p.get("activation_distance", 0.6)),
    )
    flt = (ReferenceNullspaceFilter if reference else NullspaceSafetyFilter)(
        fparams, RobotCapsules(model), record=record
    )
    probe = RobotCapsules(model)
    head_spec = dict(p["head"])
    head_radius = float(head_spec.get("radius", 0.1))
    a_br = fparams.barrier.braking_acceleration
    D_s = fparams.barrier.safety_distance
    traj = dict(p.get("trajectory") or {})
    t_move, T_move = float(traj.get("start", 0.5)), float(traj.get("duration", 3.0))
    s = plant.state
    dyn = model.compute(s.q, s.dq, drift=True)
    quat0 = quat_from_matrix(R_start)
    p_end = p_start + np.asarray(traj.get("offset", [0.0, 0.15, -0.1]), dtype=float)
    nominal.reset(s.q, s.dq, dyn, p_start, quat0)
    movable = "head" in plant.scene.mocap_ids
    ns_spec = dict(p.get("nullspace_start") or {})
    t_ns, T_ns = float(ns_spec.get("at", 0.0)), float(ns_spec.get("ramp", 0.0))

    steps = int(round(duration * 1000))
    h_min_t, dist_t, ttc_t, solve, solve_cpu, active_solve, tank = [], [], [], [], [], [], []
    ee, qdev, kn_t, dn_t = [], [], [], []
    active_steps = 0
    bar = progress_bar(ctx, steps, "cbf_head" + ("" if filter_enabled else " (filter off)"))
    for k in range(steps):
        t = k * 1e-3
        c, v_head, a_head = head_position(head_spec, t)
        head = MovingObstacle(Sphere("head", c, head_radius), v_head, a_head)
        if movable:
            plant.set_object_pose("head", c)
        p_ref, _ = minimum_jerk(p_start, p_end, T_move, t - t_move)
        k_now = k_n * _ramp((t - t_ns) / T_ns) if nullspace_motion else 0.0
        nominal.k_n = k_now
        out = nominal.compute(s.q, s.dq, dyn, p_ref, quat0)
        tau = out.tau
        if filter_enabled:
            f_in = NullspaceFilterInputs(
                s.q, s.dq, dyn, out.tau, s.tau_ext_hat_filtered, out.q_desired, (head,), k_now, d_n
            )
            f = flt.compute(f_in)
            if trace is not None:
                trace.append(copy.deepcopy(f_in))
            tau = f.tau
            solve.append(f.solve_time)
            solve_cpu.append(f.solve_cpu_time)
            if f.active:
                active_steps += 1
                active_solve.append(f.solve_time)
            tank.append(f.tank.energy)
            kn_t.append(f.stiffness)
            dn_t.append(f.damping)
        plant.submit("torque", tau)
        s = plant.step()
        dyn = model.compute(s.q, s.dq, drift=True)
        # truth after the step: per-link h, surface distance, time to collision
        c1, v1, _ = head_position(head_spec, t + 1e-3)
        head1 = MovingObstacle(Sphere("head", c1, head_radius), v1)
        probe.update(s.q, s.dq)
        pts = probe.closest_points(head1, s.dq)
        hs = []
        best = (np.inf, np.inf)
        for lp in pts:
            drho = lp.point - lp.obstacle_point
            vrel = lp.velocity - v1
            hs.append(barrier_value(drho, vrel, D_s + lp.radius + head_radius, a_br))
            closing = -float(drho @ vrel) / float(np.linalg.norm(drho))
            ttc = lp.surface_distance / closing if closing > 1e-9 else np.inf
            if lp.surface_distance < best[0]:
                best = (lp.surface_distance, ttc)
        h_min_t.append(min(hs))
        dist_t.append(best[0])
        ttc_t.append(best[1])
        ee.append(dyn.position.copy())
        qdev.append(float(np.linalg.norm(s.q - PANDA_LIMITS.q_mid)))
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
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
        "q_mid_distance_final": qdev[-1],
        "q_mid_distance_mean": float(np.mean(qdev)),
        "robot_mode": plant.mode.name.lower(),
        "_trace": {"ee": np.array(ee), "q_mid_distance": np.array(qdev)},
    }
    if filter_enabled:
        metrics.update(
            {
                "constraint_active_time": active_steps * 1e-3,
                "min_tank_energy": float(np.min(tank)),
                "tank_floor": fparams.tank.floor,
                "nullspace_stiffness_range": [float(np.min(kn_t)), float(np.max(kn_t))],
                "nullspace_damping_range": [float(np.min(dn_t)), float(np.max(dn_t))],
                "fallback_count": flt.fallback_count,
                "qp_solves": flt.qp.solves,
            }
        )
        metrics.update(stats(solve, "solve_time"))
        metrics.update(stats(solve_cpu, "solve_cpu_time"))
        metrics.update(stats(active_solve, "active_solve_time"))
    return metrics


def cbf_head_nullspace(ctx: ScenarioContext) -> ScenarioOutcome:
    p = ctx.get("params", {}) or {}
    enabled = bool(p.get("filter_enabled", True))
    duration = float(ctx.get("duration", 5.0))
    metrics = run_head(ctx, enabled)
    runs = 1
    if bool(p.get("compare_baseline", True)):
        base = run_head(ctx, not enabled)
        free = run_head(ctx, False, nullspace_motion=False)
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
    return ScenarioOutcome(metrics=metrics, sim_duration=duration * runs)

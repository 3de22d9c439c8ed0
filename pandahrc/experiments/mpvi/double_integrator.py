"""Paper VI Sec. 5: the 2-D double integrator under MPVI (no robot: a model-only experiment).

There is no plant to run through the nodes: the law is :class:`~pandahrc.mpvi.problem.MpviProblem`
on the paper's point mass, integrated here; the summary says ``"via": "offline"`` and
``"model_only": true``.
"""

from __future__ import annotations

import math

import numpy as np

from pandahrc.experiments.mpvi.run import vec
from pandahrc.mpvi.impedance_model import modal_model
from pandahrc.mpvi.problem import MpviProblem, QpStatus
from pandahrc.mpvi.reference import PathReference
from pandahrc.scenarios.context import ScenarioContext, ScenarioOutcome
from pandahrc.scenarios.loader import ScenarioError


def double_integrator(ctx: ScenarioContext) -> ScenarioOutcome:
    """The 2-D double integrator of Paper VI Sec. 5 (no robot), MPVI on :class:`MpviProblem` directly.

    Plant ``rho_ddot = u0 + Delta u`` with ``u0 = K (rho_d - rho) + D (rho_d_dot - rho_dot)``
    (Eq. 71 with the reference velocity fed forward, see :mod:`pandahrc.mpvi.impedance_model`),
    integrated exactly (constant input over each control period); ``W = I`` (unit mass).
    """
    try:
        p = dict(ctx.get("params") or {})
        gamma = float(p.get("gamma", 1.5))
        k = float(p.get("stiffness", 1.0))
        d = float(p.get("damping", 1.0 / gamma if gamma > 0.0 else math.nan))
        horizon = int(p.get("horizon", 10))
        step = float(p.get("step", 0.1))
        dt = float(ctx.get("control_period", 0.01))
        t_max = float(ctx.get("duration", 10.0))
        velocity = vec(ctx.get("velocity", [0.4, 0.4]), 2, "velocity")
        start = vec(ctx.get("start", [0.0, 0.0]), 2, "start")
        c = vec(ctx.get("obstacle", [2.0, 1.5]), 2, "obstacle")
        R = float(ctx.get("safety_distance", 0.5))
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"{ctx.name}: {exc}") from None
    refused = [
        f"{name} must be > 0, got {value}"
        for name, value in (
            ("gamma", gamma),
            ("stiffness", k),
            ("step", step),
            ("control_period", dt),
            ("duration", t_max),
            ("safety_distance", R),
        )
        if not (math.isfinite(value) and value > 0.0)
    ]
    if not (math.isfinite(d) and d >= 0.0) and (gamma > 0.0 or "damping" in p):
        refused.append(f"damping must be >= 0, got {d}")
    if refused:
        raise ScenarioError(f"{ctx.name}: " + "; ".join(refused))
    try:
        problem = MpviProblem(
            2,
            horizon,
            step,
            1,
            q_position=float(p.get("q_position", 1.0)),
            q_velocity=float(p.get("q_velocity", 1.0)),
            r_input=float(p.get("r_input", 0.1)),
            gamma=gamma,
            instant_constraint=bool(p.get("instant_constraint", True)),
            instant_gain=p.get("instant_gain", 100.0),
            instant_margin=float(p.get("instant_margin", 0.001)),
        )
    except ValueError as exc:
        raise ScenarioError(f"{ctx.name}: {exc}") from None
    model = modal_model(np.eye(2), k, d)
    reference = PathReference.linear_ramp(start, start + velocity * t_max, t_max)
    lead = step * np.arange(horizon + 1)
    n = int(round(t_max / dt))
    rho, v = start.copy(), np.zeros(2)
    path, ref_path, u_log, h_log = [], [], [], []
    statuses = []
    centers, radii = c[None, :], np.array([R])
    zeros = np.zeros((horizon, 2))
    for i in range(n + 1):
        t = i * dt
        ref_p, ref_v = reference.sample(t + lead)
        sol = problem.solve(model, rho, v, ref_p, ref_v, zeros, centers, radii, None)
        statuses.append(int(sol.status))
        u = k * (ref_p[0] - rho) + d * (ref_v[0] - v) + sol.correction
        path.append(rho.copy())
        ref_path.append(ref_p[0].copy())
        u_log.append(u.copy())
        h_log.append(float(np.linalg.norm(rho - c) - R))
        if i == n:
            break
        rho = rho + v * dt + 0.5 * u * dt * dt
        v = v + u * dt
    path_a, ref_a, h_a, u_a = np.array(path), np.array(ref_path), np.array(h_log), np.array(u_log)
    every = max(1, int(round(0.1 / dt)))
    dev = np.linalg.norm(path_a - ref_a, axis=1)
    return ScenarioOutcome(
        metrics={
            "min_h": float(h_a.min()),
            "max_deviation": float(dev.max()),
            "final_error": float(dev[-1]),
            "max_input": float(np.max(np.linalg.norm(u_a, axis=1))),
            "qp_solved_fraction": float(np.mean(np.array(statuses) == int(QpStatus.SOLVED))),
            "path": path_a[::every].round(4).tolist(),
            "reference_path": ref_a[::every].round(4).tolist(),
            "input": u_a[::every].round(4).tolist(),
            "control_period": dt,
        },
        sim_duration=t_max,
        extra={"model_only": True},  # the point mass of Sec. 5, no robot plant
    )

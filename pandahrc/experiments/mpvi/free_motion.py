"""Paper VI Sec. 6.2-6.3: free-motion obstacle avoidance, MPVI vs the 1-step SCBF baseline.

The reference is the ramp of Eq. 74 past one obstacle sphere; per ``gamma`` in ``gammas`` MPVI,
the 1-step baseline of Paper IV (Eq. 47, realized as configured) and the other realization run
on the one closed loop (:func:`~pandahrc.experiments.mpvi.run.run_mpvi`); the reference impedance
path ``rho_un`` is the same loop without obstacles. MAE is Eq. 75 with the Euclidean norm of the
position error to ``rho_un``, over ``N = f t_max`` samples.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pandahrc.experiments.mpvi.run import (
    PROTECTION_KEYS,
    MpviRun,
    combined,
    mpvi_parameters,
    obstacle_spheres,
    other_realization,
    run_mpvi,
    run_summary,
    runs_through_nodes,
    scene_without,
    stats,
    vec,
)
from pandahrc.mpvi.barrier import safety_radius
from pandahrc.mpvi.problem import QpStatus
from pandahrc.mpvi.reference import PathReference
from pandahrc.scenarios.context import ScenarioContext, ScenarioOutcome
from pandahrc.scenarios.loader import ScenarioError


def free_motion(ctx: ScenarioContext) -> ScenarioOutcome:
    """Free-motion avoidance (Paper VI Sec. 6.2-6.3): MPVI vs the 1-step baseline, gamma sweep."""
    start = vec(ctx.get("start"), 3, "start")
    end = start + vec(ctx.get("displacement"), 3, "displacement")
    t_max = float(ctx.get("duration", 10.0))
    sim_time = t_max + float(ctx.get("settle", 0.0))
    obstacles = obstacle_spheres(ctx)
    base = mpvi_parameters(ctx)
    gammas = [float(g) for g in ctx.get("gammas", [base.gamma])]
    headline = float(ctx.get("headline_gamma", base.gamma))
    risk = float(ctx.get("risk_margin", 0.01))
    n_eval = int(round(t_max * 1000))
    reference = PathReference.linear_ramp(start, end, t_max)
    # rho_un: the same loop without obstacles (the reference impedance behaviour), and without the
    # scene objects among them: its path passes through them
    free_scene = scene_without(ctx, [o.name for o in obstacles])
    unperturbed = run_mpvi(ctx, base.with_changes(obstacles=()), reference, sim_time, start, scene=free_scene)
    digests = [unperturbed.digest]
    rho_un = unperturbed.position

    def mae(run: MpviRun) -> float:
        return float(np.mean(np.linalg.norm(run.position[:n_eval] - rho_un[:n_eval], axis=1)))

    R = np.array([safety_radius(o, base.safety_distance) for o in obstacles])
    centers = np.array([o.center for o in obstacles]).reshape(-1, 3)
    dist = np.min(np.linalg.norm(rho_un[:n_eval, None, :] - centers[None], axis=2) - R[None], axis=1)
    bound = float(np.mean(np.maximum(0.0, -dist)))  # pointwise distance of rho_un to the safe set
    per_gamma: dict[str, Any] = {}
    step_times, mpvi_step_active, step_cpu_times, law_times = [], [], [], []
    min_h = min_h_all = math.inf  # MPVI's over every gamma; every controller's
    for g in gammas:
        p = base.with_changes(obstacles=obstacles, gamma=g)
        mpvi = run_mpvi(ctx, p, reference, sim_time, start)
        one = run_mpvi(ctx, p, reference, sim_time, start, mode="one_step")
        other = p.with_changes(baseline_realization=other_realization(p.baseline_realization))
        alt = run_mpvi(ctx, other, reference, sim_time, start, mode="one_step")
        digests += [mpvi.digest, one.digest, alt.digest]
        m_mpvi, m_one, m_alt = mae(mpvi), mae(one), mae(alt)
        per_gamma[f"{g:g}"] = {
            "mae_mpvi": m_mpvi,
            "mae_baseline": m_one,
            "mae_reduction": 1.0 - m_mpvi / m_one if m_one > 0 else None,
            f"mae_baseline_{other.baseline_realization}": m_alt,
            f"mae_reduction_vs_{other.baseline_realization}": 1.0 - m_mpvi / m_alt if m_alt > 0 else None,
            "mpvi": run_summary(mpvi, risk, n_eval),
            "baseline": run_summary(one, risk, n_eval),
            f"baseline_{other.baseline_realization}": run_summary(alt, risk, n_eval),
        }
        min_h_all = min(min_h_all, float(alt.h.min()), float(one.h.min()))
        step_times.append(mpvi.step_time)
        step_cpu_times.append(mpvi.step_cpu_time)
        law_times.append(mpvi.law_time)
        mpvi_step_active.append(mpvi.step_time[mpvi.status == int(QpStatus.SOLVED)])
        min_h = min(min_h, float(mpvi.h.min()))
    key = f"{headline:g}"
    if key not in per_gamma:
        raise ScenarioError(f"headline_gamma {headline} is not in gammas {gammas}")
    head = per_gamma[key]
    z3_params = base.with_changes(obstacles=obstacles, gamma=headline, baseline_exponent=3)
    z3 = run_mpvi(ctx, z3_params, reference, sim_time, start, mode="one_step")
    digests.append(z3.digest)
    all_steps = np.concatenate(step_times)
    active = np.concatenate(mpvi_step_active)
    cpu_med, cpu_p99 = stats(np.concatenate(step_cpu_times))
    law_med, law_p99 = stats(np.concatenate(law_times))
    med, p99 = stats(all_steps)
    amed, ap99 = stats(active)
    dmed, dp99 = stats(unperturbed.dynamics_time)
    alt_name = other_realization(base.baseline_realization)
    metrics = {
        "gamma": headline,
        "baseline_realization": base.baseline_realization,
        "reference_velocity_feedforward": base.reference_velocity_feedforward,
        "mae_mpvi": head["mae_mpvi"],
        "mae_baseline": head["mae_baseline"],
        "mae_reduction": head["mae_reduction"],
        f"mae_baseline_{alt_name}": head[f"mae_baseline_{alt_name}"],
        f"mae_reduction_vs_{alt_name}": head[f"mae_reduction_vs_{alt_name}"],
        f"min_h_baseline_{alt_name}": head[f"baseline_{alt_name}"]["min_h"],
        "mae_lower_bound": bound,
        "mae_reduction_bound": 1.0 - bound / head["mae_baseline"] if head["mae_baseline"] > 0 else None,
        "mae_baseline_z3": mae(z3),
        "mae_reduction_vs_z3": 1.0 - head["mae_mpvi"] / mae(z3),
        "min_h": min_h,  # MPVI, every gamma (the baselines: min_h_baseline*, min_h_all_controllers)
        "min_h_all_controllers": min(min_h, min_h_all, float(z3.h.min())),
        "min_h_mpvi": head["mpvi"]["min_h"],
        "min_h_baseline": head["baseline"]["min_h"],
        "time_at_risk_mpvi": head["mpvi"]["time_at_risk"],
        "time_at_risk_baseline": head["baseline"]["time_at_risk"],
        "risk_margin": risk,
        "step_time_median": med,
        "step_time_p99": p99,
        "step_cpu_time_median": cpu_med,  # thread CPU time: the step's own cost, without preemption
        "step_cpu_time_p99": cpu_p99,
        "law_time_median": law_med,  # model update, condensing, QP only (the torque shell excluded)
        "law_time_p99": law_p99,
        "step_time_active_median": amed,
        "step_time_active_p99": ap99,
        "active_fraction": float(active.size / all_steps.size),
        "dynamics_time_median": dmed,
        "dynamics_time_p99": dp99,
        **{k: head["mpvi"][k] for k in PROTECTION_KEYS},  # MPVI at the headline gamma (per_gamma: all)
        "safety_passed_every_gamma": all(r["mpvi"]["safety_passed"] for r in per_gamma.values()),
        "baseline_safety_passed": head["baseline"]["safety_passed"],
        "baseline_contact_time": head["baseline"]["contact_time"],
        "per_gamma": per_gamma,
    }
    return ScenarioOutcome(
        metrics=metrics, sim_duration=sim_time * (2 + 3 * len(gammas)), digest=combined(digests)
    )


runs_through_nodes(free_motion, default_via="direct")  # 11 runs of 10 s: the campaign's own default

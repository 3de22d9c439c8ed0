"""Paper VI Sec. 6.5: the guidance force of Eq. 79 pushes the EE through the obstacle's side.

``f_s = -A sin(2 pi (t - t_on) / T)`` along ``force.direction`` at the TCP (a scripted input on
the one closed loop) while the reference descends through the obstacle; MPVI and the 1-step
baseline (both realizations): past the obstacle or not, final distance, min h; and the three
force predictors of Sec. 6.4 on the MPVI run's estimate stream.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pandahrc.experiments.mpvi.force_metrics import (
    force_prediction_mae,
    linear_mae_by_gain,
    predictor_slopes,
)
from pandahrc.experiments.mpvi.run import (
    PROTECTION_KEYS,
    TcpForce,
    combined,
    mpvi_parameters,
    obstacle_spheres,
    other_realization,
    run_mpvi,
    run_summary,
    runs_through_nodes,
    unit,
    vec,
)
from pandahrc.mpvi.barrier import safety_radius
from pandahrc.mpvi.reference import PathReference
from pandahrc.scenarios.context import ScenarioContext, ScenarioOutcome
from pandahrc.scenarios.loader import ScenarioError


def guidance(ctx: ScenarioContext) -> ScenarioOutcome:
    """Sinusoidal guidance force (Eq. 79) along -z with the obstacle on the path (Sec. 6.5)."""
    start = vec(ctx.get("start"), 3, "start")
    end = vec(ctx.get("end"), 3, "end")
    t_max = float(ctx.get("duration", 10.0))
    sim_time = t_max + float(ctx.get("settle", 2.0))
    obstacles = obstacle_spheres(ctx)
    if len(obstacles) != 1:
        raise ScenarioError("mpvi_guidance needs exactly one obstacle")
    params = mpvi_parameters(ctx).with_changes(obstacles=obstacles)
    force_spec = dict(ctx.get("force") or {})
    amp = float(force_spec.get("amplitude", 30.0))
    period = float(force_spec.get("period", 3.0))
    t_on, t_off = float(force_spec.get("start", 2.0)), float(force_spec.get("end", 3.5))
    direction = unit(force_spec.get("direction", [0.0, 0.0, -1.0]), "force.direction")
    if not (math.isfinite(period) and period > 0.0 and math.isfinite(amp) and t_off >= t_on):
        raise ScenarioError(
            f"force: period must be > 0 s, amplitude finite and end >= start, got {force_spec}"
        )
    reference = PathReference.linear_ramp(start, end, t_max)
    R = safety_radius(obstacles[0], params.safety_distance)
    c = obstacles[0].center
    path_dir = (end - start) / np.linalg.norm(end - start)

    def push(t: float) -> np.ndarray:
        f = amp * math.sin(2.0 * math.pi / period * (t - t_on)) if t_on <= t <= t_off else 0.0
        return f * direction  # Eq. 79: f_s along -z

    results: dict[str, Any] = {}
    runs = {}
    alt_name = other_realization(params.baseline_realization)
    alt_params = params.with_changes(baseline_realization=alt_name)
    digests = []
    for name, p, mode in (
        ("mpvi", params, "mpvi"),
        ("baseline", params, "one_step"),
        (f"baseline_{alt_name}", alt_params, "one_step"),
    ):
        run = run_mpvi(ctx, p, reference, sim_time, start, mode, person=TcpForce(push))
        runs[name] = run
        digests.append(run.digest)
        progress = (run.position - c) @ path_dir  # along the path, from the obstacle centre
        beyond = np.nonzero(progress > R)[0]
        speed = np.linalg.norm(np.diff(run.position, axis=0, prepend=run.position[:1]), axis=1) * 1000.0
        stuck = (run.h < 0.01) & (speed < 0.005)  # within 1 cm of the sphere, slower than 5 mm/s
        final_ref, _ = reference.at(run.t[-1])
        summary = run_summary(run, 0.01, int(round(t_max * 1000)))
        summary.update(
            {
                "passed": bool(beyond.size > 0 and progress[-1] > R),
                "time_past_obstacle": float(run.t[beyond[0]]) if beyond.size else None,
                "final_distance_to_reference": float(np.linalg.norm(run.position[-1] - final_ref)),
                "time_near_obstacle": float(np.sum(run.h < 0.01) * 1e-3),
                "time_stuck_near_obstacle": float(np.sum(stuck) * 1e-3),
            }
        )
        results[name] = summary
    # Sec. 6.4 on the Eq. 79 force: the three predictors on the MPVI run's estimate stream
    run = runs["mpvi"]
    slopes = predictor_slopes(run, params.slope_samples, params.slope_sample_period)
    window = (run.t >= t_on) & (run.t <= t_off)
    mae_all = force_prediction_mae(
        run.t, run.force_estimate, slopes, run.force_estimate, params.step, params.horizon
    )
    mae_event = force_prediction_mae(
        run.t, run.force_estimate, slopes, run.force_estimate, params.step, params.horizon, window
    )
    metrics = {
        "mpvi_passed": results["mpvi"]["passed"],
        "baseline_passed": results["baseline"]["passed"],
        "baseline_realization": params.baseline_realization,
        f"baseline_{alt_name}_passed": results[f"baseline_{alt_name}"]["passed"],
        f"min_h_baseline_{alt_name}": results[f"baseline_{alt_name}"]["min_h"],
        "final_distance_mpvi": results["mpvi"]["final_distance_to_reference"],
        "final_distance_baseline": results["baseline"]["final_distance_to_reference"],
        "time_past_obstacle_mpvi": results["mpvi"]["time_past_obstacle"],
        "time_past_obstacle_baseline": results["baseline"]["time_past_obstacle"],
        "min_h": results["mpvi"]["min_h"],  # MPVI (the baselines: min_h_baseline*)
        "min_h_all_controllers": min(r["min_h"] for r in results.values()),
        "min_h_mpvi": results["mpvi"]["min_h"],
        "min_h_baseline": results["baseline"]["min_h"],
        "step_time_median": results["mpvi"]["step_time_median"],
        "step_time_p99": results["mpvi"]["step_time_p99"],
        "step_cpu_time_median": results["mpvi"]["step_cpu_time_median"],
        "step_cpu_time_p99": results["mpvi"]["step_cpu_time_p99"],
        "law_time_median": results["mpvi"]["law_time_median"],
        "law_time_p99": results["mpvi"]["law_time_p99"],
        **{k: results["mpvi"][k] for k in PROTECTION_KEYS},  # MPVI (the baselines: under their names)
        "baseline_safety_passed": results["baseline"]["safety_passed"],
        "baseline_contact_time": results["baseline"]["contact_time"],
        "mpvi": results["mpvi"],
        "baseline": results["baseline"],
        f"baseline_{alt_name}": results[f"baseline_{alt_name}"],
        "peak_applied_force": float(np.max(np.linalg.norm(runs["mpvi"].force_applied, axis=1))),
        "force_mae_zero": float(np.mean(mae_all["zero"])),
        "force_mae_constant": float(np.mean(mae_all["constant"])),
        "force_mae_linear": float(np.mean(mae_all["linear"])),
        "force_mae_event": {m: float(np.mean(v)) for m, v in mae_event.items()},
        "force_mae_event_per_step": mae_event,
        "linear_beats_constant": bool(np.mean(mae_all["linear"]) < np.mean(mae_all["constant"])),
        "force_mae_linear_by_slope_gain": linear_mae_by_gain(
            run.t, run.force_estimate, slopes, run.force_estimate, params.step, params.horizon
        ),
        "linear_better_steps": [
            j + 1
            for j, (lin, con) in enumerate(zip(mae_event["linear"], mae_event["constant"], strict=True))
            if lin < con
        ],
    }
    return ScenarioOutcome(metrics=metrics, sim_duration=3 * sim_time, digest=combined(digests))


runs_through_nodes(guidance)

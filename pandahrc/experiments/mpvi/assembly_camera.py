"""Paper VI Sec. 6.6: an operator guides the peg toward a hole past a camera (D_s = 0.2 m).

The operator (:class:`pandahrc.operator.HumanOperator`, hand at the TCP) is a scripted input on
the one closed loop (:class:`GuidingHand`) while the task reference ramps ``start -> end``; MPVI
keeps the peg out of the camera's safety sphere. Metrics: min h, Eq. 78 over the horizon for
the zero, constant, linear and jerk models, the first correction, the distance to the hole.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pandahrc.experiments.mpvi.force_metrics import (
    better,
    force_prediction_mae,
    linear_mae_by_gain,
    prediction_report,
    slopes_of_models,
)
from pandahrc.experiments.mpvi.run import (
    PROTECTION_KEYS,
    TIMING_DETAIL,
    mpvi_parameters,
    obstacle_spheres,
    operator_profile,
    run_mpvi,
    run_summary,
    runs_through_nodes,
    vec,
)
from pandahrc.model.description import HAND_TO_TCP
from pandahrc.model.dynamics import RobotModel
from pandahrc.mpvi.reference import PathReference
from pandahrc.operator import HumanOperator, body_pose
from pandahrc.scenarios.context import ScenarioContext, ScenarioOutcome


class GuidingHand:
    """The operator's hand as an input stage: engaged toward ``hole`` at ``engage_time``,
    released at ``release_time`` (None: never)."""

    body = "panda_hand"

    def __init__(
        self,
        operator: HumanOperator,
        hole: np.ndarray,
        engage_time: float,
        release_time: float | None,
        model: RobotModel | None = None,
    ) -> None:
        self.operator = operator
        self.hole = hole
        self.engage_time, self.release_time = engage_time, release_time
        self.model = model or RobotModel()
        self._engaged = self._released = False

    def step(self, inputs: Any) -> Any:
        from pandahrc.stages.human_operator import AppliedWrench

        t = inputs.stamp_ns * 1e-9
        op = self.operator
        if not self._engaged and t >= self.engage_time:
            op.engage(t, intent_position=self.hole)
            self._engaged = True
        if self.release_time is not None and not self._released and t >= self.release_time:
            op.release(t)
            self._released = True
        force, torque = op.wrench(t, None, body_pose(self.model, inputs.q, inputs.dq, op.body))
        return AppliedWrench(inputs.stamp_ns, op.body, np.concatenate([force, torque]), float(op.last.grip))


def assembly_camera(ctx: ScenarioContext) -> ScenarioOutcome:
    """A simulated operator guides the peg toward a hole past a camera (D_s = 0.2 m), Sec. 6.6.

    The operator is :class:`pandahrc.operator.HumanOperator` (``operator.profile``, with
    ``operator.overrides`` of its ranges), holding the hand at the TCP and moving it to ``hole``
    (engaged at ``engage_time``, released at ``release_time``); the reference is the task's ramp
    ``start -> end``.
    """
    start = vec(ctx.get("start"), 3, "start")
    end = vec(ctx.get("end"), 3, "end")
    hole = vec(ctx.get("hole"), 3, "hole")
    t_max = float(ctx.get("duration", 10.0))
    sim_time = t_max + float(ctx.get("settle", 0.0))
    obstacles = obstacle_spheres(ctx)
    params = mpvi_parameters(ctx).with_changes(obstacles=obstacles)
    op_spec = dict(ctx.get("operator") or {})
    profile = operator_profile(op_spec)
    t_engage = float(op_spec.get("engage_time", 0.5))
    t_release = op_spec.get("release_time")
    reference = PathReference.linear_ramp(start, end, t_max)
    operator = HumanOperator(
        profile,
        np.random.default_rng(int(ctx.seed)),
        body="panda_hand",
        point_in_body=[0.0, 0.0, HAND_TO_TCP],
    )
    hand = GuidingHand(operator, hole, t_engage, None if t_release is None else float(t_release))
    run = run_mpvi(ctx, params, reference, sim_time, start, person=hand, record_motion=True)
    n_eval = int(round(t_max * 1000))
    summary = run_summary(run, 0.01, n_eval)
    # the three predictors on the same estimate stream (the law ran params.predictor)
    model_slopes = slopes_of_models(run, params)
    slopes = model_slopes["linear"]
    mae = prediction_report(run, model_slopes, params.step, params.horizon, None, None)
    mae_gt = force_prediction_mae(
        run.t, run.force_estimate, slopes, run.force_applied, params.step, params.horizon
    )
    active = np.nonzero(np.linalg.norm(run.correction, axis=1) > 0.1)[0]
    onset = None
    if active.size:
        k0 = int(active[0])
        leads = params.step * np.arange(1, params.horizon + 1)
        idx = k0 + np.round(leads * 1000).astype(int)
        idx = idx[idx < run.t.size]
        pred = run.force_estimate[k0] + slopes[k0] * leads[: idx.size, None]
        onset = {
            "time": float(run.t[k0]),
            "linear_mae_over_horizon": float(np.mean(np.linalg.norm(pred - run.force_estimate[idx], axis=1))),
        }
    final_distance_to_hole = float(np.linalg.norm(run.position[-1] - hole))
    metrics = {
        "min_h": summary["min_h"],
        "force_mae_zero": float(np.mean(mae["zero"])),
        "force_mae_constant": float(np.mean(mae["constant"])),
        "force_mae_linear": float(np.mean(mae["linear"])),
        "force_mae_jerk": float(np.mean(mae["jerk"])),
        "linear_beats_constant": bool(np.mean(mae["linear"]) < np.mean(mae["constant"])),
        "linear_better_steps": better(mae["linear"], mae["constant"]),
        "force_mae_linear_by_slope_gain": linear_mae_by_gain(
            run.t, run.force_estimate, slopes, run.force_estimate, params.step, params.horizon
        ),
        "force_mae_per_step": mae,
        "force_mae_per_step_vs_applied": mae_gt,
        "first_correction": onset,
        "final_distance_to_hole": final_distance_to_hole,
        "closest_distance_to_hole": float(np.min(np.linalg.norm(run.position - hole, axis=1))),
        "peak_operator_force": float(np.max(np.linalg.norm(run.force_applied, axis=1))),
        "time_modified": summary["time_modified"],
        "step_time_median": summary["step_time_median"],
        "step_time_p99": summary["step_time_p99"],
        **{k: summary[k] for k in TIMING_DETAIL},
        **{k: summary[k] for k in PROTECTION_KEYS},
        "fallbacks": summary["fallbacks"],
        "robot_errors": summary["robot_errors"],
        "predictor_used": params.predictor,
        "slope_sample_period": params.slope_sample_period,
    }
    return ScenarioOutcome(metrics=metrics, sim_duration=sim_time, digest=run.digest)


runs_through_nodes(assembly_camera)

"""Paper VI Sec. 6.4 (Figs. 9-10): the human-force prediction while an operator pulls the robot
off its nominal path.

The operator (:class:`pandahrc.operator.HumanOperator`, hand at the TCP) is a scripted input on
the one closed loop (:class:`PullingHand`); MPVI runs with its defaults on the Sec. 6.2 ramp and
obstacle; Eq. 78 is evaluated offline per lead on the run's estimate stream
(:mod:`pandahrc.experiments.mpvi.force_metrics`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pandahrc.experiments.mpvi.force_metrics import (
    SLOPE_GAINS,
    better,
    force_prediction_mae,
    lead_means,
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
    unit,
    vec,
)
from pandahrc.model.description import HAND_TO_TCP
from pandahrc.model.dynamics import RobotModel
from pandahrc.mpvi.reference import PathReference
from pandahrc.operator import HumanOperator, body_pose
from pandahrc.scenarios.context import ScenarioContext, ScenarioOutcome
from pandahrc.scenarios.loader import ScenarioError


class PullingHand:
    """The operator's hand as an input stage: at ``engage_time`` it decides to hold the TCP
    ``offset`` away from the nominal path (the hand follows the reference,
    ``engage(displacement=..., nominal=...)``, so the force grows with the displacement through
    the robot's impedance K), at ``return_time`` to bring it back (None: never), at
    ``release_time`` to let go (None: never)."""

    body = "panda_hand"

    def __init__(
        self,
        operator: HumanOperator,
        reference: PathReference,
        offset: np.ndarray,
        engage_time: float,
        return_time: float | None,
        release_time: float | None,
        model: RobotModel | None = None,
    ) -> None:
        self.operator = operator
        self.reference = reference
        self.offset = offset
        self.times = (engage_time, return_time, release_time)
        self.model = model or RobotModel()
        self._done: set[str] = set()
        self._anchor: dict[str, np.ndarray] = {}

    def _nominal(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        # where the TCP would be without the person: where it was at the grip onset, moved on by the
        # reference since then (no jump at the onset from the impedance lag D v / K or an avoidance)
        p, v = self.reference.at(t)
        return self._anchor["x"] + p - self._anchor["p"], v

    def step(self, inputs: Any) -> Any:
        from pandahrc.stages.human_operator import AppliedWrench

        t = inputs.stamp_ns * 1e-9
        op, done = self.operator, self._done
        t_engage, t_return, t_release = self.times
        if "engage" not in done and t >= t_engage:
            op.engage(t, displacement=self.offset, nominal=self._nominal)
            done.add("engage")
        if "x" not in self._anchor and op.grip_onset is not None and t >= op.grip_onset - 1e-9:
            lag = op.draw.tracking_lag if op.draw is not None else 0.0
            self._anchor["x"] = self.model.compute(inputs.q, inputs.dq).position.copy()  # the grip point
            self._anchor["p"] = self.reference.at(t - lag)[0]
        if t_return is not None and "return" not in done and t >= float(t_return):
            op.engage(t, displacement=np.zeros(3), nominal=self._nominal)
            done.add("return")
        if t_release is not None and "release" not in done and t >= float(t_release):
            op.release(t)
            done.add("release")
        force, torque = op.wrench(t, None, body_pose(self.model, inputs.q, inputs.dq, op.body))
        return AppliedWrench(inputs.stamp_ns, op.body, np.concatenate([force, torque]), float(op.last.grip))


def force_prediction(ctx: ScenarioContext) -> ScenarioOutcome:
    """External-force prediction while an operator pulls the robot off its nominal path (Sec. 6.4).

    The reference is the Sec. 6.2 ramp (Eq. 74, ``start -> start + displacement`` over ``t_max``)
    with its obstacle; the MPVI law runs with its defaults. A simulated operator
    (:class:`pandahrc.operator.HumanOperator`, hand at the TCP) decides at ``pull.engage_time`` to
    hold the TCP ``pull.distance`` along ``pull.direction`` away from the nominal path (its hand
    follows the reference, ``engage(displacement=..., nominal=reference)``, so the force grows with
    the displacement through the robot's impedance K), at ``pull.return_time`` to bring it back to
    the path (``null``: no return) and at ``pull.release_time`` to let go. Eq. 78 per lead j = 1..h_p
    for the zero / constant / linear models (and the ``jerk`` reading of Eq. 77), along the pull
    axis (Fig. 9) and as the Euclidean norm, over the ``N = f t_max`` prediction times.
    """
    start = vec(ctx.get("start"), 3, "start")
    end = start + vec(ctx.get("displacement"), 3, "displacement")
    t_max = float(ctx.get("duration", 10.0))
    obstacles = obstacle_spheres(ctx)
    params = mpvi_parameters(ctx).with_changes(obstacles=obstacles)
    sim_time = t_max + float(ctx.get("settle", params.horizon * params.step))
    profile = operator_profile(dict(ctx.get("operator") or {}))
    pull = dict(ctx.get("pull") or {})
    direction = unit(pull.get("direction", [0.0, 0.0, -1.0]), "pull.direction")
    distance = float(pull.get("distance", 0.2))
    if not (math.isfinite(distance) and distance >= 0.0):
        raise ScenarioError(f"pull.distance must be a finite distance >= 0 m, got {distance}")
    t_engage = float(pull.get("engage_time", 6.0))
    t_return = pull.get("return_time", 6.75)
    t_release = pull.get("release_time", 7.5)
    axis_spec = pull.get("axis", int(np.argmax(np.abs(direction))))
    axis = int(axis_spec)
    reference = PathReference.linear_ramp(start, end, t_max)
    operator = HumanOperator(
        profile,
        np.random.default_rng(int(ctx.seed)),
        body="panda_hand",
        point_in_body=[0.0, 0.0, HAND_TO_TCP],
    )
    hand = PullingHand(operator, reference, direction * distance, t_engage, t_return, t_release)
    run = run_mpvi(ctx, params, reference, sim_time, start, person=hand, record_motion=True)
    n_eval = int(round(t_max * 1000))
    summary = run_summary(run, 0.01, n_eval)
    slopes = slopes_of_models(run, params)
    # the controller ran params.predictor on the same stream: with "linear" its r_k is the offline one
    same_as_law = bool(np.allclose(slopes["linear"], run.slope)) if params.predictor == "linear" else None
    window = run.t < t_max - 1e-9  # k = 0..N-1, N = f t_max (Eq. 78)
    h, T = params.horizon, params.step
    per_step = prediction_report(run, slopes, T, h, window, axis)
    per_step_norm = prediction_report(run, slopes, T, h, window, None)
    per_step_applied = prediction_report(run, slopes, T, h, window, axis, run.force_applied)
    grip_on = operator.grip_onset if operator.grip_onset is not None else t_engage
    grip_off = operator.release_end if operator.release_end is not None else t_max
    event = window & (run.t >= grip_on) & (run.t <= grip_off)
    per_step_event = prediction_report(run, slopes, T, h, event, axis)
    means = lead_means(per_step)
    ref_p, _ = reference.sample(run.t)
    offset = (run.position - ref_p) @ direction
    pulled = run.force_estimate @ direction
    peak_k = int(np.argmax(pulled))
    rising = pulled[: peak_k + 1]
    below10 = np.nonzero(rising < 0.1 * pulled[peak_k])[0]
    below90 = np.nonzero(rising < 0.9 * pulled[peak_k])[0]
    rise_time = (
        float(run.t[below90[-1] + 1] - run.t[below10[-1] + 1]) if below10.size and below90.size else None
    )
    metrics = {
        "min_h": summary["min_h"],
        "axis": axis,
        "force_mae_zero": means["zero"],
        "force_mae_constant": means["constant"],
        "force_mae_linear": means["linear"],
        "force_mae_jerk": means["jerk"],
        "linear_beats_constant": bool(means["linear"] < means["constant"]),
        "jerk_beats_constant": bool(means["jerk"] < means["constant"]),
        "linear_better_steps": better(per_step["linear"], per_step["constant"]),
        "zero_better_than_constant_steps": better(per_step["zero"], per_step["constant"]),
        "force_mae_per_step": per_step,
        "force_mae_norm": lead_means(per_step_norm),
        "linear_beats_constant_norm": bool(
            np.mean(per_step_norm["linear"]) < np.mean(per_step_norm["constant"])
        ),
        "force_mae_per_step_norm": per_step_norm,
        "force_mae_vs_applied": lead_means(per_step_applied),
        "force_mae_event": lead_means(per_step_event),
        "force_mae_per_step_event": per_step_event,
        "event_window": [float(grip_on), float(grip_off)],
        "force_mae_linear_by_slope_gain": {
            f"{c:g}": float(
                np.mean(
                    force_prediction_mae(
                        run.t, run.force_estimate, slopes["linear"], run.force_estimate, T, h, window, c, axis
                    )["linear"]
                )
            )
            for c in SLOPE_GAINS
        },
        "peak_pull_force": float(np.max(pulled)),
        "pull_force_rise_time": rise_time,  # 10 % -> 90 % of the peak (Eq. 79's half sine: 0.49 s)
        "peak_operator_force": float(np.max(np.linalg.norm(run.force_applied, axis=1))),
        "operator_force_max": float(profile.force_max),
        "force_capped_time": float(
            np.sum(np.linalg.norm(run.force_applied, axis=1) >= profile.force_max - 1e-6) * 1e-3
        ),
        "peak_offset_from_reference": float(np.max(offset)),
        "effective_mass_median": float(np.median(run.mass[:, axis, axis])) if run.mass is not None else None,
        "time_modified": summary["time_modified"],
        "time_modified_during_pull": float(
            np.sum(event & (np.linalg.norm(run.correction, axis=1) > 0.1)) * 1e-3
        ),
        "step_time_median": summary["step_time_median"],
        "step_time_p99": summary["step_time_p99"],
        **{k: summary[k] for k in TIMING_DETAIL},
        **{k: summary[k] for k in PROTECTION_KEYS},
        "fallbacks": summary["fallbacks"],
        "robot_errors": summary["robot_errors"],
        "predictor_used": params.predictor,
        "slope_sample_period": params.slope_sample_period,
        "offline_linear_matches_law": same_as_law,
        "operator_profile": profile.name,
        "pull_distance": distance,
    }
    return ScenarioOutcome(metrics=metrics, sim_duration=sim_time, digest=run.digest)


runs_through_nodes(force_prediction)

"""Paper I's guidance experiments: friction dispersion in lead-through (Exp. 4), the force to start
a correction."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pandahrc.experiments.stiction.common import (
    DEFAULT_PAIRS,
    TRAJECTORY_DEFAULTS,
    LimitMonitor,
    combined_digest,
    controller_values,
    mean_std,
    progress_bar,
    ratio_or_nan,
    scenario_params,
    sensing_profile,
    solve_time_stats,
)
from pandahrc.experiments.stiction.hand_guidance import (
    CorrectionPush,
    CorrectionPushSettings,
    HandGuidance,
    HandGuidanceSettings,
    rotation_vector,
)
from pandahrc.experiments.stiction.motion import run_motion
from pandahrc.model.dynamics import RobotModel
from pandahrc.plant.scene import build_scene
from pandahrc.ros import topics
from pandahrc.ros.conventions import libfranka_sign
from pandahrc.scenarios.context import ScenarioContext, ScenarioOutcome
from pandahrc.stiction.friction_estimate import (
    FrictionEstimateSettings,
    FrictionEstimator,
    spread_by_velocity,
)


# -- Exp. 4 ----------------------------------------------------------------------------------
def _operator_available() -> bool:
    try:
        import pandahrc.operator  # noqa: F401
    except ImportError:
        return False
    return True


class _Guide:
    """The simulated person of Exp. 4, a stage answering every state with the hand's wrench:
    :class:`pandahrc.operator.HumanOperator` when available.

    The operator holds ``panda_hand`` at a seeded grip point and moves it to a new seeded place
    (within ``amplitude`` of the start, per axis) every ``retarget_period`` s; the gripping hand
    also resists twisting the handle (``grip_rotational_stiffness`` / ``_damping`` times the
    operator's grip level: the operator model itself only pushes). Without
    :mod:`pandahrc.operator`, :class:`HandGuidance` (a seeded smooth hand target) stands in.
    """

    body = "panda_hand"

    def __init__(
        self, p: dict[str, Any], mj_model: Any, model: RobotModel, seed: int, q0: np.ndarray
    ) -> None:
        self.model = model
        self.rng = np.random.default_rng(seed)
        self.amplitude = np.asarray(p["amplitude"], dtype=float)
        self.period = float(p["retarget_period"])
        self.kind = "hand_guidance (fallback)"
        dq0 = np.zeros(7)
        self.op: Any = None
        if p["operator"] == "human" and _operator_available():
            from pandahrc.operator import HumanOperator, grip_point, load_profiles

            profile = load_profiles()[str(p["operator_profile"])]
            point = grip_point(mj_model, "panda_hand", self.rng)
            self.op = HumanOperator(profile, self.rng, body="panda_hand", point_in_body=point)
            self.kind = f"pandahrc.operator.HumanOperator ({p['operator_profile']})"
            from pandahrc.operator import body_pose

            pose0 = body_pose(model, q0, dq0, "panda_hand")
            self.origin = pose0.point(point)[0]
            self.R0 = pose0.rotation
            self.grip_stiffness = float(p["grip_rotational_stiffness"])
            self.grip_damping = float(p["grip_rotational_damping"])
            self._next = 0.0
        else:
            self.hand = HandGuidance(
                model.ee_pose(q0)[0],
                model.ee_pose(q0)[1],
                seed=seed,
                settings=HandGuidanceSettings(**dict(p["hand"])),
            )

    def step(self, inputs: Any) -> Any:
        from pandahrc.stages.human_operator import AppliedWrench

        t, q, dq = inputs.stamp_ns * 1e-9, inputs.q, inputs.dq
        if self.op is not None:
            from pandahrc.operator import body_pose

            if t >= self._next - 1e-9:
                target = self.origin + self.rng.uniform(-1.0, 1.0, 3) * self.amplitude
                self.op.engage(t, intent_position=target)
                self._next = t + self.period
            pose = body_pose(self.model, q, dq, "panda_hand")
            force, torque = self.op.wrench(t, None, pose)
            # the hand grips the handle, so it also resists twisting it (the operator model pushes only)
            grip = self.op.last.grip
            torque = torque + grip * (
                self.grip_stiffness * rotation_vector(self.R0 @ pose.rotation.T)
                - self.grip_damping * pose.angular_velocity
            )
            return AppliedWrench(inputs.stamp_ns, "panda_hand", np.concatenate([force, torque]), grip)
        twist = self.model.jacobian(q) @ dq
        ee, R = self.model.ee_pose(q)
        f, tq = self.hand.wrench(t, ee, R, twist[:3], twist[3:])
        hand_origin, _ = self.model.frame_pose(q, "panda_hand")
        about = self.hand.wrench_about(f, tq, ee, hand_origin)
        return AppliedWrench(inputs.stamp_ns, "panda_hand", np.concatenate([f, about]), 1.0)


def stiction_friction_dispersion(ctx: ScenarioContext) -> ScenarioOutcome:
    """Exp. 4: lead-through under tau = tau_ext; Eq. 24 friction spread near zero velocity vs elsewhere."""
    p = scenario_params(
        ctx,
        {
            **TRAJECTORY_DEFAULTS,
            "q0": DEFAULT_PAIRS[0][0],
            "duration": 15.0,
            "joint": 3,
            "bin_width": 0.01,
            "velocity_range": 0.2,
            "min_bin_samples": 100,
            "skip": 1.0,
            "operator": "human",
            "operator_profile": "operator_1",
            "retarget_period": 1.5,
            "amplitude": [0.08, 0.12, 0.06],
            "grip_rotational_stiffness": 4.0,
            "grip_rotational_damping": 0.4,
            "hand": {},
        },
    )
    model = RobotModel()
    q0 = np.asarray(p["q0"], dtype=float)
    scene = ctx.get("scene", {}) or {}
    guide = _Guide(p, build_scene(scene).model, model, ctx.seed + 7, q0)
    controller = {**controller_values(p, "CL", 0.0), "manual_mode": "lead_through"}
    duration = float(p["duration"])
    j = int(p["joint"]) - 1
    run = run_motion(
        q0,
        ctx.seed,
        controller,
        duration,
        ctx.via,
        scene,
        ctx.transport,
        person=guide,
        series_topics=(
            topics.EXTERNAL_JOINT_TORQUES,
            topics.DESIRED_JOINT_STATES,
            topics.GT_FRICTION_TORQUES,
        ),
        sensing=sensing_profile(ctx),
    )
    plant = run.plant
    cfg = plant.config
    estimator = FrictionEstimator(model, FrictionEstimateSettings(cfg.observer_gain, cfg.observer_cutoff_hz))
    _, joints = run.series[topics.JOINT_STATES].arrays()
    _, tau_ext = run.series[topics.EXTERNAL_JOINT_TORQUES].arrays()
    _, desired = run.series[topics.DESIRED_JOINT_STATES].arrays()
    _, friction = run.series[topics.GT_FRICTION_TORQUES].arrays()
    n = len(run.command)
    dq_log = np.zeros(n)
    est_log = np.zeros(n)
    true_log = np.zeros(n)
    for k in range(n):  # the states after each step, as the cycles produced them
        q, dq = joints[k + 1, :7], joints[k + 1, 7:14]
        e = estimator.update(q, dq, libfranka_sign(tau_ext[k + 1]), desired[k + 1, 7:])
        dq_log[k] = dq[j]
        est_log[k] = e.tau_fric[j]
        # evaluation only: the residual friction the plant applied (truth + its compensation)
        true_log[k] = -(friction[k + 1, j] + plant.compensation.torque(dq)[j])
    q_all, dq_all = joints[1 : n + 1, :7], joints[1 : n + 1, 7:14]
    cmd, torque_mode = run.command, np.ones(n, dtype=bool)
    monitor = LimitMonitor()
    monitor.add(q_all, dq_all, cmd, torque_mode, bool(run.final.current_errors))
    k0 = int(float(p["skip"]) * 1000)
    binning = (float(p["bin_width"]), float(p["velocity_range"]), int(p["min_bin_samples"]))
    spread = spread_by_velocity(dq_log[k0:], est_log[k0:], *binning)
    truth = spread_by_velocity(dq_log[k0:], true_log[k0:], *binning)
    centres = 0.5 * (spread.edges[1:] + spread.edges[:-1])
    metrics = {
        "joint": j + 1,
        "near_zero_std": spread.near_zero,  # [Nm]
        "elsewhere_std": spread.elsewhere,  # [Nm]
        "ratio": spread.ratio,
        "bins": {
            "centre": centres.tolist(),
            "std": [None if not np.isfinite(x) else float(x) for x in spread.std],
            "count": spread.count.tolist(),
        },
        "near_zero_samples": int(spread.count[len(spread.count) // 2]),
        "estimate_rms_error": float(np.sqrt(np.mean((est_log[k0:] - true_log[k0:]) ** 2))),  # vs truth [Nm]
        "truth_near_zero_std": truth.near_zero,
        "truth_elsewhere_std": truth.elsewhere,
        "joint_velocity_range": [float(dq_log.min()), float(dq_log.max())],
        "operator_model": guide.kind,
        "paper": {"near_zero_std": 0.13, "elsewhere_std": 0.03},
        "limits": monitor.metrics(),
    }
    return ScenarioOutcome(metrics=metrics, sim_duration=float(p["duration"]), digest=run.digest)


stiction_friction_dispersion.runs_via = True  # type: ignore[attr-defined]


# -- guidance effort ---------------------------------------------------------------------------
class _Pusher:
    """The correcting hand of the guidance-effort experiment, a stage answering every state.

    From the first state at or after ``t_push`` it pushes the hand along the correction
    (:class:`CorrectionPush`, from the EE position of that state) until the push's end, and
    labels the states of that span cooperation (Algorithm 1 line 2, an ideal detection at the
    touch): each answer carries the label of the next state, as a classifier's message that
    arrives before it. ``forces`` keeps ``(state index, |F|)`` of every pushing state.
    """

    body = "panda_hand"

    def __init__(self, model: RobotModel, t_push: float, settings: CorrectionPushSettings) -> None:
        self.model, self.t_push, self.settings = model, t_push, settings
        self.push: CorrectionPush | None = None
        self.forces: list[tuple[int, float]] = []
        self._k = 0

    def _pushing(self, t: float) -> bool:
        if self.push is None:
            return t >= self.t_push - 1e-9
        return t < self.push.t_off - 1e-9

    def step(self, inputs: Any) -> Any:
        from pandahrc.contact.state_machine import ContactState
        from pandahrc.stages.human_operator import AppliedWrench

        t, k = inputs.stamp_ns * 1e-9, self._k
        self._k += 1
        f = np.zeros(3)
        if self._pushing(t):
            if self.push is None:
                self.push = CorrectionPush(t, inputs.ee_position, self.settings)
            v = (self.model.jacobian(inputs.q) @ inputs.dq)[:3]
            f = self.push.force(t, inputs.ee_position, v)
            self.forces.append((k, float(np.linalg.norm(f))))
        t_next = (inputs.stamp_ns + 1_000_000) * 1e-9
        label = ContactState.COOP if self._pushing(t_next) else ContactState.FREE
        return AppliedWrench(inputs.stamp_ns, self.body, np.concatenate([f, np.zeros(3)]), 1.0, int(label))


def stiction_guidance_effort(ctx: ScenarioContext) -> ScenarioOutcome:
    """The point of Paper I: the force needed to start a correction, with and without null-space motion.

    Each repetition runs the Exp. 3 trajectory (CL); at ``push_time`` (+- ``push_jitter``, seeded)
    the controller switches to lead-through (Algorithm 1 line 2; the switch is taken at the touch,
    as a manual/ideal detection) and a :class:`CorrectionPush` pushes the hand along
    ``direction``; the start force is the hand's force when the EE has moved ``start_distance``
    along it. After the hand lets go the controller re-plans and must still reach the goal at T_F.
    """
    p = scenario_params(
        ctx,
        {
            **TRAJECTORY_DEFAULTS,
            "q0": DEFAULT_PAIRS[0][0],
            "goal": DEFAULT_PAIRS[0][1],
            "duration": 4.0,
            "repetitions": 20,
            "push_time": 1.0,
            "push_jitter": 0.1,
            "start_distance": 0.001,
            "push": {},
        },
    )
    model = RobotModel()
    monitor = LimitMonitor()
    solve_times: list[float] = []
    start: dict[str, list[float]] = {"with": [], "without": []}
    finals: dict[str, list[float]] = {"with": [], "without": []}
    digests: list[str] = []
    torque_step = 0.0
    entry_jump = 0.0
    velocity_jump = 0.0
    push_settings = CorrectionPushSettings(**dict(p["push"]))
    goal = np.asarray(p["goal"], dtype=float)
    goal_p, _ = model.ee_pose(goal)
    T = float(p["duration"])
    reps = int(p["repetitions"])
    x_th = float(p["start_distance"])
    with progress_bar(ctx, 2 * reps, f"pushes ({ctx.via})") as bar:
        for r in range(reps):
            rng = np.random.default_rng(ctx.seed * 1000 + r)
            t_push = float(p["push_time"]) + rng.uniform(-1.0, 1.0) * float(p["push_jitter"])
            for name, alpha in (("without", 0.0), ("with", float(p["alpha"]))):
                pusher = _Pusher(model, t_push, push_settings)
                controller = {
                    **controller_values(p, "CL", alpha),
                    "goal": goal.tolist(),
                    "duration": T,
                    "mode_source": "auto",  # the pusher's label: lead-through while it pushes
                    "classifier_timeout": 60.0,
                }
                run = run_motion(
                    np.asarray(p["q0"], dtype=float),
                    ctx.seed * 1000 + r,
                    controller,
                    T + float(p["settle"]),
                    ctx.via,
                    ctx.get("scene", {}),
                    ctx.transport,
                    person=pusher,
                    series_topics=(topics.DESIRED_JOINT_STATES,),
                    sensing=sensing_profile(ctx),
                )
                digests.append(run.digest)
                _, desired = run.series[topics.DESIRED_JOINT_STATES].arrays()
                _, pose = run.series[topics.CURRENT_POSE].arrays()
                # the start force: the hand's force when the EE had moved start_distance along d
                # (linear between the samples of the step that crossed it)
                f_start = math.nan
                x_prev, f_prev = 0.0, 0.0
                assert pusher.push is not None
                for k, f_now in pusher.forces:
                    x = pusher.push.displacement(pose[k + 1, :3])
                    if math.isnan(f_start) and x >= x_th:
                        w = (x_th - x_prev) / (x - x_prev) if x > x_prev else 1.0
                        f_start = f_prev + w * (f_now - f_prev)
                    x_prev, f_prev = x, f_now
                state = run.final
                tr = run.trace()
                monitor.add(tr["q"], tr["dq"], tr["command"], tr["torque_mode"], bool(state.current_errors))
                solve_times.extend(run.stats.solve_times)
                start[name].append(f_start)
                finals[name].append(float(np.linalg.norm(state.ee_position - goal_p)))
                # bumpless: applied-torque step and the first velocity command vs the measured velocity
                tau = desired[: len(tr["t"]), 7:]
                torque_step = max(torque_step, float(np.max(np.abs(np.diff(tau, axis=0)))))
                mode = tr["torque_mode"]
                for i in np.flatnonzero(~mode[:-1] & mode[1:]) + 1:
                    entry_jump = max(entry_jump, float(np.max(np.abs(tr["command"][i] - tau[i]))))
                back = np.flatnonzero(mode[:-1] & ~mode[1:]) + 1
                for i in back:
                    velocity_jump = max(velocity_jump, float(np.max(np.abs(tr["command"][i] - tr["dq"][i]))))
                bar.update()
    with_ns = np.asarray(start["with"])
    without = np.asarray(start["without"])
    metrics = {
        "start_force_with_nullspace": mean_std(list(with_ns)),  # [N]
        "start_force_without_nullspace": mean_std(list(without)),  # [N]
        "spread_ratio": ratio_or_nan(float(np.std(with_ns)), float(np.std(without))),
        "undetected_starts": int(np.isnan(with_ns).sum() + np.isnan(without).sum()),
        "final_error_after_correction": {k: mean_std(v) for k, v in finals.items()},  # [m]
        "bumpless": {
            "applied_torque_step_max": torque_step,  # max |d tau_J_d| per 1 ms cycle [Nm]
            "entry_torque_jump_max": entry_jump,  # first tau command - torque applied before [Nm]
            "return_velocity_jump_max": velocity_jump,
        },  # |dq_ref - dq| at the switch [rad/s]
        "mpc_solve_time": solve_time_stats(solve_times),
        "limits": monitor.metrics(),
    }
    return ScenarioOutcome(
        metrics=metrics, sim_duration=2 * reps * (T + float(p["settle"])), digest=combined_digest(digests)
    )


stiction_guidance_effort.runs_via = True  # type: ignore[attr-defined]
stiction_guidance_effort.default_via = "direct"  # type: ignore[attr-defined]  # 40 runs

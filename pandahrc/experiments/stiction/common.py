"""What Paper I's experiments share: parameters, the controller's values, limit and time statistics.

Every run goes through :func:`~pandahrc.experiments.stiction.motion.run_motion` (``--via nodes``:
the real ``stiction_nullspace_controller``; ``--via direct``: the same stage on the closed loop);
MPC re-solves are solved inline at the cycle the node would hand them to its worker, and timed.
Controllers read only what the robot reports (q, dq, tau_ext_hat_filtered, tau_J_d); ground truth
is used for evaluation only.

YAML keys: ``params`` (see each experiment's defaults), ``plant`` (the sensing profile) and
``scene``. The Paper I scenarios use ``scene: {floor: false}``: with the foundation's floor,
``panda_link1``'s collision capsule intersects the floor plane at every configuration and joint-1
motion drags on that contact.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
from collections.abc import Iterator
from typing import Any

import numpy as np

from pandahrc.experiments.stiction.hand_guidance import (
    rotation_vector,
)
from pandahrc.experiments.stiction.motion import run_motion
from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import PANDA_LIMITS
from pandahrc.scenarios.context import ScenarioContext

Q_EXP1 = [0.0, -0.79, 0.0, -2.36, 0.0, 1.57, 0.0]  # Paper I Eq. 22
#: start/goal pairs of Exp. 2 (the first leaves joints 1, 3, 5, 7 still: Exp. 3 and the guidance study)
DEFAULT_PAIRS = [
    [[0.0, -0.79, 0.0, -2.36, 0.0, 1.57, 0.79], [0.0, -0.35, 0.0, -1.85, 0.0, 1.50, 0.79]],
    [[0.0, -0.79, 0.0, -2.36, 0.0, 1.57, 0.79], [0.6, -0.49, 0.0, -1.96, 0.0, 1.37, 1.09]],
    [[0.3, -0.50, -0.3, -2.00, 0.2, 1.80, 0.50], [-0.4, -0.20, 0.2, -2.40, -0.2, 2.10, 1.20]],
    [[-0.5, -0.90, 0.4, -2.60, -0.3, 1.90, 0.00], [0.2, -0.60, -0.2, -2.00, 0.3, 1.60, 0.60]],
]


# -- shared pieces ---------------------------------------------------------------------------
def scenario_params(ctx: ScenarioContext, defaults: dict[str, Any]) -> dict[str, Any]:
    given = dict(ctx.get("params", {}) or {})
    unknown = sorted(set(given) - set(defaults))
    if unknown:
        raise ValueError(f"unknown params {unknown}; known: {sorted(defaults)}")
    return {**defaults, **given}


def sensing_profile(ctx: ScenarioContext) -> str:
    """The plant's sensing profile: the ``plant`` block's (the runner puts the resolved one there)."""
    return str((ctx.get("plant", {}) or {}).get("sensing") or "ideal")


def controller_values(
    p: dict[str, Any],
    strategy: str,
    alpha: float,
    sampling: float | None = None,
    period: float | None = None,
    bound_floor: float = 0.0,
) -> dict[str, Any]:
    """The ``stiction_nullspace_controller`` parameters of :func:`_settings`' controller."""
    from pandahrc.experiments.closed_loop import node_defaults

    ms = float(p["nullspace_sampling"] if sampling is None else sampling) * 1000.0
    if abs(ms - round(ms)) > 1e-9:
        raise ValueError(f"null-space sampling must be a whole number of ms, got {ms} ms")
    return {
        **node_defaults("stiction_nullspace_controller"),
        "horizon": int(p["horizon"]),
        "metaperiod": float(p["metaperiod"]),
        "alpha": float(alpha),
        "nullspace_sampling_ms": int(round(ms)),
        "nullspace_period": 0.0 if period is None else float(period),
        "strategy": strategy,
        "computation_delay": float(p["computation_delay"]),
        "velocity_interpolation": str(p["velocity_interpolation"]),
        "velocity_limit_scale": float(p["velocity_limit_scale"]),
        "nullspace_bound_floor": float(bound_floor),
    }


@contextlib.contextmanager
def progress_bar(ctx: ScenarioContext, total: int, desc: str) -> Iterator[Any]:
    if ctx.progress:
        from tqdm import tqdm

        bar = tqdm(total=total, desc=desc, unit="run", leave=False)
        try:
            yield bar
        finally:
            bar.close()
    else:

        class _Null:
            def update(self, n: int = 1) -> None:
                pass

        yield _Null()


class LimitMonitor:
    """Worst ratios to the Panda limits over all runs.

    Realised (what "no joint limit exceeded" means here): measured q, dq, and the joint
    acceleration as the 1 ms backward difference of the measured dq (and over dq averaged on 10 ms).
    Commanded, in velocity mode (Franka's joint-trajectory requirements): ``|dq_ref|``, its 1 ms
    rate and the rate's rate, over consecutive velocity-interface cycles only.
    """

    def __init__(self) -> None:
        self.position = 0.0  # max over joints of how far into the range from its centre (1 = at a limit)
        self.velocity = 0.0  # max |dq| / dq_max
        self.acceleration = 0.0  # max |ddq| / ddq_max, ddq = 1 ms backward difference of dq
        self.acceleration_10ms = 0.0  # same on dq averaged over 10 ms
        self.reference_velocity = 0.0  # max |dq_ref| / dq_max in velocity mode
        self.reference_acceleration = 0.0  # max |d dq_ref / dt| / ddq_max in velocity mode
        self.reference_jerk = 0.0  # max |d^2 dq_ref / dt^2| / dddq_max in velocity mode
        self.reflexes = 0

    def add(
        self, q: np.ndarray, dq: np.ndarray, command: np.ndarray, torque_mode: np.ndarray, reflex: bool
    ) -> None:
        L = PANDA_LIMITS
        mid, half = L.q_mid, 0.5 * (L.q_max - L.q_min)
        self.position = max(self.position, float(np.max(np.abs(q - mid) / half)))
        self.velocity = max(self.velocity, float(np.max(np.abs(dq) / L.dq_max)))
        ddq = np.diff(dq, axis=0) / 1e-3
        if ddq.size:
            self.acceleration = max(self.acceleration, float(np.max(np.abs(ddq) / L.ddq_max)))
        if len(dq) > 20:
            kernel = np.ones(10) / 10.0
            smooth = np.stack([np.convolve(dq[:, j], kernel, mode="valid") for j in range(7)], axis=1)
            a10 = np.diff(smooth, axis=0) / 1e-3
            self.acceleration_10ms = max(self.acceleration_10ms, float(np.max(np.abs(a10) / L.ddq_max)))
        vel = ~np.asarray(torque_mode, dtype=bool)
        if vel.any():
            self.reference_velocity = max(
                self.reference_velocity, float(np.max(np.abs(command[vel]) / L.dq_max))
            )
        both = vel[1:] & vel[:-1]
        if both.any():
            rate = np.diff(command, axis=0) / 1e-3
            self.reference_acceleration = max(
                self.reference_acceleration, float(np.max(np.abs(rate[both]) / L.ddq_max))
            )
            three = both[1:] & both[:-1]
            if three.any():
                jerk = np.diff(rate, axis=0)[three] / 1e-3
                self.reference_jerk = max(self.reference_jerk, float(np.max(np.abs(jerk) / L.dddq_max)))
        self.reflexes += int(reflex)

    def metrics(self) -> dict[str, Any]:
        return {
            "position_ratio_max": self.position,
            "velocity_ratio_max": self.velocity,
            "acceleration_ratio_max": self.acceleration,
            "acceleration_10ms_ratio_max": self.acceleration_10ms,
            "reference_velocity_ratio_max": self.reference_velocity,
            "reference_acceleration_ratio_max": self.reference_acceleration,
            "reference_jerk_ratio_max": self.reference_jerk,
            "reflexes": self.reflexes,
            "within_limits": bool(
                self.position <= 1.0
                and self.velocity <= 1.0
                and self.acceleration <= 1.0
                and self.reflexes == 0
            ),
            "command_within_limits": bool(
                self.reference_velocity <= 1.0
                and self.reference_acceleration <= 1.0
                and self.reference_jerk <= 1.0
            ),
        }


def mean_std(values: list[float]) -> dict[str, float]:
    a = np.asarray(values, dtype=float)
    return {"mean": float(np.mean(a)), "std": float(np.std(a)), "n": int(a.size)}


def solve_time_stats(times: list[float]) -> dict[str, Any]:
    a = np.asarray(times, dtype=float)
    if not a.size:
        return {"median": None, "max": None, "count": 0}
    return {
        "median": float(np.median(a)),
        "max": float(np.max(a)),
        "p99": float(np.percentile(a, 99)),
        "count": int(a.size),
    }


def angle_between(R0: np.ndarray, R: np.ndarray) -> float:
    return float(np.linalg.norm(rotation_vector(R0.T @ R)))


def rotation_of(quat_xyzw: np.ndarray) -> np.ndarray:
    from pandahrc.control.orientation import matrix_from_quat

    return matrix_from_quat(quat_xyzw)


def trajectory_run(
    ctx: ScenarioContext,
    p: dict[str, Any],
    q0: Any,
    qf: Any,
    seed: int,
    strategy: str,
    alpha: float,
    monitor: LimitMonitor,
    solve_times: list[float],
    model: RobotModel,
) -> dict[str, Any]:
    """One point-to-point run through the controller (``ctx.via``); final EE error measured
    ``settle`` s after T_F (Eq. 23)."""
    controller = controller_values(p, strategy, alpha)
    controller.update(goal=[float(v) for v in qf], duration=float(p["duration"]))
    t_end = float(p["duration"]) + float(p["settle"])
    run = run_motion(
        np.asarray(q0, dtype=float),
        seed,
        controller,
        t_end,
        ctx.via,
        ctx.get("scene", {}),
        ctx.transport,
        sensing=sensing_profile(ctx),
    )
    state = run.final
    goal_p, _ = model.ee_pose(np.asarray(qf, dtype=float))
    tr = run.trace()
    monitor.add(tr["q"], tr["dq"], tr["command"], tr["torque_mode"], bool(state.current_errors))
    solve_times.extend(run.stats.solve_times)
    return {
        "error": float(np.linalg.norm(state.ee_position - goal_p)),  # Eq. 23 [m]
        "joint_error_max": float(np.max(np.abs(state.q - np.asarray(qf)))),
        "late_plans": run.stats.late_plans,
        "failed_solves": run.stats.failed_solves,
        "trace": tr,
        "digest": run.digest,
    }


def ratio_or_nan(a: float, b: float) -> float:
    """``a / b``, NaN when ``b`` is 0 (one repetition has no spread)."""
    return a / b if b != 0.0 else math.nan


def combined_digest(digests: list[str]) -> str:
    """One digest over the runs' joint-state digests, in run order."""
    return hashlib.sha256("".join(digests).encode()).hexdigest()


TRAJECTORY_DEFAULTS: dict[str, Any] = {
    "horizon": 25,
    "metaperiod": 0.1,
    "computation_delay": 0.02,
    "nullspace_sampling": 0.001,
    "velocity_interpolation": "linear",
    "duration": 5.0,
    "settle": 0.5,
    "alpha": 0.3,
    "velocity_limit_scale": 0.98,
}

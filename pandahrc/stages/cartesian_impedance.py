"""The Cartesian impedance controller's cycle: target, null-space motion, law.

Per joint state (stamp ``t``, ``q``, ``dq``), as franka_ros's
``cartesian_impedance_example_controller`` with this project's additions:

1. model terms at ``(q, dq)``; on the first state the law's reset (posture and equilibrium =
   the current pose; a goal not yet given is the current pose too);
2. the target pose: the reference path's pose active at ``t`` (pose ``i`` holds from its stamp)
   while ``t`` is inside the path, otherwise the equilibrium filter toward the goal
   (:func:`~pandahrc.control.equilibrium.smoothed_equilibrium`, franka's 0.005 per cycle);
3. with ``nullspace_motion_amplitude > 0``, Paper I's stiction-avoiding null-space motion
   (Eq. 18) on the torque interface: ``dq_NS = n alpha sin(2 pi (t - t0) / T)`` with ``n`` the
   unit null-space vector of ``J`` (Eq. 17), the posture target moved by ``int dq_NS dt``;
4. the law (thesis Eq. 2.31, Paper II Eqs. 1-3, :class:`~pandahrc.control.CartesianImpedance`);
   with ``nullspace_target: mid_range`` the law's own null-space term is off and Paper V's is
   added (:class:`~pandahrc.safety.nullspace_impedance.PostureTask`: Eq. 15 toward ``q_D`` of
   Eq. 16 for the target pose, tracked 2 iterations per cycle, and the task force decoupled
   from the null-space motion), the nominal the null-space safety filter assumes; ``k_n`` may
   ramp in (``nullspace_ramp``, a raised cosine, as the filter's parameter of the same name).
"""

from __future__ import annotations

import bisect
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from pandahrc.control.cartesian_impedance import CartesianImpedance, ImpedanceGains, ImpedanceInputs
from pandahrc.control.equilibrium import smoothed_equilibrium
from pandahrc.control.orientation import quat_from_matrix
from pandahrc.model.dynamics import RobotModel
from pandahrc.safety.nullspace_impedance import PostureTask, ramp_gain, ramp_schedule
from pandahrc.safety.posture import MidRangePosture
from pandahrc.stages.base import Stage
from pandahrc.stiction.nullspace import NullSpaceMotion, NullSpaceSettings


class JointStateInput(NamedTuple):
    """A measured joint state in the Panda's joint order."""

    stamp_ns: int
    q: np.ndarray  # (7,) rad
    dq: np.ndarray  # (7,) rad/s


class ImpedanceCommand(NamedTuple):
    """The torque command answering a state, and the status the node publishes."""

    stamp_ns: int
    tau: np.ndarray  # (7,) Nm, without gravity
    error: np.ndarray  # (6,) pose error [m; rad]
    force: np.ndarray  # (6,) Cartesian force [N; Nm]


def gains_from(values: Mapping[str, Any]) -> ImpedanceGains:
    """The law's gains from the node's parameter values (``stiffness`` overrides the two scalars)."""
    K = np.asarray(values["stiffness"], dtype=float)
    if K.size == 0:
        K = np.array(
            [values["translational_stiffness"]] * 3 + [values["rotational_stiffness"]] * 3, dtype=float
        )
    D = np.asarray(values["damping"], dtype=float)
    if D.size not in (0, 6):
        raise ValueError("damping needs 6 values")
    d_n = float(values["nullspace_damping"])
    mid_range = values["nullspace_target"] == "mid_range"
    return ImpedanceGains(
        stiffness=K,
        damping=None if D.size == 0 else D,
        nullspace_stiffness=0.0 if mid_range else float(values["nullspace_stiffness"]),
        nullspace_damping=0.0 if mid_range else (None if d_n < 0 else d_n),
        delta_tau_max=float(values["delta_tau_max"]),
    )


def nullspace_damping(values: Mapping[str, Any]) -> float:
    """``d_n`` [Nm s/rad]: the parameter, or ``2 sqrt(k_n)`` for a negative one."""
    d_n = float(values["nullspace_damping"])
    return 2.0 * float(np.sqrt(float(values["nullspace_stiffness"]))) if d_n < 0 else d_n


class CartesianImpedanceStage(Stage[JointStateInput, ImpedanceCommand]):
    """Target filter, reference path, null-space motion and the law, one ``step`` per state."""

    def __init__(self, values: Mapping[str, Any], model: RobotModel | None = None) -> None:
        self.model = model or RobotModel()
        self.law = CartesianImpedance(
            gains_from(values), pinv_damping=float(values["nullspace_pinv_damping"])
        )
        self._values: dict[str, Any] = {}
        self._q_ns: np.ndarray | None = None
        self._ns_motion: NullSpaceMotion | None = None
        self.posture_task: PostureTask | None = None
        self._task_reset = False
        self.configure(values)
        self._started = False
        self._target_p = self._target_q = np.zeros(0)
        self._goal: tuple[np.ndarray, np.ndarray] | None = None
        self._ref_times: list[int] = []
        self._ref_poses: list[tuple[np.ndarray, np.ndarray]] = []
        self._ns_offset = np.zeros(7)
        self._last_stamp: int | None = None
        self._q_start = np.zeros(7)

    def configure(self, values: Mapping[str, Any]) -> None:
        merged = {**self._values, **values}
        mid_range = merged["nullspace_target"] == "mid_range"
        if len(merged["nullspace_ramp"]) and not mid_range:
            raise ValueError("nullspace_ramp needs nullspace_target mid_range")
        if mid_range and float(merged["nullspace_motion_amplitude"]) > 0.0:
            raise ValueError("nullspace_target mid_range has no null-space motion (amplitude must be 0)")
        gains = gains_from(merged)
        changed = set(values) if self._values else set(merged)
        self._values = merged
        self.law.gains = gains
        self.law.pinv_damping = float(merged["nullspace_pinv_damping"])
        self.filter = float(merged["equilibrium_filter"])
        if "q_nullspace" in changed:
            q = np.asarray(merged["q_nullspace"], dtype=float)
            self._q_ns = q if q.size else None
        if changed & {"nullspace_motion_amplitude", "nullspace_motion_period"}:
            self._ns_motion = None  # restarted (sine from 0) at the next state
        self._ramp = ramp_schedule(merged["nullspace_ramp"])
        self._k_n = float(merged["nullspace_stiffness"])
        if not mid_range:
            self.posture_task = None
        elif self.posture_task is None:
            task = PostureTask(
                float(merged["nullspace_stiffness"]), nullspace_damping(merged), MidRangePosture(self.model)
            )
            self.posture_task = task  # q_D solved at the next state
            self._task_reset = True
        else:
            self.posture_task.k_n = float(merged["nullspace_stiffness"])
            self.posture_task.d_n = nullspace_damping(merged)

    def set_goal(self, position: np.ndarray, quaternion_xyzw: np.ndarray) -> None:
        """The equilibrium the filter moves toward (``~/equilibrium_pose``)."""
        self._goal = (np.asarray(position, dtype=float), np.asarray(quaternion_xyzw, dtype=float))

    def set_reference(self, times_ns: Sequence[int], poses: Sequence[tuple[np.ndarray, np.ndarray]]) -> None:
        """A time-indexed reference (``~/reference_trajectory``); ``ValueError`` if stamps decrease."""
        if any(b < a for a, b in zip(times_ns, times_ns[1:], strict=False)):
            raise ValueError("stamps must not decrease")
        self._ref_times, self._ref_poses = list(times_ns), list(poses)

    @property
    def has_reference(self) -> bool:
        """A reference path is set (the lookup is active from its first stamp)."""
        return bool(self._ref_times)

    def _reference_at(self, t_ns: int) -> tuple[np.ndarray, np.ndarray] | None:
        if not self._ref_times or t_ns < self._ref_times[0]:
            return None
        return self._ref_poses[bisect.bisect_right(self._ref_times, t_ns) - 1]

    def _nullspace_motion(
        self, t: float, q: np.ndarray, J: np.ndarray, dt: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Paper I Eq. 18 on the torque interface: ``(q_n + int dq_NS dt, dq_NS)``."""
        if self._ns_motion is None:
            period = float(self._values["nullspace_motion_period"])
            settings = NullSpaceSettings(
                alpha=float(self._values["nullspace_motion_amplitude"]), period=period
            )
            self._ns_motion = NullSpaceMotion(settings)
            self._ns_motion.reset(t, period)
        dq_ns = self._ns_motion.compute(t, J).dq_ns
        self._ns_offset = self._ns_offset + dq_ns * dt
        base = self._q_ns if self._q_ns is not None else self._q_start
        return base + self._ns_offset, dq_ns

    def step(self, inputs: JointStateInput) -> ImpedanceCommand:
        q, dq, stamp = inputs.q, inputs.dq, inputs.stamp_ns
        task = self.posture_task
        dyn = self.model.compute(q, dq, drift=task is not None)
        if not self._started:
            p0, q0 = dyn.position.copy(), quat_from_matrix(dyn.rotation)
            self._target_p, self._target_q = p0, q0
            if self._goal is None:
                self._goal = (p0.copy(), q0.copy())
            self.law.reset(ImpedanceInputs(q, dq, dyn, p0, q0))
            self._q_start = q.copy()
            self._started = True
        dt = 1e-3 if self._last_stamp is None else max(0.0, (stamp - self._last_stamp) * 1e-9)
        self._last_stamp = stamp
        q_target, dq_target = self._q_ns, None
        if float(self._values["nullspace_motion_amplitude"]) > 0.0:
            q_target, dq_target = self._nullspace_motion(stamp * 1e-9, q, dyn.J, dt)
        ref = self._reference_at(stamp)
        if ref is not None:
            self._target_p, self._target_q = ref[0].copy(), ref[1].copy()
        else:
            assert self._goal is not None
            self._target_p, self._target_q = smoothed_equilibrium(
                self.filter, self._goal[0], self._goal[1], self._target_p, self._target_q
            )
        out = self.law.compute(
            ImpedanceInputs(
                q, dq, dyn, self._target_p, self._target_q, q_nullspace=q_target, dq_nullspace=dq_target
            )
        )
        tau = out.tau
        if task is not None:
            if self._task_reset:
                task.reset(q, self._target_p, self._target_q)
                self._task_reset = False
            task.k_n = self._k_n * ramp_gain(stamp * 1e-9, self._ramp)
            tau = tau + task.torque(q, dq, dyn, self._target_p, self._target_q)[0]
        return ImpedanceCommand(stamp, tau, out.error, out.force)

"""Hybrid dual-mode controller (Paper I Algorithm 1): MPC trajectory + null-space motion, or tau = tau_ext.

One :meth:`DualModeController.compute` per 1 ms robot cycle:

- TRAJECTORY (Algorithm 1 line 4): ``dq_ref = dq_MPC + dq_NS`` (Eq. 19) on the velocity
  interface. ``dq_MPC`` samples the active :class:`~pandahrc.stiction.plan.JointPlan`;
  ``dq_NS = n s`` with ``n`` from :class:`~pandahrc.stiction.nullspace.NullSpaceMotion`
  (Eq. 17) and ``s`` Eq. 18's ``alpha sin(2 pi t / T)`` shaped by
  :class:`~pandahrc.stiction.rate_limit.NullSpaceScaleLimiter` so that the sum respects the
  velocity, acceleration and jerk limits of :class:`~pandahrc.stiction.rate_limit.CommandLimits`
  on every joint, leaving the MPC command its share (slowed down, it stays in the null space);
  :class:`~pandahrc.stiction.rate_limit.JointRateLimiter` then guards the whole command per
  joint (held-``n`` steps, plan hand-overs), and a last clip keeps it inside the velocity limit.
- LEAD_THROUGH (line 2): ``tau = tau_ext`` (Eq. 21, :class:`~pandahrc.stiction.lead_through.LeadThrough`)
  on the torque interface, faded in from the torque the velocity controller was applying.
- IDLE: no goal: zero velocity.

Re-planning never runs inside ``compute``: the controller *emits* a :class:`SolveRequest` in
its outputs (every metaperiod, ``computation_delay`` before the plan must start, with the
initial state of :mod:`pandahrc.stiction.initial_state`) and takes the answer through
:meth:`offer`. The node hands requests to a worker thread
(:class:`pandahrc.stiction.solver_worker.SolverWorker`); an offline loop may solve them at
once and offer the result. A plan is installed at the first cycle at or after its start
``t_k``; a late plan is installed on arrival (every plan ends at the goal at ``T_F``, so the
previous plan stays valid meanwhile).

Bumpless switching. To HRI: the torque fade above. Back to trajectory (line 4): a constant-
velocity *bridge* starts on the same cycle with ``v_b = dq_measured - dq_NS(t)`` so that the
first velocity command equals the measured joint velocity; the re-plan starts ``computation_delay``
later from the bridge state ``(q + v_b d, v_b, 0)`` (a measured start, whatever the OL/CL
setting: the previous plan is void after an intervention) and still ends at ``T_F``. If less
than ``min_return_time`` is left, ``T_F`` is postponed to ``t_k + min_return_time`` (the only
case where the deadline moves); an infeasible re-plan is retried with 50 % more time, twice,
then the robot is brought to rest on the bridge and the controller goes IDLE with a fault.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum
from typing import NamedTuple

import numpy as np

from pandahrc.model.limits import PANDA_LIMITS
from pandahrc.stiction.bounds import JointBounds
from pandahrc.stiction.initial_state import InitialState, estimate_initial_state
from pandahrc.stiction.lead_through import LeadThrough
from pandahrc.stiction.mpc import MpcSettings, MpcSolution, SolveRequest
from pandahrc.stiction.nullspace import NullSpaceMotion, NullSpaceSettings
from pandahrc.stiction.plan import JointPlan
from pandahrc.stiction.rate_limit import CommandLimits, JointRateLimiter, NullSpaceScaleLimiter


class Mode(IntEnum):
    IDLE = 0
    TRAJECTORY = 1
    LEAD_THROUGH = 2


@dataclass(frozen=True)
class DualModeSettings:
    mpc: MpcSettings = field(default_factory=MpcSettings)
    nullspace: NullSpaceSettings = field(default_factory=NullSpaceSettings)
    strategy: InitialState = InitialState.CLOSED_LOOP
    computation_delay: float = 0.02  # planned t_k - t_s [s]
    bounds: JointBounds = field(default_factory=JointBounds.from_limits)
    nullspace_turn_rate: float = 1.0  # bound on |dn/dt| used to shrink the MPC acceleration bound [1/s]
    nullspace_bound_floor: float = 0.0  # keep at least this fraction of each MPC bound (0: refuse instead)
    velocity_limit_scale: float = 0.98  # |dq_ref| <= scale * dq_max (Panda)
    acceleration_limit_scale: float = 0.85  # |d dq_ref / dt| <= scale * ddq_max (room for the velocity loop)
    jerk_limit_scale: float = 0.9  # |d^2 dq_ref / dt^2| <= scale * dddq_max
    velocity_interpolation: str = "foh"  # "foh" (Eq. 5, exact) or "linear" (node velocities)
    blend_time: float = 0.05  # torque fade into tau_ext [s]
    min_return_time: float = 1.0  # least time given to the re-plan after an intervention [s]
    bridge_deceleration: float = 1.0  # rad/s^2 when braking on the bridge after a failure

    def validate(self) -> None:
        self.mpc.validate()
        self.nullspace.validate()
        if not 0.0 < self.computation_delay < self.mpc.metaperiod:
            raise ValueError(
                f"computation_delay must be in (0, metaperiod={self.mpc.metaperiod}), "
                f"got {self.computation_delay}"
            )
        for name in ("velocity_limit_scale", "acceleration_limit_scale", "jerk_limit_scale"):
            if not 0.0 < getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in (0, 1]")
        if self.velocity_interpolation not in ("foh", "linear"):
            raise ValueError("velocity_interpolation must be 'foh' or 'linear'")
        if not self.min_return_time > 0.0:
            raise ValueError("min_return_time must be > 0")


class DualModeInputs(NamedTuple):
    t: float  # time of the measurement (= stamp of the state answered) [s]
    q: np.ndarray  # (7,) measured joints [rad]
    dq: np.ndarray  # (7,) measured joint velocities [rad/s]
    jacobian: np.ndarray  # (6, 7) EE Jacobian at q
    tau_ext: np.ndarray  # (7,) estimated external torque ON the robot [Nm]
    tau_applied: np.ndarray  # (7,) torque the robot applies now, w/o gravity (tau_J_d) [Nm]
    guidance: bool  # Algorithm 1 line 1: a person is guiding the robot


class DualModeOutputs(NamedTuple):
    mode: Mode
    interface: str  # "velocity" or "torque"
    command: np.ndarray  # (7,) dq_ref = dq_MPC + dq_NS [rad/s] or tau = tau_ext (faded) [Nm]
    dq_mpc: np.ndarray  # (7,) plan (or bridge) velocity [rad/s]
    dq_ns: np.ndarray  # (7,) null-space velocity actually added (n s, s shaped within the limits) [rad/s]
    request: SolveRequest | None  # a re-solve to run off the control path
    plan_installed: bool  # a new plan became active this cycle


@dataclass
class ControllerStats:
    requests: int = 0
    plans_installed: int = 0
    late_plans: int = 0  # installed after their t_k (solve longer than the planned delay)
    failed_solves: int = 0
    stale_discarded: int = 0
    nullspace_scaled: int = 0  # cycles where s differed from Eq. 18 (shaped to fit the limits)
    command_rate_limited: int = 0  # cycles where the per-joint rate limiter changed the command
    velocity_clipped: int = 0  # cycles where the final clip acted
    deadline_postponed: int = 0
    fault: str = ""
    solve_times: list[float] = field(default_factory=list)


class _Bridge(NamedTuple):
    t0: float
    q0: np.ndarray
    v: np.ndarray

    def state(self, t: float) -> np.ndarray:
        x = np.zeros((3, 7))
        x[0] = self.q0 + self.v * (t - self.t0)
        x[1] = self.v
        return x


class DualModeController:
    """Algorithm 1. Real-time safe ``compute`` (no solver, no allocation beyond small arrays)."""

    def __init__(self, settings: DualModeSettings | None = None) -> None:
        self.settings = s = settings or DualModeSettings()
        s.validate()
        self.nullspace = NullSpaceMotion(s.nullspace)
        self.lead = LeadThrough(s.blend_time)
        self.command_limits = CommandLimits.from_limits(
            PANDA_LIMITS, s.velocity_limit_scale, s.acceleration_limit_scale, s.jerk_limit_scale
        )
        self.v_limit = self.command_limits.velocity
        self.ns_limiter = NullSpaceScaleLimiter(self.command_limits)
        self.rate_limiter = JointRateLimiter(self.command_limits)
        self._unit_prev: np.ndarray | None = None
        self._unit_rate = np.zeros(7)  # turning rate of the held unit vector between samples [1/s]
        self._t_sampled = 0.0
        self._last_dq_ns = np.zeros(7)
        self.stats = ControllerStats()
        self.mode = Mode.IDLE
        self.generation = 0
        self.goal: np.ndarray | None = None
        self.t_final = 0.0
        self.t_start = 0.0
        self.plan: JointPlan | None = None
        self._bridge: _Bridge | None = None
        self._pending: list[JointPlan] = []
        self._next_k = math.inf  # start time of the next metaperiod plan
        self._waiting_first = False  # a plan from the bridge is outstanding
        self._retries = 0
        self._last_command = np.zeros(7)
        self._braking = False
        self._queued: SolveRequest | None = None
        self._ns_end = 0.0  # the null-space sine runs on [t_start, t_start + its period]

    # -- bounds ------------------------------------------------------------------------
    def mpc_bounds(self) -> JointBounds:
        """Eq. 13 bounds with the null-space share removed (Sec. 2.2)."""
        s = self.settings
        if not self.nullspace.active:
            return s.bounds
        period = s.nullspace.period
        if period is None:
            period = max(self._ns_end - self.t_start, 1e-3)
        return s.bounds.shrunk_for_nullspace(
            s.nullspace.alpha, period, s.nullspace_turn_rate, s.nullspace_bound_floor
        )

    # -- commands from outside -------------------------------------------------------------
    def set_goal(self, t: float, q: np.ndarray, goal: np.ndarray, t_final: float) -> SolveRequest:
        """Start a point-to-point motion to ``goal`` (7,) to be reached at ``t_final`` (absolute, s).

        Returns the first request (also emitted by the next :meth:`compute`). The robot keeps its
        current command velocity on a bridge until the first plan starts.
        """
        s = self.settings
        goal = np.asarray(goal, dtype=float)
        if goal.shape != (7,) or not np.all(np.isfinite(goal)):
            raise ValueError("goal must be 7 finite joint angles")
        if np.any(goal < s.bounds.q_min) or np.any(goal > s.bounds.q_max):
            raise ValueError(f"goal {goal.round(4).tolist()} outside the joint bounds")
        t_k = round(t + s.computation_delay, 9)
        if not t_final - t_k >= s.mpc.min_remaining:
            raise ValueError(
                f"T_F = {t_final:.3f} s leaves less than {s.mpc.min_remaining} s after t_k = {t_k:.3f}"
            )
        # bridge at the last MPC-part velocity; the null-space part carries on in the scale limiter
        v = self._last_command - self._last_dq_ns if self.mode == Mode.TRAJECTORY else np.zeros(7)
        self.generation += 1
        self.goal = goal.copy()
        self.t_final = float(t_final)
        self.t_start = t_k
        self.nullspace.reset(t_k, self.t_final - t_k)
        self.plan = None
        self._pending.clear()
        self._bridge = _Bridge(t, np.asarray(q, dtype=float).copy(), v)
        self._braking = False
        self._retries = 0
        self.stats.fault = ""
        self._ns_end = self.t_final
        if self.mode != Mode.LEAD_THROUGH:
            self.mode = Mode.TRAJECTORY
        return self._request_from_bridge(t_k)

    def offer(self, solution: MpcSolution) -> None:
        """Hand over a solved request (from a worker or an offline solve)."""
        self.stats.solve_times.append(solution.solve_time)
        if solution.request.generation != self.generation:
            self.stats.stale_discarded += 1
            return
        if solution.plan is None:
            self.stats.failed_solves += 1
            if self._waiting_first:
                self._retry_or_brake(solution.request)
            return
        self._pending.append(solution.plan)

    # -- internals ---------------------------------------------------------------------
    def _request_from_bridge(self, t_k: float) -> SolveRequest:
        assert self._bridge is not None and self.goal is not None
        req = SolveRequest(
            t_k, self._bridge.state(t_k), self.goal.copy(), self.t_final, self.mpc_bounds(), self.generation
        )
        self._waiting_first = True
        self._next_k = round(t_k + self.settings.mpc.metaperiod, 9)
        self._queued = req
        self.stats.requests += 1
        return req

    def _retry_or_brake(self, failed: SolveRequest) -> None:
        if self._retries < 2 and self._bridge is not None:
            self._retries += 1
            self.t_final = failed.t_final + 0.5 * (failed.t_final - failed.t_k)
            self.stats.deadline_postponed += 1
            self.generation += 1
            t_k = failed.t_k + self.settings.computation_delay
            self._request_from_bridge(t_k)
            return
        self.stats.fault = f"MPC could not reach the goal ({self._retries} retries); braking to rest"
        self._braking = True
        self._waiting_first = False
        self._next_k = math.inf

    def _install_due(self, t: float) -> bool:
        """Install every pending plan whose start has come (a late one at once, on arrival)."""
        installed = False
        while self._pending and self._pending[0].t0 <= t + 1e-9:
            plan = self._pending.pop(0)
            if t - plan.t0 > 1e-3 + 1e-9:
                self.stats.late_plans += 1
            self.plan = plan
            self._bridge = None
            self._waiting_first = False
            self._retries = 0
            self.stats.plans_installed += 1
            installed = True
        return installed

    def _maybe_request(self, t: float, q: np.ndarray) -> SolveRequest | None:
        s = self.settings
        if self._queued is not None:
            req, self._queued = self._queued, None
            return req
        if self.plan is None or self._waiting_first or self.goal is None:
            return None
        t_k = self._next_k
        if t < t_k - s.computation_delay - 1e-9:
            return None
        if self.t_final - t_k < s.mpc.min_remaining:
            self._next_k = math.inf
            return None
        x0 = estimate_initial_state(s.strategy, self.plan, t_k, q, t, s.velocity_interpolation == "linear")
        self._next_k = round(t_k + s.mpc.metaperiod, 9)
        self.stats.requests += 1
        return SolveRequest(t_k, x0, self.goal.copy(), self.t_final, self.mpc_bounds(), self.generation)

    def _velocity(
        self, t: float, inputs: DualModeInputs, request: SolveRequest | None, installed: bool
    ) -> DualModeOutputs:
        s = self.settings
        if self.plan is not None:  # installed only once t >= its t0 (sample() clamps a rounding sliver)
            if s.velocity_interpolation == "linear":
                dq_mpc = self.plan.velocity_linear(t)
            else:
                dq_mpc = self.plan.sample(t).dq
        elif self._bridge is not None:
            dq_mpc = self._bridge.v.copy()
            if self._braking:
                speed = float(np.max(np.abs(dq_mpc)))
                if speed > 0.0:
                    shrink = max(0.0, speed - s.bridge_deceleration * 1e-3) / speed
                    self._bridge = _Bridge(t, self._bridge.state(t)[0], dq_mpc * shrink)
                    dq_mpc = self._bridge.v.copy()
                if not np.any(dq_mpc):
                    self.mode = Mode.IDLE
        else:
            dq_mpc = np.zeros(7)
        dq_ns = np.zeros(7)
        window = self._ns_window(t)
        if self.nullspace.active and (window or not self.ns_limiter.at_rest):
            # Eq. 18's scale (0 outside its window: the limiter brings s to rest within the limits)
            target = self.nullspace.scale(t) if window else 0.0
            n = self._unit(t, inputs.jacobian)
            scale = self.ns_limiter.step(target, n, self._unit_rate, dq_mpc)
            if abs(scale - target) > 1e-9:
                self.stats.nullspace_scaled += 1
            dq_ns = n * scale
        else:
            self.ns_limiter.follow(dq_mpc)
        command, limited = self.rate_limiter.step(dq_mpc + dq_ns)
        if limited:
            self.stats.command_rate_limited += 1
        clipped = np.clip(command, -self.v_limit, self.v_limit)
        if np.any(clipped != command):
            self.stats.velocity_clipped += 1
            self.rate_limiter.reset(clipped)
        self._last_command = clipped
        self._last_dq_ns = dq_ns
        return DualModeOutputs(self.mode, "velocity", clipped, dq_mpc, dq_ns, request, installed)

    def _ns_window(self, t: float) -> bool:
        """Eq. 18 runs on ``[t_start, t_start + its period]`` of a goal (not while braking)."""
        return (
            self.nullspace.active
            and self.goal is not None
            and not self._braking
            and self.t_start <= t <= self._ns_end
        )

    def _unit(self, t: float, jacobian: np.ndarray) -> np.ndarray:
        """The held unit vector of Eq. 17 (re-sampled on its schedule) and its turning rate."""
        out = self.nullspace.compute(t, jacobian)
        if out.sampled:
            if self._unit_prev is not None and t > self._t_sampled:
                self._unit_rate = (out.unit - self._unit_prev) / (t - self._t_sampled)
            self._unit_prev = out.unit
            self._t_sampled = t
        return out.unit

    # -- the cycle -------------------------------------------------------------------------
    def compute(self, inputs: DualModeInputs) -> DualModeOutputs:
        t = float(inputs.t)
        if self.mode != Mode.LEAD_THROUGH and inputs.guidance:
            # Algorithm 1 line 2: a person is guiding -> torque interface
            self.mode = Mode.LEAD_THROUGH
            self.generation += 1  # outstanding solves are void
            self._pending.clear()
            self._queued = None
            self._waiting_first = False
            self.lead.reset(t, inputs.tau_applied)
        if self.mode == Mode.LEAD_THROUGH:
            if inputs.guidance:
                out = self.lead.compute(t, inputs.tau_ext)
                self._last_command = np.zeros(7)
                z = np.zeros(7)
                return DualModeOutputs(self.mode, "torque", out.tau, z, z, None, False)
            return self._return_to_trajectory(t, inputs)
        installed = self._install_due(t)
        request = self._maybe_request(t, inputs.q)
        return self._velocity(t, inputs, request, installed)

    def _return_to_trajectory(self, t: float, inputs: DualModeInputs) -> DualModeOutputs:
        """Algorithm 1 line 4 after an intervention: bridge at the measured velocity, re-plan to T_F."""
        s = self.settings
        self.plan = None
        self._pending.clear()
        if self.goal is None:
            # no motion to return to: brake from the measured velocity to rest, then IDLE
            self._bridge = _Bridge(t, inputs.q.copy(), np.clip(inputs.dq, -self.v_limit, self.v_limit))
            self._braking = True
            self.mode = Mode.TRAJECTORY
            self.ns_limiter.reset(0.0, self._bridge.v)
            self.rate_limiter.reset(self._bridge.v)
            return self._velocity(t, inputs, None, False)
        self.mode = Mode.TRAJECTORY
        self.generation += 1
        self._braking = False
        ns_now = np.zeros(7)
        s_now = 0.0
        if self._ns_window(t):
            s_now = self.nullspace.scale(t)
            ns_now = self._unit(t, inputs.jacobian) * s_now
        v_b = np.clip(inputs.dq - ns_now, -self.v_limit, self.v_limit)
        self._bridge = _Bridge(t, inputs.q.copy(), v_b)
        # both limiters start from "the last command was the measured velocity, at rest"
        self.ns_limiter.reset(s_now, v_b)
        self.rate_limiter.reset(v_b + ns_now)
        self._retries = 0
        t_k = round(t + s.computation_delay, 9)
        if self.t_final - t_k < s.min_return_time:
            self.t_final = t_k + s.min_return_time
            self.stats.deadline_postponed += 1
        self._request_from_bridge(t_k)
        request = self._maybe_request(t, inputs.q)
        return self._velocity(t, inputs, request, False)

"""The safety filter's cycle: Cartesian SCBF filter, null-space SCBF filter, tanks, one command.

Per nominal command (stamp, ``tau_nom``) with the joint state of the same stamp, the external
torque on the robot and the nominal impedance's pose error ``dxi = xi_d - xi``:

1. pass-through (the nominal unchanged) when the filter is disabled or knows no obstacle;
2. ``mode`` ``cartesian`` or ``both``: Paper IV's filter (Eqs. 31, 47-51, tank Eq. 64,
   :class:`~pandahrc.safety.cartesian_filter.CartesianSafetyFilter`) on ``tau_nom``;
3. ``mode`` ``nullspace`` or ``both``: Paper V's filter (Eqs. 26-38,
   :class:`~pandahrc.safety.nullspace_filter.NullspaceSafetyFilter`) on the previous output, with
   ``q_D`` = ``q_desired`` or Eq. 16 for the current EE pose (tracked 2 iterations per cycle)
   and the nominal's ``k_n`` (``nullspace_stiffness``, ramped in by ``nullspace_ramp`` as the
   impedance controller's);
4. the command: the filtered torque when a row was active or a filter fell back, else the
   nominal bit for bit; with it the ``~/state`` row (:data:`STATE_LABELS`, then every ``h``).

Both filters solve their QPs with ``solver`` (proxsuite, the default, or daqp:
:func:`~pandahrc.safety.qp_solver.dense_qp`; in ``mode`` ``nullspace`` also ``closed_form``, the
exact minimiser of Eq. 45's two-variable QP); like every other parameter change, a new value builds
both filters anew (new QPs, cold).

Obstacles live in the stage's :class:`~pandahrc.safety.obstacle_tracking.ObstacleTracker`
(parameters at configure, moved by :meth:`SafetyFilterStage.move_obstacle` with stamps: the
velocities are estimated from them).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from pandahrc.model.dynamics import RobotModel
from pandahrc.safety.capsules import RobotCapsules
from pandahrc.safety.cartesian_filter import (
    CartesianFilterInputs,
    CartesianFilterOutputs,
    CartesianSafetyFilter,
)
from pandahrc.safety.nullspace_filter import (
    NullspaceFilterInputs,
    NullspaceFilterOutputs,
    NullspaceSafetyFilter,
)
from pandahrc.safety.nullspace_impedance import ramp_gain, ramp_schedule
from pandahrc.safety.obstacle_tracking import MovingObstacle, ObstacleTracker, obstacles_from_flat
from pandahrc.safety.parameters import (
    BarrierParameters,
    CartesianFilterParameters,
    FallbackParameters,
    NullspaceFilterParameters,
    TankParameters,
)
from pandahrc.safety.posture import MidRangePosture
from pandahrc.safety.protected import hand_geometry, tool_capsule, with_tool
from pandahrc.stages.base import Stage

#: Fixed leading entries of ``~/state``; ``h`` of every barrier follows.
STATE_LABELS = (
    "h_min",
    "active",
    "fallback",
    "qp_status",
    "solve_time",
    "tank_energy",
    "K_x",
    "K_y",
    "K_z",
    "K_rx",
    "K_ry",
    "K_rz",
    "D_x",
    "D_y",
    "D_z",
    "D_rx",
    "D_ry",
    "D_rz",
    "k_n",
    "d_n",
    "fallback_count",
)
#: ``qp_status`` codes in ``~/state``.
QP_STATUS_CODES = {"disabled": -1.0, "inactive": 0.0, "solved": 1.0}  # anything else (a failure): 2

OBSTACLE_PARAMETERS = frozenset({"sphere_obstacles", "capsule_obstacles", "obstacle_names"})


class SafetyFilterInput(NamedTuple):
    """A nominal command and what the filter reads with it."""

    stamp_ns: int
    tau_nominal: np.ndarray  # (7,) nominal torque without gravity [Nm]
    q: np.ndarray | None  # (7,) rad, the state of the same stamp (None: not needed, see needs_state)
    dq: np.ndarray | None  # (7,) rad/s
    tau_external: np.ndarray  # (7,) estimated external torque ON the robot [Nm]
    pose_error: np.ndarray | None = None  # (6,) dxi = xi_d - xi of the nominal impedance; None -> 0


class SafetyFilterOutput(NamedTuple):
    """The command answering a nominal, and what the node publishes with it."""

    stamp_ns: int
    tau: np.ndarray  # (7,) the command [Nm]: the nominal itself unless filtered
    filtered: bool  # a row was active or a filter fell back (tau is the filter's)
    h_min: float  # min of every barrier row [m/s] (inf: none)
    active: bool
    fallback: bool
    qp_status: str  # disabled | inactive | solved | the failure that triggered the fallback
    solve_time: float  # QP wall time of this cycle [s]
    state: np.ndarray  # the ~/state row: STATE_LABELS, then h of every barrier
    obstacles: tuple[MovingObstacle, ...]  # the obstacles this cycle saw
    cartesian: CartesianFilterOutputs | None
    nullspace: NullspaceFilterOutputs | None


def filter_parameters(
    v: Mapping[str, Any], urdf: str | None = None
) -> tuple[CartesianFilterParameters, NullspaceFilterParameters, FallbackParameters]:
    """The core parameter dataclasses from the node's values; ``ValueError`` lists every reason.

    ``protected_geometry`` ``hand`` takes the capsules of ``urdf`` (default: the package's Panda).
    """
    barrier = BarrierParameters(
        float(v["gamma"]), v["exponent"], float(v["safety_distance"]), float(v["braking_acceleration"])
    )
    tank = TankParameters(float(v["tank_initial_energy"]), float(v["tank_floor"]), float(v["tank_ceiling"]))
    damping = np.asarray(v["damping"], dtype=float)
    is_hand = v["protected_geometry"] == "hand"
    protected = hand_geometry(urdf, float(v["protection_clearance"])) if is_hand else None
    tool = list(v.get("protected_tool") or [])
    if tool:
        if protected is None:
            raise ValueError("protected_tool needs protected_geometry hand (the tool is held by the hand)")
        protected = with_tool(protected, tool_capsule(tool))
    cart = CartesianFilterParameters(
        barrier=barrier,
        tank=tank,
        dof=int(v["dof"]),
        stiffness=np.asarray(v["stiffness"], dtype=float),
        damping=None if damping.size == 0 else damping,
        protected=protected,
        # closed_form solves the null-space QP only: in mode nullspace the Cartesian filter is
        # not run (its planner's gains are still reported), so it keeps the default solver
        solver="proxsuite" if v["solver"] == "closed_form" and v["mode"] == "nullspace" else str(v["solver"]),
    )
    d_n = float(v["nullspace_damping"])
    ns = NullspaceFilterParameters(
        barrier=barrier,
        tank=tank,
        nullspace_stiffness=float(v["nullspace_stiffness"]),
        nullspace_damping=None if d_n < 0 else d_n,
        beta=float(v["beta"]),
        activation_distance=float(v["activation_distance"]),
        solver=str(v["solver"]),
    )
    fb = FallbackParameters(
        np.asarray(v["fallback_joint_damping"], dtype=float), float(v["fallback_nullspace_damping"])
    )
    reasons = cart.validate() + [r for r in ns.validate() if r not in cart.validate()] + fb.validate()
    if reasons:
        raise ValueError("; ".join(dict.fromkeys(reasons)))
    return cart, ns, fb


def parameter_obstacles(v: Mapping[str, Any]) -> list[Any]:
    """The obstacles of ``sphere_obstacles``, ``capsule_obstacles`` and ``obstacle_names``."""
    names = [str(n) for n in v["obstacle_names"] if str(n)]
    n_s, n_c = len(v["sphere_obstacles"]) // 4, len(v["capsule_obstacles"]) // 7
    if names and len(names) != n_s + n_c:
        raise ValueError(f"obstacle_names lists {len(names)} names for {n_s + n_c} obstacles")
    spheres = obstacles_from_flat("sphere", list(v["sphere_obstacles"]), names[:n_s] or None)
    capsules = obstacles_from_flat("capsule", list(v["capsule_obstacles"]), names[n_s:] or None)
    return spheres + capsules


class SafetyFilterStage(Stage[SafetyFilterInput, SafetyFilterOutput]):
    """Papers IV and V's filters between a nominal controller and the robot, one ``step`` per nominal."""

    def __init__(self, values: Mapping[str, Any], model: RobotModel | None = None) -> None:
        self.model = model or RobotModel()
        self.capsules = RobotCapsules(self.model)
        self.posture = MidRangePosture(self.model)
        self._values: dict[str, Any] = {}
        self.tracker = ObstacleTracker([])
        self.configure(values)  # ValueError on invalid start-up values
        self._q_D: np.ndarray | None = None
        self.pass_through = 0
        self.filtered = 0

    # -- settings --------------------------------------------------------------------------
    def configure(self, values: Mapping[str, Any]) -> None:
        merged = {**self._values, **values}
        obstacles = None
        if not self._values or OBSTACLE_PARAMETERS & set(values):
            obstacles = parameter_obstacles(merged)  # ValueError -> nothing changed
        cart, ns, fb = filter_parameters(merged, self.model.description.urdf)
        self.enabled = bool(merged["enabled"])
        self.mode = str(merged["mode"])
        self.cartesian = CartesianSafetyFilter(cart, fb, model=self.model)
        self.nullspace = NullspaceSafetyFilter(ns, self.capsules, fb)
        self._ramp = ramp_schedule(merged["nullspace_ramp"])
        q_d = np.asarray(merged["q_desired"], dtype=float)
        self.q_desired_param = q_d if q_d.size else None
        self._values = merged
        if obstacles is not None:
            self.tracker.clear()
            for o in obstacles:
                self.tracker.set(o)

    @property
    def values(self) -> dict[str, Any]:
        return dict(self._values)

    def move_obstacle(self, name: str, center: np.ndarray, stamp_ns: int) -> None:
        """A new centre of a known obstacle at ``stamp_ns`` (``KeyError`` for an unknown name)."""
        self.tracker.update_center(name, np.asarray(center, dtype=float), stamp_ns)

    @property
    def needs_state(self) -> bool:
        """Whether the next step reads the joint state (not when it passes the nominal through)."""
        return self.enabled and bool(self.tracker.names)

    @property
    def fallback_count(self) -> int:
        return self.cartesian.fallback_count + self.nullspace.fallback_count

    @property
    def fallback_reasons(self) -> Counter[str]:
        return self.cartesian.fallback.counter.reasons + self.nullspace.fallback.counter.reasons

    # -- the cycle -------------------------------------------------------------------------
    def step(self, inputs: SafetyFilterInput) -> SafetyFilterOutput:
        tau_nom = inputs.tau_nominal
        obstacles = self.tracker.snapshot()
        if not self.enabled or not obstacles:
            self.pass_through += 1
            status = "disabled" if not self.enabled else "inactive"
            return self._output(inputs.stamp_ns, tau_nom, False, np.inf, False, False, status, 0.0, obstacles)
        q, dq = inputs.q, inputs.dq
        if q is None or dq is None:
            raise ValueError("the filter needs the joint state of the nominal's stamp")
        dyn = self.model.compute(q, dq, drift=True)
        tau = tau_nom
        h_all: list[float] = []
        active = fell_back = False
        status = "inactive"
        solve = 0.0
        cart = ns = None
        if self.mode in ("cartesian", "both"):
            cart = self.cartesian.compute(
                CartesianFilterInputs(q, dq, dyn, tau, inputs.tau_external, obstacles, inputs.pose_error)
            )
            tau = cart.tau
            h_all += cart.h.tolist()
            active |= cart.active
            fell_back |= cart.fallback
            status = cart.qp_status
            solve += cart.solve_time
        if self.mode in ("nullspace", "both"):
            q_D = self._desired_posture(q, dyn)
            k_n = None
            if self._ramp is not None:
                k_n = self.nullspace.k_n * ramp_gain(inputs.stamp_ns * 1e-9, self._ramp)
            ns = self.nullspace.compute(
                NullspaceFilterInputs(q, dq, dyn, tau, inputs.tau_external, q_D, obstacles, k_n)
            )
            tau = ns.tau
            h_all += ns.h.tolist()
            active |= ns.active
            fell_back |= ns.fallback
            if ns.qp_status != "inactive":
                status = ns.qp_status
            solve += ns.solve_time
        filtered = active or fell_back
        if filtered:
            self.filtered += 1
        else:
            self.pass_through += 1
            tau = tau_nom  # the nominal torque, unchanged
        return self._output(
            inputs.stamp_ns,
            tau,
            filtered,
            min(h_all, default=float("inf")),
            active,
            fell_back,
            status,
            solve,
            obstacles,
            cart,
            ns,
            h_all,
        )

    def _desired_posture(self, q: np.ndarray, dyn: Any) -> np.ndarray:
        """``q_D``: the parameter, else Eq. 16 for the current EE pose (20 iterations, then 2)."""
        if self.q_desired_param is not None:
            return self.q_desired_param
        start = q if self._q_D is None else self._q_D
        iterations = 20 if self._q_D is None else 2
        self._q_D = self.posture.track(dyn.position, dyn.rotation, start, iterations).q
        return self._q_D

    def _output(
        self,
        stamp: int,
        tau: np.ndarray,
        filtered: bool,
        h_min: float,
        active: bool,
        fell_back: bool,
        status: str,
        solve: float,
        obstacles: tuple[MovingObstacle, ...],
        cart: CartesianFilterOutputs | None = None,
        ns: NullspaceFilterOutputs | None = None,
        h_all: Sequence[float] = (),
    ) -> SafetyFilterOutput:
        K = cart.stiffness if cart is not None else self.cartesian.planner.K
        D = cart.damping if cart is not None else self.cartesian.planner.D
        if ns is not None:
            tank = ns.tank.energy
        else:
            tank = cart.tank_energy if cart is not None else self.cartesian.tank.energy
        k_n = ns.stiffness if ns is not None else self.nullspace.k_n
        d_n = ns.damping if ns is not None else self.nullspace.d_n
        row = [
            h_min,
            float(active),
            float(fell_back),
            QP_STATUS_CODES.get(status, 2.0),
            solve,
            tank,
            *K,
            *D,
            k_n,
            d_n,
            float(self.fallback_count),
            *h_all,
        ]
        return SafetyFilterOutput(
            stamp,
            tau,
            filtered,
            h_min,
            active,
            fell_back,
            status,
            solve,
            np.asarray(row, dtype=float),
            obstacles,
            cart,
            ns,
        )

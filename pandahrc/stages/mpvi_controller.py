"""The MPVI controller's cycle: reference, human-force prediction, the one-step law (Paper VI).

Per joint state (stamp ``t``, ``q``, ``dq``) and the latest external-force estimate (force ON the
robot at the EE, base frame):

1. model terms at ``(q, dq)``; on the first state the law's reset (torque history, posture =
   ``q``, empty force history, cold QP); a reference not yet given is the current position held,
   with the current orientation;
2. the reference ``rho_d(t)`` (Eq. 74 or any time-indexed path, linear between its stamps) and
   the orientation of the path pose active at ``t``;
3. the law (:class:`pandahrc.mpvi.MpviController`, Paper VI Eq. 44 with the first input
   applied; with ``mode = one_step`` the 1-step SCBF baseline of Paper IV Eq. 47 in the same
   shell): ``tau = J^T F + null-space posture + C dq``.

A mode change hands the torque history and the force history over (bumpless); any other change
of the parameters reconfigures the law in place (a new QP, cold, when its dimensions or its
``solver`` change).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from pandahrc.geometry import Sphere
from pandahrc.model.dynamics import Dynamics, RobotModel
from pandahrc.mpvi.controller import (
    MpviController,
    MpviInputs,
    MpviOutputs,
    OneStepController,
    orientation_of,
)
from pandahrc.mpvi.parameters import MpviParameters
from pandahrc.mpvi.reference import PathReference
from pandahrc.stages.base import Stage

MAX_OBSTACLES = 64
"""Obstacle spheres the law takes (one barrier row each per horizon step)."""


class MpviInput(NamedTuple):
    """A measured joint state and the external-force estimate the node holds when it arrives."""

    stamp_ns: int
    q: np.ndarray  # (7,) rad
    dq: np.ndarray  # (7,) rad/s
    force_ext: np.ndarray  # (3,) estimated force ON the robot at the EE, base frame [N]


class MpviCommand(NamedTuple):
    """The torque answering a state and what the node publishes about it."""

    stamp_ns: int
    tau: np.ndarray  # (7,) Nm, without gravity
    law: MpviOutputs  # force, reference force, correction, h, prediction, QP status, times
    position: np.ndarray  # (3,) rho, the EE position of the model at q [m]
    dynamics_time: float  # wall time of the rigid-body terms at (q, dq) [s]

    def status(self) -> np.ndarray:
        """``~/status``: F, F_ref, F - F_ref [N], h [m], F_hat at the last horizon step [N], QP
        status, solve time, step time [s], iterations, fallbacks."""
        out = self.law
        return np.array(
            [
                *out.force[:3],
                *out.force_reference[:3],
                *out.correction,
                out.h,
                *out.predicted_force[-1],
                float(int(out.status)),
                out.solve_time,
                out.step_time,
                float(out.iterations),
                float(out.fallbacks),
            ],
            dtype=float,
        )


def obstacle_array_reason(values: Sequence[float]) -> str | None:
    """Why ``[x, y, z, radius] * n`` is refused as the obstacle spheres (None: accepted)."""
    values = list(values)
    if len(values) % 4:
        return f"needs [x, y, z, radius] per obstacle (a multiple of 4 values), got {len(values)}"
    if len(values) > 4 * MAX_OBSTACLES:
        return f"needs at most {MAX_OBSTACLES} obstacles (one barrier row each), got {len(values) // 4}"
    arr = np.asarray(values, dtype=float)
    if arr.size and not (np.all(np.isfinite(arr)) and np.all(np.abs(arr) <= 10.0)):
        return "needs finite values in [-10, 10] m"
    return None


def spheres(values: Sequence[float]) -> tuple[Sphere, ...]:
    """``[x, y, z, radius] * n`` as the obstacle spheres of :class:`MpviParameters`."""
    arr = np.asarray(list(values), dtype=float).reshape(-1, 4)
    return tuple(Sphere(f"obstacle{i}", row[:3], float(row[3])) for i, row in enumerate(arr))


def parameters_from_values(values: Mapping[str, Any]) -> MpviParameters:
    """The node's parameter values -> :class:`MpviParameters` (not yet validated; 0 damping is
    ``2 sqrt(K)``, 0 ``max_correction`` no bound)."""
    dt, dr = float(values["translational_damping"]), float(values["rotational_damping"])
    mc = float(values["max_correction"])
    return MpviParameters(
        horizon=values["horizon"],
        step=float(values["step"]),
        q_position=float(values["q_position"]),
        q_velocity=float(values["q_velocity"]),
        r_input=float(values["r_input"]),
        gamma=float(values["gamma"]),
        safety_distance=float(values["safety_distance"]),
        obstacles=spheres(values["obstacles"]),
        protected_geometry=str(values["protected_geometry"]),
        protection_clearance=float(values["protection_clearance"]),
        predictor=str(values["predictor"]),
        slope_samples=values["slope_samples"],
        slope_sample_period=float(values["slope_sample_period"]),
        linearization=str(values["linearization"]),
        max_correction=math.inf if mc == 0.0 else mc,
        instant_constraint=bool(values["instant_constraint"]),
        instant_gain=float(values["instant_gain"]),
        instant_margin=float(values["instant_margin"]),
        model_tolerance=float(values["model_tolerance"]),
        translational_stiffness=float(values["translational_stiffness"]),
        translational_damping=None if dt == 0.0 else dt,
        rotational_stiffness=float(values["rotational_stiffness"]),
        rotational_damping=None if dr == 0.0 else dr,
        nullspace_stiffness=float(values["nullspace_stiffness"]),
        delta_tau_max=float(values["delta_tau_max"]),
        baseline_braking_acceleration=float(values["baseline_braking_acceleration"]),
        baseline_exponent=values["baseline_exponent"],
        baseline_realization=str(values["baseline_realization"]),
        baseline_max_gain_factor=float(values["baseline_max_gain_factor"]),
        baseline_min_stiffness_fraction=float(values["baseline_min_stiffness_fraction"]),
        reference_velocity_feedforward=bool(values["reference_velocity_feedforward"]),
        solver=str(values["solver"]),
    )


_NOT_A_NODE_PARAMETER = ("solver_eps", "solver_max_iter")


def values_from_parameters(params: MpviParameters, mode: str = "mpvi") -> dict[str, Any]:
    """The node's parameter values for ``params`` (the inverse of :func:`parameters_from_values`);
    ``ValueError`` for a setting the node has no parameter for."""
    default = MpviParameters()
    fixed = [k for k in _NOT_A_NODE_PARAMETER if getattr(params, k) != getattr(default, k)]
    if fixed or params.instant_gain is None:
        raise ValueError(f"the mpvi_controller node has no parameter for {fixed or ['instant_gain: null']}")
    obstacles = [float(v) for o in params.obstacles for v in (*o.center, o.radius)]
    return {
        "mode": mode,
        "horizon": int(params.horizon),
        "step": float(params.step),
        "q_position": float(params.q_position),
        "q_velocity": float(params.q_velocity),
        "r_input": float(params.r_input),
        "gamma": float(params.gamma),
        "safety_distance": float(params.safety_distance),
        "obstacles": obstacles,
        "protected_geometry": str(params.protected_geometry),
        "protection_clearance": float(params.protection_clearance),
        "predictor": str(params.predictor),
        "slope_samples": int(params.slope_samples),
        "slope_sample_period": float(params.slope_sample_period),
        "linearization": str(params.linearization),
        "max_correction": 0.0 if math.isinf(params.max_correction) else float(params.max_correction),
        "instant_constraint": bool(params.instant_constraint),
        "instant_gain": float(params.instant_gain),
        "instant_margin": float(params.instant_margin),
        "model_tolerance": float(params.model_tolerance),
        "translational_stiffness": float(params.translational_stiffness),
        "rotational_stiffness": float(params.rotational_stiffness),
        "translational_damping": float(params.translational_damping or 0.0),
        "rotational_damping": float(params.rotational_damping or 0.0),
        "nullspace_stiffness": float(params.nullspace_stiffness),
        "delta_tau_max": float(params.delta_tau_max),
        "baseline_braking_acceleration": float(params.baseline_braking_acceleration),
        "baseline_exponent": int(params.baseline_exponent),
        "baseline_realization": str(params.baseline_realization),
        "baseline_max_gain_factor": float(params.baseline_max_gain_factor),
        "baseline_min_stiffness_fraction": float(params.baseline_min_stiffness_fraction),
        "reference_velocity_feedforward": bool(params.reference_velocity_feedforward),
        "solver": str(params.solver),
    }


class MpviStage(Stage[MpviInput, MpviCommand]):
    """Reference, law and mode switch of ``mpvi_controller``, one ``step`` per state."""

    def __init__(self, values: Mapping[str, Any], model: RobotModel | None = None) -> None:
        self._values: dict[str, Any] = dict(values)
        params = parameters_from_values(self._values).check()  # ValueError: refused
        self._mode = str(self._values["mode"])
        self.model = model or RobotModel()
        self.law: MpviController = self._new_law(params)
        self._started = False
        self._reference: PathReference | None = None
        self._ref_orientations: np.ndarray | None = None
        self._orientation = np.array([0.0, 0.0, 0.0, 1.0])
        self.dynamics: Dynamics | None = None  # the model terms of the last state

    def _new_law(self, params: MpviParameters) -> MpviController:
        law = OneStepController if self._mode == "one_step" else MpviController
        return law(params, self.model)

    @property
    def params(self) -> MpviParameters:
        return self.law.params

    def configure(self, values: Mapping[str, Any]) -> None:
        merged = {**self._values, **values}
        params = parameters_from_values(merged)
        reasons = params.validate()
        if reasons:
            raise ValueError("; ".join(reasons))
        mode = str(merged["mode"])
        if mode != self._mode:
            self._mode = mode
            new_law = self._new_law(params)  # built first, swapped below
            if self._started:
                new_law.take_over(self.law)
            self.law = new_law
        else:
            self.law.reconfigure(params)
        self._values = merged

    def set_equilibrium(self, position: np.ndarray, quaternion_xyzw: np.ndarray) -> None:
        """A fixed reference (``~/equilibrium_pose``)."""
        self._reference = PathReference.fixed(np.asarray(position, dtype=float))
        self._ref_orientations = None
        self._orientation = np.asarray(quaternion_xyzw, dtype=float)

    def set_reference(
        self, times_ns: Sequence[int], positions: Sequence[np.ndarray], orientations: Sequence[np.ndarray]
    ) -> None:
        """A time-indexed reference (``~/reference_trajectory``): positions linear between the
        stamps, the orientation of the latest pose; ``ValueError`` for an empty or invalid path."""
        if len(times_ns) == 0:
            raise ValueError("empty path")
        reference = PathReference(np.array([t * 1e-9 for t in times_ns]), np.array(positions, dtype=float))
        self._reference = reference
        self._ref_orientations = np.array(orientations, dtype=float)

    def set_obstacles(self, values: Sequence[float]) -> None:
        """Replace the obstacle spheres (``[x, y, z, radius] * n``; a new count rebuilds the QP)."""
        reason = obstacle_array_reason(values)
        if reason is not None:
            raise ValueError(reason)
        self.law.reconfigure(self.law.params.with_changes(obstacles=spheres(values)))

    def step(self, inputs: MpviInput) -> MpviCommand:
        q, dq, stamp = inputs.q, inputs.dq, inputs.stamp_ns
        t = stamp * 1e-9
        t0 = time.perf_counter()
        dyn = self.model.compute(q, dq)
        dynamics_time = time.perf_counter() - t0
        self.dynamics = dyn
        if not self._started:
            if self._reference is None:
                self._reference = PathReference.fixed(dyn.position.copy())
                self._orientation = orientation_of(dyn)
            self.law.reset(MpviInputs(q, dq, dyn, t, self._reference, self._orientation, inputs.force_ext))
            self._started = True
        if self._ref_orientations is not None and self._reference is not None:
            i = int(np.searchsorted(self._reference.times, t, side="right")) - 1
            self._orientation = self._ref_orientations[max(i, 0)]
        assert self._reference is not None  # set on the first state above
        out = self.law.compute(
            MpviInputs(q, dq, dyn, t, self._reference, self._orientation, inputs.force_ext)
        )
        return MpviCommand(stamp, out.tau, out, dyn.position, dynamics_time)

"""The peg-in-hole task of Paper II Sec. 3.2: a box with a narrow hole, reference trajectories.

The peg is the closed gripper's two fingers (the scene module attaches geometry only to the
world or to mocap bodies, so the fingers' capsules, 30 x 60 mm in x/y, 38 mm below the hand,
stand in for the peg; their tip is ``tip_below_tcp`` = 15 mm below the TCP). The box itself is
the scenario's ``scene`` block (box primitives around a hole); the ``task`` block repeats the
hole's numbers the trajectories need (a test checks both agree):

.. code-block:: yaml

    task:
      hole: [0.5, 0.0]           # hole axis x, y [m]
      hole_half: [0.019, 0.034]  # hole half-widths x, y [m] (4 mm clearance around the fingers)
      box_half: [0.10, 0.10]     # outer half-size x, y [m]
      top: 0.20                  # box top z [m]
      depth: 0.05                # hole depth [m]
      tip_below_tcp: 0.015       # fingertip below the TCP [m]
      starts: [[0.40, -0.12, 0.40], ...]   # TCP start positions [m]

Reference trajectories (TCP position, constant downward orientation), minimum-jerk segments,
from almost ideal to flawed, with per-draw randomness from a seeded generator:

- ``approach``: moves to the pre-insertion pose above the hole and stays (free motion only);
- ``ideal``: descends on the hole axis (offset <= 1.5 mm): an insertion without contact;
- ``rim``: 5-9 mm off the axis: the rounded fingertips hit the rim and slide in;
- ``top``: 25-50 mm off: lands on the box top and keeps pressing (stuck without help);
- ``top_slide``: lands on the top 25-40 mm off, then the reference slides over to the hole and
  the peg finds its way in with no human input;
- ``side``: comes in 20 mm below the top from outside the box and runs into its side wall
  (stuck without help).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from pandahrc.control.orientation import matrix_from_quat
from pandahrc.model.dynamics import RobotModel
from pandahrc.model.inverse_kinematics import solve_pose
from pandahrc.model.limits import Q_READY
from pandahrc.operator.minimum_jerk import minimum_jerk

TRAJECTORIES = ("approach", "ideal", "rim", "top", "top_slide", "side")
#: Trajectories whose reference makes the peg hit the box (a collision event is expected).
COLLIDING = ("rim", "top", "top_slide", "side")


@dataclass(frozen=True)
class PegInHoleTask:
    hole: np.ndarray  # (2,) x, y [m]
    hole_half: np.ndarray  # (2,) [m]
    box_half: np.ndarray  # (2,) [m]
    top: float  # [m]
    depth: float  # [m]
    tip_below_tcp: float  # [m]
    starts: tuple[np.ndarray, ...]  # TCP start positions [m]

    @classmethod
    def from_mapping(cls, spec: Mapping[str, Any]) -> PegInHoleTask:
        try:
            starts = tuple(np.asarray(s, dtype=float).reshape(3) for s in spec["starts"])
            task = cls(
                hole=np.asarray(spec["hole"], dtype=float).reshape(2),
                hole_half=np.asarray(spec["hole_half"], dtype=float).reshape(2),
                box_half=np.asarray(spec["box_half"], dtype=float).reshape(2),
                top=float(spec["top"]),
                depth=float(spec["depth"]),
                tip_below_tcp=float(spec.get("tip_below_tcp", 0.015)),
                starts=starts,
            )
        except KeyError as exc:
            raise ValueError(f"task block needs {exc.args[0]!r}") from None
        if not starts:
            raise ValueError("task.starts needs at least one start position")
        if np.any(task.hole_half <= 0) or np.any(task.box_half <= task.hole_half):
            raise ValueError("task: need 0 < hole_half < box_half")
        return task

    def tcp_z(self, tip_z: float) -> float:
        return tip_z + self.tip_below_tcp


#: The downward TCP orientation of Q_READY (hand x = base x, fingers spread along base y).
DOWN = np.array([1.0, 0.0, 0.0, 0.0])


class ReferenceTrajectory:
    """Piecewise minimum-jerk TCP path through ``waypoints`` with segment ``durations``; then holds."""

    def __init__(
        self,
        waypoints: list[np.ndarray],
        durations: list[float],
        orientation: np.ndarray = DOWN,
        kind: str = "",
    ) -> None:
        if len(waypoints) != len(durations) + 1:
            raise ValueError("need one duration per segment")
        self.waypoints = [np.asarray(w, dtype=float) for w in waypoints]
        self.durations = [float(d) for d in durations]
        self.starts = np.concatenate([[0.0], np.cumsum(self.durations)])
        self.orientation = np.asarray(orientation, dtype=float)
        self.kind = kind

    @property
    def duration(self) -> float:
        return float(self.starts[-1])

    def segment_start(self, index: int) -> float:
        """Start time of segment ``index`` [s]."""
        return float(self.starts[index])

    def position(self, t: float) -> np.ndarray:
        i = int(np.searchsorted(self.starts, t, side="right")) - 1
        if i >= len(self.durations):
            return self.waypoints[-1].copy()
        i = max(i, 0)
        a, b = self.waypoints[i], self.waypoints[i + 1]
        return minimum_jerk(a, b, self.durations[i], t - self.starts[i])[0]


def _horizontal(rng: np.random.Generator) -> np.ndarray:
    a = rng.uniform(0.0, 2.0 * np.pi)
    return np.array([np.cos(a), np.sin(a)])


def make_trajectory(
    task: PegInHoleTask, kind: str, start: np.ndarray, rng: np.random.Generator
) -> ReferenceTrajectory:
    """A reference of type ``kind`` (see module doc) from TCP ``start`` [m]."""
    if kind not in TRAJECTORIES:
        raise ValueError(f"trajectory {kind!r} not in {TRAJECTORIES}")
    start = np.asarray(start, dtype=float)
    hole = task.hole
    above = task.tcp_z(task.top + rng.uniform(0.035, 0.05))
    bottom = task.tcp_z(task.top - rng.uniform(0.02, 0.03))
    t_approach = rng.uniform(1.0, 1.3)
    t_descent = rng.uniform(0.8, 1.1)
    if kind == "approach":
        xy = hole + rng.uniform(0.0, 0.0015) * _horizontal(rng)
        return ReferenceTrajectory([start, np.array([*xy, above])], [t_approach + 0.3], kind=kind)
    if kind in ("ideal", "rim", "top"):
        offset = {"ideal": (0.0, 0.0015), "rim": (0.005, 0.009), "top": (0.025, 0.05)}[kind]
        xy = hole + rng.uniform(*offset) * _horizontal(rng)
        pts = [start, np.array([*xy, above]), np.array([*xy, bottom])]
        return ReferenceTrajectory(pts, [t_approach, t_descent], kind=kind)
    if kind == "top_slide":
        xy = hole + rng.uniform(0.025, 0.04) * _horizontal(rng)
        low = task.tcp_z(task.top - 0.01)
        pts = [
            start,
            np.array([*xy, above]),
            np.array([*xy, low]),
            np.array([*hole, low]),
            np.array([*hole, bottom]),
        ]
        return ReferenceTrajectory(pts, [t_approach, 0.6 * t_descent, rng.uniform(0.7, 1.0), 0.5], kind=kind)
    # side: outside the box on the start's side, 20 mm below the top, then straight at the hole
    d = start[:2] - hole
    d = d / np.linalg.norm(d) if np.linalg.norm(d) > 1e-6 else np.array([-1.0, 0.0])
    outside = hole + d * (float(np.max(task.box_half)) + rng.uniform(0.06, 0.08))
    low = task.tcp_z(task.top - rng.uniform(0.015, 0.025))
    pts = [start, np.array([*outside, above + 0.02]), np.array([*outside, low]), np.array([*hole, low])]
    return ReferenceTrajectory(pts, [t_approach, 0.6, rng.uniform(0.9, 1.2)], kind=kind)


def solve_ik(
    model: RobotModel,
    position: np.ndarray,
    orientation: np.ndarray = DOWN,
    q_seed: np.ndarray | None = None,
    iterations: int = 200,
) -> np.ndarray:
    """Joint angles placing the TCP at ``position`` with ``orientation`` [x,y,z,w], near ``Q_READY``
    (:func:`pandahrc.model.inverse_kinematics.solve_pose` from ``q_seed``, default ``Q_READY``).

    Raises :class:`ValueError` if the pose is not reached within 0.1 mm / 1 mrad inside the limits.
    """
    start = np.array(Q_READY if q_seed is None else q_seed, dtype=float)
    target = np.asarray(position, dtype=float)
    got = solve_pose(
        model,
        target,
        matrix_from_quat(np.asarray(orientation, dtype=float)),
        start,
        Q_READY,
        iterations=iterations,
        damping=0.01,
        margin=0.05,
        stop=(1e-4, 1e-3),
        tolerance=(1e-4, 1e-3),
    )
    if not got.converged:
        raise ValueError(
            f"IK did not reach TCP {target.tolist()} (residual {got.position_error:.2e} m, "
            f"{got.orientation_error:.2e} rad)"
        )
    return got.q


__all__ = [
    "COLLIDING",
    "DOWN",
    "TRAJECTORIES",
    "PegInHoleTask",
    "ReferenceTrajectory",
    "make_trajectory",
    "solve_ik",
]

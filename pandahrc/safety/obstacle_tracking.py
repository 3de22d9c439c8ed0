"""Obstacles as the filters see them: a shape from :mod:`pandahrc.geometry` plus its velocity.

The barrier of Paper IV Eq. 31 / Paper V Eq. 31 is written for a static obstacle; for a tracked,
moving one (a head) the physically consistent reading uses the velocity of the robot point
*relative* to the obstacle, ``v = v_point - v_o``, and ``dh/dt`` the relative acceleration
``a_point - a_o`` (``a_o`` is zero unless known, e.g. a scripted head). With ``v_o = a_o = 0`` this is
exactly the paper's barrier.

:class:`ObstacleTracker` keeps the newest pose of each named obstacle (updated at run time from
a topic) and estimates its velocity and acceleration by low-pass-filtered finite differences of
the poses (a scripted head accelerates at a few m/s^2: the barrier's derivative needs ``a_o``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pandahrc.geometry import Capsule, Obstacle, Sphere


@dataclass(frozen=True)
class MovingObstacle:
    """A shape and its translational velocity [m/s] (base frame)."""

    shape: Obstacle
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))  # [m/s^2]; zero when not known

    @property
    def name(self) -> str:
        return self.shape.name

    @property
    def radius(self) -> float:
        return float(self.shape.radius)

    def closest_to_point(self, p: np.ndarray) -> np.ndarray:
        """Point ``rho_o`` of the obstacle's axis closest to ``p`` (the centre for a sphere) [m]."""
        d, normal, _ = self.shape.distance_to_point(p)
        return p - (d + self.shape.radius) * normal

    def closest_to_segment(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(rho_i on [a, b], rho_o on the obstacle axis)``, the closest pair [m]."""
        d, normal, c_seg = self.shape.distance_to_segment(a, b)
        return c_seg, c_seg - (d + self.shape.radius) * normal


def obstacles_from_flat(kind: str, values: list[float], names: list[str] | None = None) -> list[Obstacle]:
    """Flat parameter arrays: spheres ``[x, y, z, r] * n``, capsules ``[ax, ay, az, bx, by, bz, r] * n``."""
    width = {"sphere": 4, "capsule": 7}[kind]
    if len(values) % width:
        raise ValueError(f"{kind} obstacles need {width} numbers each, got {len(values)} numbers")
    arr = np.asarray(values, dtype=float).reshape(-1, width)
    count = arr.shape[0]
    names = list(names or [])
    if names and len(names) != count:
        raise ValueError(f"{len(names)} names given for {count} {kind} obstacles")
    out: list[Obstacle] = []
    for i, row in enumerate(arr):
        name = names[i] if names else f"{kind}_{i}"
        if kind == "sphere":
            out.append(Sphere(name, row[:3], float(row[3])))
        else:
            out.append(Capsule(name, row[:3], row[3:6], float(row[6])))
    return out


class ObstacleTracker:
    """Newest pose per obstacle name and a filtered velocity estimate."""

    def __init__(
        self, obstacles: list[Obstacle] | tuple[Obstacle, ...] = (), velocity_filter: float = 0.2
    ) -> None:
        if not 0.0 < velocity_filter <= 1.0:
            raise ValueError(f"velocity_filter must be in (0, 1], got {velocity_filter}")
        self.velocity_filter = velocity_filter
        self._shapes: dict[str, Obstacle] = {}
        self._velocity: dict[str, np.ndarray] = {}
        self._acceleration: dict[str, np.ndarray] = {}
        self._raw_velocity: dict[str, np.ndarray] = {}
        self._stamp: dict[str, int] = {}
        self.updates = 0
        for obs in obstacles:
            self.set(obs)

    def set(self, obstacle: Obstacle) -> None:
        """Add or replace an obstacle (velocity reset to zero)."""
        self._shapes[obstacle.name] = obstacle
        self._velocity[obstacle.name] = np.zeros(3)
        self._acceleration[obstacle.name] = np.zeros(3)
        self._raw_velocity.pop(obstacle.name, None)
        self._stamp.pop(obstacle.name, None)

    def remove(self, name: str) -> None:
        for d in (self._shapes, self._velocity, self._acceleration, self._raw_velocity, self._stamp):
            d.pop(name, None)

    def clear(self) -> None:
        for d in (self._shapes, self._velocity, self._acceleration, self._raw_velocity, self._stamp):
            d.clear()

    def update_center(self, name: str, center: np.ndarray, stamp_ns: int) -> None:
        """Move obstacle ``name`` to ``center``; older stamps than the newest one are ignored."""
        if name not in self._shapes:
            raise KeyError(f"unknown obstacle {name!r}; known: {sorted(self._shapes)}")
        last = self._stamp.get(name)
        if last is not None and stamp_ns <= last:
            return
        old = self._shapes[name]
        new = old.moved(center)
        if last is not None:
            dt = (stamp_ns - last) * 1e-9
            raw = (np.asarray(new.center) - np.asarray(old.center)) / dt
            a = self.velocity_filter
            self._velocity[name] = a * raw + (1.0 - a) * self._velocity[name]
            prev = self._raw_velocity.get(name)
            if prev is not None:
                self._acceleration[name] = a * (raw - prev) / dt + (1.0 - a) * self._acceleration[name]
            self._raw_velocity[name] = raw
        self._shapes[name] = new
        self._stamp[name] = stamp_ns
        self.updates += 1

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._shapes)

    def snapshot(self) -> tuple[MovingObstacle, ...]:
        return tuple(
            MovingObstacle(s, self._velocity[n].copy(), self._acceleration[n].copy())
            for n, s in self._shapes.items()
        )

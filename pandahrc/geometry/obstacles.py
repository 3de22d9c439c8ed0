"""Obstacles: spheres and capsules (a person's head or arm), with distance queries.

``distance_to_point`` / ``distance_to_segment`` return the signed surface distance and the
unit normal pointing from the obstacle to the query (so ``d rho`` of Paper IV Eq. 25 is
``distance * normal`` measured from the obstacle surface). Poses can be updated at run time
(a tracked head moves): :meth:`moved` returns a new obstacle, obstacles are immutable.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from pandahrc.geometry.segments import closest_point_on_segment, closest_points_segment_segment


def _vec3(value: Any, what: str) -> np.ndarray:
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{what} must be 3 finite numbers, got {value!r}")
    return v


@dataclass(frozen=True)
class Sphere:
    name: str
    center: np.ndarray
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec3(self.center, f"obstacle {self.name!r} center"))
        if not np.isfinite(self.radius) or self.radius < 0:
            raise ValueError(f"obstacle {self.name!r}: radius must be >= 0, got {self.radius}")

    def distance_to_point(self, p: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """(surface distance, unit normal obstacle->p, closest point on the obstacle axis)."""
        diff = p - self.center
        n = float(np.linalg.norm(diff))
        normal = diff / n if n > 1e-12 else np.array([0.0, 0.0, 1.0])
        return n - self.radius, normal, self.center.copy()

    def distance_to_segment(self, a: np.ndarray, b: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """(surface distance, unit normal obstacle->segment, closest point on the segment)."""
        c, _ = closest_point_on_segment(self.center, a, b)
        d, normal, _ = self.distance_to_point(c)
        return d, normal, c

    def moved(self, center: Any) -> Sphere:
        return replace(self, center=_vec3(center, "center"))


@dataclass(frozen=True)
class Capsule:
    name: str
    a: np.ndarray
    b: np.ndarray
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "a", _vec3(self.a, f"obstacle {self.name!r} a"))
        object.__setattr__(self, "b", _vec3(self.b, f"obstacle {self.name!r} b"))
        if not np.isfinite(self.radius) or self.radius < 0:
            raise ValueError(f"obstacle {self.name!r}: radius must be >= 0, got {self.radius}")

    @property
    def center(self) -> np.ndarray:
        return 0.5 * (self.a + self.b)

    def distance_to_point(self, p: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        c, _ = closest_point_on_segment(p, self.a, self.b)
        diff = p - c
        n = float(np.linalg.norm(diff))
        normal = diff / n if n > 1e-12 else np.array([0.0, 0.0, 1.0])
        return n - self.radius, normal, c

    def distance_to_segment(self, a: np.ndarray, b: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        c_obs, c_seg = closest_points_segment_segment(self.a, self.b, a, b)
        diff = c_seg - c_obs
        n = float(np.linalg.norm(diff))
        normal = diff / n if n > 1e-12 else np.array([0.0, 0.0, 1.0])
        return n - self.radius, normal, c_seg

    def moved(self, center: Any) -> Capsule:
        shift = _vec3(center, "center") - self.center
        return replace(self, a=self.a + shift, b=self.b + shift)


Obstacle = Sphere | Capsule


def obstacle_from_mapping(spec: Mapping[str, Any]) -> Obstacle:
    """``{name, type: sphere, center, radius}`` or ``{name, type: capsule, a, b, radius}``."""
    kind = spec.get("type", "sphere")
    name = str(spec.get("name", kind))
    if kind == "sphere":
        return Sphere(name, spec["center"], float(spec["radius"]))
    if kind == "capsule":
        return Capsule(name, spec["a"], spec["b"], float(spec["radius"]))
    raise ValueError(f"obstacle {name!r}: type {kind!r} must be sphere or capsule")

"""Capsule model of the Panda's links (Paper V Sec. 4.3, Fig. 1) and the closest point to an obstacle.

The capsules are the URDF's collision geometry (each link's collision is a cylinder plus two
end spheres, i.e. a capsule; :mod:`pandahrc.model.description`): one capsule per cylinder
element, axis ``[a, b]`` in the link frame. World poses come from pinocchio frame placements.
For each link the closest capsule to an obstacle gives ``rho_i`` (closest point on the capsule
axis), ``rho_o`` (closest point of the obstacle axis), the Jacobian ``J_i`` of the *material* point
of the link at ``rho_i`` (Eq. 31) and its drift ``dJ_i dq`` (classical acceleration at
``ddq = 0``), which Eq. 33 needs for ``d(J_i dq)/dt``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from pandahrc.geometry import Sphere
from pandahrc.model.dynamics import RobotModel
from pandahrc.safety.obstacle_tracking import MovingObstacle

#: The seven moving links of Paper V (i in 1..n); the hand is the Cartesian filter's concern.
DEFAULT_LINKS: tuple[str, ...] = tuple(f"panda_link{i}" for i in range(1, 8))


@dataclass(frozen=True)
class CapsuleGeometry:
    link: str
    a: np.ndarray  # axis end in the link frame [m]
    b: np.ndarray  # other axis end [m]
    radius: float  # [m]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """3-vector cross product (``np.cross`` costs ~20 us per call in its generic path)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    return pin.rpy.rpyToMatrix(r, p, y)


def link_capsules(urdf: str, links: Sequence[str] = DEFAULT_LINKS) -> list[CapsuleGeometry]:
    """Capsules of ``links`` from the URDF collision cylinders (end spheres are their caps)."""
    root = ET.fromstring(urdf)
    by_name = {link.get("name"): link for link in root.findall("link")}
    out: list[CapsuleGeometry] = []
    for name in links:
        if name not in by_name:
            raise ValueError(f"link {name!r} not in the URDF")
        for col in by_name[name].findall("collision"):
            geom = col.find("geometry")
            cyl = geom.find("cylinder") if geom is not None else None
            if cyl is None:
                continue
            origin = col.find("origin")
            xyz = np.array(
                [float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()]
            )
            rpy = [float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()]
            axis = _rpy_matrix(*rpy) @ np.array([0.0, 0.0, 1.0])
            half = 0.5 * float(cyl.get("length"))
            out.append(CapsuleGeometry(name, xyz - half * axis, xyz + half * axis, float(cyl.get("radius"))))
    return out


class LinkPoint(NamedTuple):
    """Closest point of one link to one obstacle; every field gives its meaning and unit."""

    link: str
    obstacle: str
    point: np.ndarray  # rho_i, closest point on the link's capsule axis (world) [m]
    obstacle_point: np.ndarray  # rho_o, closest point on the obstacle axis [m]
    radius: float  # capsule radius r_capsule,i [m]
    surface_distance: float  # |rho_i - rho_o| - r_capsule - r_obstacle [m]
    jacobian: np.ndarray  # (3, 7) J_i of the material point at rho_i [m/rad]
    drift: np.ndarray  # (3,) dJ_i dq, acceleration of that point at ddq = 0 [m/s^2]
    velocity: np.ndarray  # (3,) J_i dq [m/s]


class RobotCapsules:
    """World capsules at ``q`` and closest points; owns its pinocchio data (not the dynamics')."""

    def __init__(self, model: RobotModel | None = None, links: Sequence[str] = DEFAULT_LINKS) -> None:
        self.robot = model or RobotModel()
        self.model = self.robot.model
        self.data = self.model.createData()
        self.capsules = link_capsules(self.robot.description.urdf, links)
        self.links = tuple(links)
        self._frame = {name: self.model.getFrameId(name) for name in self.links}
        self._world: list[tuple[np.ndarray, np.ndarray]] = []
        self._zeros = np.zeros(self.model.nv)
        # vectorised geometry: capsule i belongs to frame slot _slot[i]
        self._fids = [self._frame[name] for name in self.links]
        self._slot = np.array([self.links.index(c.link) for c in self.capsules])
        self._a_loc = np.array([c.a for c in self.capsules])
        self._b_loc = np.array([c.b for c in self.capsules])
        self._radius = np.array([c.radius for c in self.capsules])
        self._a_w = self._a_loc.copy()
        self._b_w = self._b_loc.copy()

    def update(self, q: np.ndarray, dq: np.ndarray) -> None:
        """Kinematics at ``(q, dq, ddq = 0)``: placements, Jacobians, drift accelerations."""
        m, d = self.model, self.data
        pin.forwardKinematics(m, d, q, dq, self._zeros)
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        R = np.array([d.oMf[f].rotation for f in self._fids])[self._slot]
        t = np.array([d.oMf[f].translation for f in self._fids])[self._slot]
        self._a_w = np.einsum("nij,nj->ni", R, self._a_loc) + t
        self._b_w = np.einsum("nij,nj->ni", R, self._b_loc) + t
        self._world = list(zip(self._a_w, self._b_w, strict=True))

    def segments(self) -> list[tuple[str, np.ndarray, np.ndarray, float]]:
        """``(link, a_world, b_world, radius)`` of every capsule at the last :meth:`update`."""
        return [(c.link, a, b, c.radius) for c, (a, b) in zip(self.capsules, self._world, strict=True)]

    def point_kinematics(self, link: str, point: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(J_i (3, 7), dJ_i dq (3,))`` of the material point of ``link`` at ``point`` (world)."""
        m, d = self.model, self.data
        fid = self._frame[link]
        Jf = pin.getFrameJacobian(m, d, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        r = point - d.oMf[fid].translation
        J = Jf[:3] - pin.skew(r) @ Jf[3:]
        acc = pin.getFrameClassicalAcceleration(m, d, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        vel = pin.getFrameVelocity(m, d, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        w = vel.angular
        drift = acc.linear + _cross(acc.angular, r) + _cross(w, _cross(w, r))
        return J, drift

    def closest_points(
        self, obstacle: MovingObstacle, dq: np.ndarray, max_surface_distance: float = np.inf
    ) -> list[LinkPoint]:
        """One :class:`LinkPoint` per link (its closest capsule) within ``max_surface_distance``."""
        best: dict[str, tuple[float, np.ndarray, np.ndarray, float]] = {}
        if isinstance(obstacle.shape, Sphere):  # vectorised point-segment distances
            c = obstacle.shape.center
            ab = self._b_w - self._a_w
            s = np.clip(np.einsum("ij,ij->i", c - self._a_w, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
            p_link = self._a_w + s[:, None] * ab
            dist = np.linalg.norm(p_link - c, axis=1) - self._radius - obstacle.radius
            for i in np.flatnonzero(dist <= max_surface_distance):
                link = self.capsules[i].link
                if link not in best or dist[i] < best[link][0]:
                    best[link] = (float(dist[i]), p_link[i], c, float(self._radius[i]))
        else:
            for cap, (a, b) in zip(self.capsules, self._world, strict=True):
                p_l, p_o = obstacle.closest_to_segment(a, b)
                d_i = float(np.linalg.norm(p_l - p_o)) - cap.radius - obstacle.radius
                if d_i <= max_surface_distance and (cap.link not in best or d_i < best[cap.link][0]):
                    best[cap.link] = (d_i, p_l, p_o, cap.radius)
        out = []
        for link in self.links:
            if link not in best:
                continue
            dist, p_link, p_obs, radius = best[link]
            J, drift = self.point_kinematics(link, p_link, dq)
            out.append(LinkPoint(link, obstacle.name, p_link, p_obs, radius, dist, J, drift, J @ dq))
        return out

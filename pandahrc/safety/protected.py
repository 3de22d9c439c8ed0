"""The robot geometry a barrier protects: spheres or capsules on robot frames.

Paper IV (Eqs. 25-31) and Paper VI (Eq. 25) protect one point, the EE (TCP), with a robot radius
``r_rb`` (``D_s = r_rb + r_o``). The Panda hand is about 20 cm across and its fingers reach 1.5 cm
past the TCP, so an object near the palm or a finger is not seen by a TCP barrier. This module
names the protected primitives; every primitive ``i`` gives its own barrier row per obstacle
(Paper V's construction for the links, Sec. 4.3: ``rho_i`` the closest point of primitive ``i``'s
axis, ``D_s,i = r_i + r_o + clearance``), which goes beyond Papers IV and VI (they have the TCP row
only) because the object must not be touched by any part of the hand.

- :func:`tcp_sphere`: the papers' protected point, a sphere of radius ``r_rb`` at the TCP;
- :func:`hand_geometry`: the URDF collision capsules of ``panda_hand`` and both fingers, the same
  geometry MuJoCo collides with (:mod:`pandahrc.plant.scene`) and the null-space filter of
  Paper V uses for the links (:func:`pandahrc.safety.capsules.link_capsules`).

``clearance`` is the surface distance kept between every primitive and every obstacle surface;
an obstacle's size is its own (the scene's), so no separate safety distance can disagree with it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from pandahrc.geometry import Capsule, Obstacle, Sphere
from pandahrc.model.description import EE_FRAME
from pandahrc.model.dynamics import RobotModel
from pandahrc.safety.barrier import barrier_value
from pandahrc.safety.capsules import CapsuleGeometry, RobotCapsules, link_capsules
from pandahrc.safety.obstacle_tracking import MovingObstacle
from pandahrc.safety.parameters import BarrierParameters

#: Robot radius of the papers' TCP sphere, ``r_rb`` (Paper IV Sec. 4.2: D_s = 0.05 m = r_rb + r_o) [m]
TCP_RADIUS = 0.025
#: Links whose collision capsules enclose the hand and both fingers.
HAND_LINKS: tuple[str, ...] = ("panda_hand", "panda_leftfinger", "panda_rightfinger")
#: Names of the protected-geometry choices a scenario or node can ask for.
CHOICES = ("tcp", "hand")


@dataclass(frozen=True)
class ProtectedGeometry:
    """Primitives (spheres ``a == b`` or capsules, frame coordinates) and the kept clearance [m]."""

    primitives: tuple[CapsuleGeometry, ...]
    clearance: float = 0.0  # surface distance kept to every obstacle surface [m], >= 0
    name: str = "custom"

    def validate(self) -> list[str]:
        reasons = []
        if not self.primitives:
            reasons.append("protected geometry needs at least one primitive")
        for p in self.primitives:
            ends = np.concatenate([np.asarray(p.a, dtype=float), np.asarray(p.b, dtype=float)])
            if ends.shape != (6,) or not np.all(np.isfinite(ends)):
                reasons.append(f"primitive on {p.link!r}: ends must be two finite 3-vectors")
            if not np.isfinite(p.radius) or p.radius < 0.0:
                reasons.append(f"primitive on {p.link!r}: radius must be >= 0 m, got {p.radius}")
        if not np.isfinite(self.clearance) or self.clearance < 0.0:
            reasons.append(f"clearance must be >= 0 m, got {self.clearance}")
        return reasons

    def check(self) -> None:
        reasons = self.validate()
        if reasons:
            raise ValueError("invalid ProtectedGeometry: " + "; ".join(reasons))

    @property
    def is_tcp_sphere(self) -> bool:
        """One sphere centred on the TCP frame origin: the papers' protected point."""
        if len(self.primitives) != 1:
            return False
        p = self.primitives[0]
        return p.link == EE_FRAME and not np.any(p.a) and not np.any(p.b)

    @property
    def tcp_radius(self) -> float:
        """``r_rb`` of the TCP sphere (only when :attr:`is_tcp_sphere`)."""
        if not self.is_tcp_sphere:
            raise ValueError(f"protected geometry {self.name!r} is not the TCP sphere")
        return float(self.primitives[0].radius)


def tcp_sphere(radius: float = TCP_RADIUS, clearance: float = 0.0) -> ProtectedGeometry:
    """The papers' protected point: a sphere of radius ``r_rb`` at the TCP."""
    zero = np.zeros(3)
    return ProtectedGeometry((CapsuleGeometry(EE_FRAME, zero, zero.copy(), float(radius)),), clearance, "tcp")


def hand_geometry(
    urdf: str | None = None, clearance: float = 0.0, links: Sequence[str] = HAND_LINKS
) -> ProtectedGeometry:
    """The collision capsules of ``links`` (the URDF's, so MuJoCo's): by default the hand and both
    fingers; MPVI's ``hand`` adds ``panda_link7`` (:data:`pandahrc.mpvi.protection.MPVI_HAND_LINKS`)."""
    if urdf is None:
        from pandahrc.model.description import load_description

        urdf = load_description().urdf
    return ProtectedGeometry(tuple(link_capsules(urdf, links)), clearance, "hand")


def protected_geometry(spec: Mapping[str, Any] | str | None) -> ProtectedGeometry:
    """From a scenario's ``protect`` block: ``{robot: tcp|hand, tcp_radius: r_rb, clearance: c}``.

    A bare string is the ``robot`` choice; ``None`` is the papers' TCP sphere.
    """
    spec = {"robot": spec} if isinstance(spec, str) else dict(spec or {})
    unknown = sorted(set(spec) - {"robot", "tcp_radius", "clearance", "objects"})
    if unknown:
        raise ValueError(f"protect: unknown keys {unknown} (robot, tcp_radius, clearance, objects)")
    robot = str(spec.get("robot", "tcp"))
    clearance = float(spec.get("clearance", 0.0))
    if robot == "tcp":
        geometry = tcp_sphere(float(spec.get("tcp_radius", TCP_RADIUS)), clearance)
    elif robot == "hand":
        geometry = hand_geometry(clearance=clearance)
    else:
        raise ValueError(f"protect.robot must be one of {CHOICES}, got {robot!r}")
    geometry.check()
    return geometry


def scene_obstacle(spec: Mapping[str, Any]) -> Obstacle:
    """The barrier obstacle of a scene object (``scene.objects`` entry): its own shape and size.

    A MuJoCo sphere ``size: [r]`` is a :class:`Sphere`; a capsule ``size: [r, half_length]`` along
    the local z axis (``quat`` w, x, y, z) is a :class:`Capsule`. Other shapes are refused: the
    barriers of Papers IV-VI are written for spheres and capsules.
    """
    name = str(spec.get("name", "object"))
    kind = str(spec.get("type", ""))
    size = [float(v) for v in spec.get("size", ())]
    pos = np.asarray(spec.get("pos", (0.0, 0.0, 0.0)), dtype=float)
    if kind == "sphere" and len(size) == 1:
        return Sphere(name, pos, size[0])
    if kind == "capsule" and len(size) == 2:
        w, x, y, z = (float(v) for v in spec.get("quat", (1.0, 0.0, 0.0, 0.0)))
        axis = np.array([2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)])
        return Capsule(name, pos - size[1] * axis, pos + size[1] * axis, size[0])
    raise ValueError(
        f"protected object {name!r}: a barrier needs a sphere (size [r]) or a capsule (size [r, half]), "
        f"got {kind!r} with size {size}"
    )


def protected_objects(scene: Mapping[str, Any] | None, names: Sequence[str]) -> tuple[Obstacle, ...]:
    """The scene objects called ``names`` as barrier obstacles (in that order)."""
    by_name = {str(o.get("name")): o for o in (dict(scene or {}).get("objects") or [])}
    missing = [n for n in names if n not in by_name]
    if missing:
        raise ValueError(f"protect.objects {missing} are not scene objects (have {sorted(by_name)})")
    return tuple(scene_obstacle(by_name[n]) for n in names)


class ObjectRecord(NamedTuple):
    """What a run did to one protected object; every field gives its meaning and unit."""

    contact_time: float  # time any robot geom touched it (the simulator's contacts) [s]
    min_distance: float  # min surface distance of the protected robot geometry to it [m]
    min_hand_distance: float  # min surface distance of the hand and finger capsules to it [m]
    min_h: float  # min h over the protected rows of this object (Eq. 31) [m/s]
    min_h_hand: float  # min h over the hand and finger rows, clearance 0 (Eq. 31) [m/s]


class ProtectionMonitor:
    """True barrier values, surface distances and contacts of the protected objects along a run.

    Evaluated from the plant state after each step (the metric, not the filter's inputs): per
    object ``h`` (Eq. 31) of every protected row (``geometry`` ``None``: the papers' TCP point with
    ``D_s = barrier.safety_distance + r_o``; the TCP path is the arithmetic of Paper IV's scenario
    metric, so a TCP-only run reports the paper's numbers), the
    surface distance of the protected geometry, and always the hand and finger capsules' distance
    and ``h`` (``D_s,i = r_i + r_o``), which show what a TCP-only barrier leaves unprotected.
    Obstacles are static (the shipped scenarios' fragile objects).
    """

    def __init__(
        self,
        geometry: ProtectedGeometry | None,
        obstacles: Sequence[Obstacle],
        barrier: BarrierParameters,
        model: RobotModel | None = None,
        hand: ProtectedGeometry | None = None,
        bodies: Sequence[Obstacle] | None = None,
    ) -> None:
        """``bodies``: the objects' true shapes for the hand distance and ``h`` (default: the
        barrier ``obstacles``; the papers' point obstacle ``rho_o`` has radius 0 while the body
        it stands for does not)."""
        if not obstacles:
            raise ValueError("ProtectionMonitor needs at least one protected object")
        self.geometry = geometry
        self.obstacles = tuple(MovingObstacle(o) for o in obstacles)
        self.names = tuple(o.name for o in obstacles)
        self.bodies = tuple(MovingObstacle(o) for o in (obstacles if bodies is None else bodies))
        if [b.name for b in self.bodies] != list(self.names):
            raise ValueError(
                f"bodies {[b.name for b in self.bodies]} must match the obstacles {list(self.names)}"
            )
        if len(set(self.names)) != len(self.names):
            raise ValueError(f"protected object names must be unique, got {list(self.names)}")
        self.a_br = barrier.braking_acceleration
        model = model or RobotModel()
        hand = hand or hand_geometry(model.description.urdf)
        self._hand = RobotCapsules(model, geometry=hand.primitives)
        self._tcp_radius: float | None = None
        self._clearance = 0.0
        self._probe: RobotCapsules | None = None
        if geometry is None:
            self._tcp_radius, self._tcp_sum = barrier.safety_distance, True
        elif geometry.is_tcp_sphere:
            self._tcp_radius, self._clearance, self._tcp_sum = geometry.tcp_radius, geometry.clearance, False
        else:
            self._clearance = geometry.clearance
            self._probe = RobotCapsules(model, geometry=geometry.primitives)
        n = len(self.obstacles)
        self._contact_steps = np.zeros(n, dtype=int)
        self._dist = np.full(n, np.inf)
        self._hand_dist = np.full(n, np.inf)
        self._h = np.full(n, np.inf)
        self._h_hand = np.full(n, np.inf)
        self._clear = np.full(n, np.inf)
        self.steps = 0

    def _tcp_row(self, obstacle: MovingObstacle, position: np.ndarray, v: np.ndarray) -> tuple[float, float]:
        """``(h, |drho| - D_s)`` of the TCP row; ``D_s = D_s + r_o`` (papers) or ``r_rb + r_o + c``."""
        assert self._tcp_radius is not None
        drho = position - obstacle.shape.center
        if self._tcp_sum:
            D = self._tcp_radius + obstacle.radius
        else:
            D = self._tcp_radius + obstacle.radius + self._clearance
        return barrier_value(drho, v, D, self.a_br), float(np.linalg.norm(drho)) - D

    def _capsule_rows(
        self, caps: RobotCapsules, obstacle: MovingObstacle, dq: np.ndarray, clearance: float
    ) -> tuple[float, float]:
        """``(min h, min surface distance)`` over the capsules, ``D_s,i = r_i + r_o + clearance``."""
        h, dist = math.inf, math.inf
        for lp in caps.closest_points(obstacle, dq):
            drho = lp.point - lp.obstacle_point
            h = min(h, barrier_value(drho, lp.velocity, lp.radius + obstacle.radius + clearance, self.a_br))
            dist = min(dist, lp.surface_distance)
        return h, dist

    def step(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        position: np.ndarray,
        tcp_velocity: np.ndarray,
        contacts: Sequence[tuple[str, str]],
    ) -> None:
        """One plant step: joint state, TCP position and velocity [m, m/s], ``(robot body, geom)``
        contacts of the simulator."""
        self._hand.update(q, dq)
        if self._probe is not None:
            self._probe.update(q, dq)
        touched = {g for _, g in contacts}
        for j, (obs, body) in enumerate(zip(self.obstacles, self.bodies, strict=True)):
            h_hand, d_hand = self._capsule_rows(self._hand, body, dq, 0.0)
            if self._probe is None:
                h, clear = self._tcp_row(obs, position, tcp_velocity)
                dist = clear + self._clearance  # surface distance of the TCP sphere
            else:
                h, d = self._capsule_rows(self._probe, obs, dq, self._clearance)
                clear, dist = d - self._clearance, d
            self._h[j] = min(self._h[j], h)
            self._clear[j] = min(self._clear[j], clear)
            self._dist[j] = min(self._dist[j], dist)
            self._h_hand[j] = min(self._h_hand[j], h_hand)
            self._hand_dist[j] = min(self._hand_dist[j], d_hand)
            self._contact_steps[j] += int(obs.name in touched)
        self.steps += 1

    def records(self, dt: float = 1e-3) -> dict[str, ObjectRecord]:
        """Per object name its :class:`ObjectRecord` over the steps so far."""
        return {
            name: ObjectRecord(
                float(self._contact_steps[j] * dt),
                float(self._dist[j]),
                float(self._hand_dist[j]),
                float(self._h[j]),
                float(self._h_hand[j]),
            )
            for j, name in enumerate(self.names)
        }

    def metrics(self, dt: float = 1e-3) -> dict[str, Any]:
        """Scenario metrics: the papers' keys over all objects, per-object records, the pass flag.

        ``passed``: ``h >= 0`` on every protected row throughout **and** no contact with any
        protected object.
        """
        records = self.records(dt)
        min_h = float(self._h.min())
        contact = float(self._contact_steps.sum() * dt)
        return {
            "min_h": min_h,
            "h_nonnegative": bool(min_h >= 0.0),
            "min_distance_minus_ds": float(self._clear.min()),
            "contact_time": contact,
            "min_hand_distance": float(self._hand_dist.min()),
            "min_h_hand": float(self._h_hand.min()),
            "passed": bool(min_h >= 0.0 and contact == 0.0),
            "protected_geometry": "tcp" if self.geometry is None else self.geometry.name,
            "objects": {name: r._asdict() for name, r in records.items()},
        }


#: The body a held tool is declared on (a scene's ``tool`` is placed in this body's frame).
TOOL_LINK = "panda_hand"


def tool_capsule(values: Sequence[float]) -> CapsuleGeometry:
    """A held tool as a capsule on the hand: ``[ax, ay, az, bx, by, bz, radius]`` in the hand
    frame [m]; ``ValueError`` for a wrong size, a non-finite value or a negative radius."""
    v = np.asarray(values, dtype=float)
    if v.shape != (7,) or not np.all(np.isfinite(v)):
        raise ValueError(
            f"a tool capsule is [ax, ay, az, bx, by, bz, radius] (7 finite values), got {list(v)}"
        )
    if v[6] < 0.0:
        raise ValueError(f"a tool capsule's radius must be >= 0 m, got {v[6]}")
    return CapsuleGeometry(TOOL_LINK, v[:3].copy(), v[3:6].copy(), float(v[6]))


def scene_tool_capsule(tool: Mapping[str, Any]) -> list[float]:
    """The capsule enclosing a scene's held tool (``scene.tool``, in the hand frame): a cylinder
    or capsule ``size: [r, half_length]`` along its local z axis (``quat`` w, x, y, z) gives the
    capsule of the same axis and radius (for a cylinder its rounded ends reach ``r`` past the
    flat ones, so it encloses the tool); a sphere ``size: [r]`` a sphere."""
    kind = str(tool.get("type", ""))
    size = [float(v) for v in tool.get("size", ())]
    pos = np.asarray(tool.get("pos", (0.0, 0.0, 0.0)), dtype=float)
    if kind == "sphere" and len(size) == 1:
        return _picometres([*pos, *pos, size[0]])
    if kind in ("cylinder", "capsule") and len(size) == 2:
        w, x, y, z = (float(v) for v in tool.get("quat", (1.0, 0.0, 0.0, 0.0)))
        axis = np.array([2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)])
        return _picometres([*(pos - size[1] * axis), *(pos + size[1] * axis), size[0]])
    raise ValueError(
        f"tool {tool.get('name', 'tool')!r}: a protected tool is a sphere, cylinder or capsule, "
        f"got {kind!r} with size {size}"
    )


def _picometres(values: Sequence[float]) -> list[float]:
    """Plain floats rounded to 1e-12 m (``0.1134 - 0.04`` is written as the 0.0734 it means)."""
    return [float(round(float(v), 12)) for v in values]


def with_tool(geometry: ProtectedGeometry, tool: CapsuleGeometry) -> ProtectedGeometry:
    """``geometry`` and a held tool: one more primitive, so one more barrier row per obstacle."""
    return ProtectedGeometry((*geometry.primitives, tool), geometry.clearance, f"{geometry.name}+tool")

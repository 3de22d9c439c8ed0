"""Capsule model of the Panda's links (Paper V Sec. 4.3, Fig. 1) and the closest point to an obstacle.

The capsules are the URDF's collision geometry (each link's collision is a cylinder plus two
end spheres, i.e. a capsule; :mod:`pandahrc.model.description`): one capsule per cylinder
element, axis ``[a, b]`` in the link frame. World poses come from pinocchio frame placements.
For each link the closest capsule to an obstacle gives ``rho_i`` (closest point on the capsule
axis), ``rho_o`` (closest point of the obstacle axis), the Jacobian ``J_i`` of the *material* point
of the link at ``rho_i`` (Eq. 31) and its drift ``dJ_i dq`` (classical acceleration at
``ddq = 0``), which Eq. 33 needs for ``d(J_i dq)/dt``.

Kinematics per step is one pinocchio call, ``computeJointJacobiansTimeVariation`` (placements
``oMi``, the WORLD joint Jacobian ``J_w`` and its time derivative ``dJ_w``, ~1 us), read where
pinocchio keeps them (views of its storage, no copy), and then, for all points at once: a
material point ``p`` of a link carried by the joints ``S`` (its support) has

    J_p = [J_w]_lin,S - [p]x [J_w]_ang,S                         (velocity of the body point at p)
    dJ_p dq = [dJ_w dq]_lin,S + [dJ_w dq]_ang,S x p + w x (J_p dq),   w = [J_w]_ang,S dq

(WORLD spatial velocity and acceleration shifted from the world origin to ``p``; columns outside
``S`` are zero). This is what :class:`pandahrc.safety.reference.ReferenceCapsules` gets from four
pinocchio frame queries per point; the tests check both agree to 1e-12.
"""

from __future__ import annotations

import ctypes
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from pandahrc.geometry import Sphere
from pandahrc.model.dynamics import RobotModel
from pandahrc.safety import barrier_kernel
from pandahrc.safety.obstacle_tracking import MovingObstacle
from pandahrc.safety.parameters import BarrierParameters

#: The seven moving links of Paper V (i in 1..n); the hand is the Cartesian filter's concern.
DEFAULT_LINKS: tuple[str, ...] = tuple(f"panda_link{i}" for i in range(1, 8))


@dataclass(frozen=True)
class CapsuleGeometry:
    link: str
    a: np.ndarray  # axis end in the link frame [m]
    b: np.ndarray  # other axis end [m]
    radius: float  # [m]


#: ``(p @ _SKEW).reshape(3, 3) == [p]x`` (the cross-product matrix), for many ``p`` in one product
_SKEW = np.zeros((3, 9))
_SKEW[2, 1], _SKEW[1, 2], _SKEW[2, 3] = -1.0, 1.0, 1.0
_SKEW[0, 5], _SKEW[1, 6], _SKEW[0, 7] = -1.0, -1.0, 1.0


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
            half = 0.5 * float(cyl.attrib["length"])
            radius = float(cyl.attrib["radius"])
            out.append(CapsuleGeometry(name, xyz - half * axis, xyz + half * axis, radius))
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


class PointSet(NamedTuple):
    """The closest point of each link near each obstacle (entry ``i`` = one point).

    ``candidates`` / ``candidate_delta`` hold every capsule's closest point for every obstacle
    (row ``j * n_capsules + c`` for obstacle ``j``, capsule ``c``); ``row[i]`` selects the point's row.
    """

    link: list[int]  # index into RobotCapsules.links
    obstacle: list[int]  # index into the obstacles passed to RobotCapsules.nearest
    row: list[int]  # row of the point in candidates
    radius: list[float]  # capsule radius of each point [m]
    surface_distance: list[float]  # |rho_i - rho_o| - r_capsule - r_obstacle [m]
    candidates: np.ndarray  # (m, 3) rho on each capsule axis closest to each obstacle [m]
    candidate_delta: np.ndarray  # (m, 3) rho - rho_o [m]

    @property
    def point(self) -> np.ndarray:
        """(k, 3) rho_i on the capsule axis [m]."""
        return self.candidates[self.row]

    @property
    def delta(self) -> np.ndarray:
        """(k, 3) drho_i = rho_i - rho_o (Eq. 26) [m]."""
        return self.candidate_delta[self.row]

    @property
    def obstacle_point(self) -> np.ndarray:
        """(k, 3) rho_o, the closest point on the obstacle axis [m]."""
        return self.candidates[self.row] - self.candidate_delta[self.row]


def _placement_array(model: pin.Model, data: pin.Data) -> tuple[np.ndarray, bool]:
    """``data.oMi`` as one ``(njoints, 12)`` array ``[R (column-major), p]`` and whether it is a
    copy.

    pinocchio keeps the placements in one contiguous vector of SE3 records (rotation, column-major,
    then translation: 12 doubles); when the record addresses show exactly that layout and a view of
    it reads every placement back bit for bit at two configurations, the view is returned (it
    follows every kinematics call, no copy). Otherwise a copy that :func:`_copy_placements` refreshes.
    """
    n = model.njoints
    copy = np.zeros((n, 12))
    rotation = data.oMi[0].rotation
    base = int(rotation.__array_interface__["data"][0])
    itemsize = rotation.itemsize
    laid_out = rotation.flags["F_CONTIGUOUS"] and all(
        int(data.oMi[j].rotation.__array_interface__["data"][0]) == base + 12 * itemsize * j
        and int(data.oMi[j].translation.__array_interface__["data"][0]) == base + (12 * j + 9) * itemsize
        for j in range(n)
    )
    if not laid_out:
        return copy, True
    view = np.ctypeslib.as_array((ctypes.c_double * (12 * n)).from_address(base)).reshape(n, 12)
    rng = np.random.default_rng(0)
    for _ in range(2):
        q = pin.randomConfiguration(model)
        pin.forwardKinematics(model, data, q, rng.normal(size=model.nv))
        _copy_placements(data, copy)
        if not np.array_equal(view, copy):
            return copy, True
    return view, False


def _copy_placements(data: pin.Data, out: np.ndarray) -> None:
    """``out[j] = [R_j (column-major), p_j]`` of every joint placement ``data.oMi[j]``."""
    for j, oMi in enumerate(data.oMi):
        out[j, :9] = oMi.rotation.ravel(order="F")
        out[j, 9:] = oMi.translation


class RobotCapsules:
    """World capsules at ``q`` and closest points; owns its pinocchio data (not the dynamics')."""

    def __init__(
        self,
        model: RobotModel | None = None,
        links: Sequence[str] = DEFAULT_LINKS,
        geometry: Sequence[CapsuleGeometry] | None = None,
    ) -> None:
        """The URDF capsules of ``links`` (one slot per link, its closest capsule per obstacle), or
        the given ``geometry`` (spheres ``a == b`` or capsules on any frames, one slot each)."""
        self.robot = model or RobotModel()
        self.model = self.robot.model
        self.data = self.model.createData()
        if geometry is None:
            self.capsules = link_capsules(self.robot.description.urdf, links)
            self.links = tuple(links)
            slots = [self.links.index(c.link) for c in self.capsules]
        else:
            self.capsules = list(geometry)
            self.links = tuple(c.link for c in self.capsules)
            slots = list(range(len(self.capsules)))
        unknown = [name for name in self.links if not self.model.existFrame(name)]
        if unknown:
            raise ValueError(f"robot frames {unknown} not in the model")
        self._frame = {name: self.model.getFrameId(name) for name in self.links}
        self._world: list[tuple[np.ndarray, np.ndarray]] = []
        self._zeros = np.zeros(self.model.nv)
        # vectorised geometry: capsule i belongs to frame slot _slot[i]
        self._fids = [self._frame[name] for name in self.links]
        self._slot = np.array(slots, dtype=np.int64)
        self._cap_link = self._slot.tolist()
        self._groups = [  # (link index, its capsules in order)
            (li, [i for i, cl in enumerate(self._cap_link) if cl == li]) for li in range(len(self.links))
        ]
        self._groups = [(li, g) for li, g in self._groups if g]
        self._a_loc = np.array([c.a for c in self.capsules])
        self._b_loc = np.array([c.b for c in self.capsules])
        self._radius = np.array([c.radius for c in self.capsules])
        self._radius_list = self._radius.tolist()
        self._a_w = self._a_loc.copy()
        self._axes_stale = False
        # joint-frame geometry for the one-call kinematics (see the module docstring)
        nv = self.model.nv
        joints = [self.model.frames[f].parentJoint for f in self._fids]
        place = [self.model.frames[f].placement for f in self._fids]
        self._a_joint = np.array([place[i].act(c.a) for i, c in zip(self._slot, self.capsules, strict=True)])
        self._b_joint = np.array([place[i].act(c.b) for i, c in zip(self._slot, self.capsules, strict=True)])
        ab = self._b_joint - self._a_joint
        ab2 = np.einsum("ij,ij->i", ab, ab)  # |b - a|^2, invariant under the placement
        self._ab2 = np.where(ab2 > 0.0, ab2, 1.0)  # a sphere (a == b): s = 0 / 1, its centre
        self._ends = np.stack(  # homogeneous [a, b - a] per capsule (n, 4, 2): a point, a direction
            (np.c_[self._a_joint, np.ones(len(ab))], np.c_[ab, np.zeros(len(ab))]), axis=2
        )
        self._ab_w = ab.copy()
        self._support = np.zeros((len(self.links), nv))
        for i, j in enumerate(joints):
            for s in self.model.supports[j]:
                if s > 0:
                    self._support[i, self.model.joints[s].idx_v] = 1.0
        # the joint placements data.oMi as one (njoints, 12) array [R column-major, p]: a view of
        # pinocchio's own storage when its layout is checked to be that (no copy per step), else a
        # copy refreshed by every update
        self._cap_joint = np.array([joints[i] for i in self._cap_link], dtype=np.int64)
        self._oMi_all, self._oMi_copied = _placement_array(self.model, self.data)
        # WORLD joint Jacobian and its time derivative: pinocchio's own arrays (live views)
        self._J_w, self._dJ_w = self.data.J, self.data.dJ
        self._placements = np.zeros((len(self.capsules), 4, 4))  # per capsule, formed when asked for
        self._placements34 = self._placements[:, :3, :]
        self._JJ = np.zeros((6, 2 * nv))  # [J_w, dJ_w], formed when asked for
        self._formed = True
        self._support2 = np.hstack((self._support, self._support))  # support mask for [J_w, dJ_w]
        self._support_rows: dict[int, np.ndarray] = {}  # support of every candidate row, per row count
        self._obstacle_arrays: dict[int, tuple[np.ndarray, ...]] = {}  # kernel inputs, per obstacle count
        self._extra: dict[tuple[int, int], np.ndarray] = {}  # further row coefficients, per shape
        self.extra_coefficients = np.zeros((0, 0))

    def update(self, q: np.ndarray, dq: np.ndarray) -> None:
        """Kinematics at ``(q, dq)``: joint placements, WORLD Jacobians and their derivatives."""
        pin.computeJointJacobiansTimeVariation(self.model, self.data, q, dq)
        if self._oMi_copied:
            _copy_placements(self.data, self._oMi_all)
        # per-capsule placements, [J_w, dJ_w] and the world axes are formed when asked for (the
        # barrier kernel reads the joint placements and Jacobians as they are)
        self._axes_stale = True
        self._formed = False

    def _form(self) -> None:
        """:attr:`_placements` and :attr:`_JJ` at the last :meth:`update` (the numpy paths' inputs)."""
        if self._formed:
            return
        T = self._placements
        P = self._oMi_all[self._cap_joint]
        T[:, :3, :3] = P[:, :9].reshape(-1, 3, 3).transpose(0, 2, 1)  # column-major rotation
        T[:, :3, 3] = P[:, 9:]
        T[:, 3, 3] = 1.0
        nv = self.model.nv
        self._JJ[:, :nv] = self._J_w
        self._JJ[:, nv:] = self._dJ_w
        self._formed = True

    def _axes(self) -> tuple[np.ndarray, np.ndarray]:
        """World capsule axes ``(a_w, b_w - a_w)`` (n, 3) at the last :meth:`update`."""
        if self._axes_stale:
            self._form()
            ends = self._placements34 @ self._ends  # (n, 3, 2): [a, b - a] in the world
            self._a_w = ends[:, :, 0]
            self._ab_w = ends[:, :, 1]
            self._axes_stale = False
        return self._a_w, self._ab_w

    def _b_w(self) -> np.ndarray:
        a_w, ab_w = self._axes()
        return a_w + ab_w

    def segments(self) -> list[tuple[str, np.ndarray, np.ndarray, float]]:
        """``(link, a_world, b_world, radius)`` of every capsule at the last :meth:`update`."""
        a_w, _ = self._axes()
        return [(c.link, a, b, c.radius) for c, a, b in zip(self.capsules, a_w, self._b_w(), strict=True)]

    def nearest(
        self,
        obstacles: Sequence[MovingObstacle],
        max_surface_distance: float = np.inf,
        max_points: int | None = None,
    ) -> PointSet:
        """Per obstacle (in order) and link (in :attr:`links` order), the closest capsule point of
        each link within ``max_surface_distance``; the ``max_points`` nearest when there are more."""
        links: list[int] = []
        obs_idx: list[int] = []
        rows: list[int] = []
        radii: list[float] = []
        dists: list[float] = []
        p_rows: list[np.ndarray] = []
        d_rows: list[np.ndarray] = []
        a_w, ab = self._axes()
        n_caps = len(self.capsules)
        radius = self._radius_list
        for j, obstacle in enumerate(obstacles):
            if isinstance(obstacle.shape, Sphere):  # vectorised point-segment distances
                c = obstacle.shape.center
                s = np.einsum("ij,ij->i", c - a_w, ab) / self._ab2
                np.maximum(s, 0.0, out=s)
                np.minimum(s, 1.0, out=s)
                p_link = a_w + s[:, None] * ab
                delta = p_link - c
                dist = np.sqrt(np.einsum("ij,ij->i", delta, delta)).tolist()
            else:
                p_list, o_list = [], []
                for a, b in zip(a_w, self._b_w(), strict=True):
                    p_l, p_o = obstacle.closest_to_segment(a, b)
                    p_list.append(p_l)
                    o_list.append(p_o)
                p_link = np.array(p_list)
                delta = p_link - np.array(o_list)
                dist = np.linalg.norm(delta, axis=1).tolist()
            r_o = obstacle.radius
            base = n_caps * j
            for link, group in self._groups:  # the closest capsule of each link (first one on ties)
                i = group[0]
                d_i = dist[i] - radius[i] - r_o
                for g in group[1:]:
                    d_g = dist[g] - radius[g] - r_o
                    if d_g < d_i:
                        i, d_i = g, d_g
                if d_i <= max_surface_distance:
                    links.append(link)
                    obs_idx.append(j)
                    rows.append(base + i)
                    radii.append(radius[i])
                    dists.append(d_i)
            p_rows.append(p_link)
            d_rows.append(delta)
        if max_points is not None and len(links) > max_points:
            keep = sorted(range(len(links)), key=dists.__getitem__)[:max_points]  # stable on ties
            links, obs_idx = [links[i] for i in keep], [obs_idx[i] for i in keep]
            rows, radii, dists = [rows[i] for i in keep], [radii[i] for i in keep], [dists[i] for i in keep]
        if len(p_rows) == 1:
            P, D = p_rows[0], d_rows[0]
        elif p_rows:
            P, D = np.concatenate(p_rows), np.concatenate(d_rows)
        else:
            P, D = np.zeros((0, 3)), np.zeros((0, 3))
        return PointSet(links, obs_idx, rows, radii, dists, P, D)

    def candidate_motion(self, candidates: np.ndarray, X: np.ndarray) -> np.ndarray:
        """``[J_p X, dJ_p dq]`` (m, 3, k + 1) for every row of :attr:`PointSet.candidates`.

        ``X`` is the (2 nv, k + 1) block matrix ``[[X_q, 0], [0, dq]]`` of :meth:`stacked`; no
        selection is made (numpy's cost per call hardly depends on the row count, a gather would
        cost as much as the rows it saves).
        """
        m = candidates.shape[0]
        S = self._support_rows.get(m)
        if S is None:
            rows = np.tile(self._support2[self._cap_link], (m // len(self.capsules), 1))
            S = self._support_rows[m] = rows[:, None, :]
        return self._motion(S, candidates, X)

    def barrier_rows(
        self,
        obstacles: Sequence[MovingObstacle],
        X: np.ndarray,
        barrier: BarrierParameters,
        max_surface_distance: float = np.inf,
        max_points: int | None = None,
        safety_distance: float | None = None,
    ) -> np.ndarray:
        """:meth:`nearest`, :meth:`candidate_motion` and the barrier scalars in one compiled call.

        Returns the ``(k, N_COLUMNS)`` rows of :func:`pandahrc.safety.barrier_kernel.barrier_rows`
        (a view into a buffer reused by the next call); the order of the points is
        :meth:`nearest`'s. ``X`` as for :meth:`candidate_motion`. Raises ``ValueError`` when a
        point coincides with its obstacle point (the barrier gradient is undefined there).

        ``X`` may carry further input directions after its fourth column; their row coefficients
        ``-drho_i^T J_i g_e`` are then in :attr:`extra_coefficients` (``(k, X.shape[1] - 4)``, a
        view reused by the next call). ``safety_distance`` (default ``barrier.safety_distance``)
        is added to every point's ``r_i + r_o``.
        """
        n_obs = len(obstacles)
        packed = self._obstacle_arrays.get(n_obs)
        if packed is None:
            packed = self._obstacle_arrays[n_obs] = (
                np.zeros(n_obs, dtype=np.int64),
                *(np.zeros((n_obs, 3)) for _ in range(4)),
                np.zeros(n_obs),
                np.zeros((n_obs * len(self.links), barrier_kernel.N_COLUMNS)),
            )
        kind, obs_a, obs_b, obs_v, obs_acc, obs_r, out = packed
        n_extra = X.shape[1] - 4
        extra = self._extra.get((n_obs, n_extra))
        if extra is None:
            extra = self._extra[(n_obs, n_extra)] = np.zeros((len(out), n_extra))
        for j, obstacle in enumerate(obstacles):
            shape = obstacle.shape
            if isinstance(shape, Sphere):
                kind[j] = barrier_kernel.SPHERE
                obs_a[j] = shape.center
            else:
                kind[j] = barrier_kernel.CAPSULE_OBSTACLE
                obs_a[j] = shape.a
                obs_b[j] = shape.b
            obs_v[j] = obstacle.velocity
            obs_acc[j] = obstacle.acceleration
            obs_r[j] = shape.radius
        k = barrier_kernel.barrier_rows(
            self._oMi_all,
            self._cap_joint,
            self._ends,
            self._radius,
            self._slot,
            len(self.links),
            self._support2,
            self._J_w,
            self._dJ_w,
            X,
            kind,
            obs_a,
            obs_b,
            obs_r,
            obs_v,
            obs_acc,
            barrier.safety_distance if safety_distance is None else float(safety_distance),
            barrier.braking_acceleration,
            barrier.gamma,
            int(barrier.exponent),
            float(max_surface_distance),
            len(out) if max_points is None else int(max_points),
            out,
            extra,
        )
        if k == barrier_kernel.DEGENERATE:
            raise ValueError("barrier point coincides with the obstacle point (|drho| = 0)")
        self.extra_coefficients = extra[:k]
        return out[:k]

    @staticmethod
    def stacked(X: np.ndarray) -> np.ndarray:
        """``[[X, 0], [0, dq]]`` (2 nv, k + 1) for joint-space columns ``X = [dq, ...]`` (nv, k)."""
        nv, k = X.shape
        out = np.zeros((2 * nv, k + 1))
        out[:nv, :k] = X
        out[nv:, k] = X[:, 0]
        return out

    def jacobians(
        self, links: Sequence[int], points: np.ndarray, dq: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(J_p (k, 3, nv), dJ_p dq (k, 3))`` of the material points ``points`` (k, 3) of ``links``."""
        _, drift = self.motion(links, points, dq[:, None])
        return self.point_jacobians(links, points), drift

    def point_jacobians(self, links: Sequence[int], points: np.ndarray) -> np.ndarray:
        """``J_p`` (k, 3, nv) of the material points ``points`` (k, 3) of ``links`` (module docstring)."""
        self._form()
        S = self._support[links][:, None, :]  # (k, 1, nv)
        Px = (points @ _SKEW).reshape(len(links), 3, 3)  # [p]x
        J = self._JJ[:, : self.model.nv]
        return J[:3] * S - Px @ (J[3:] * S)

    def motion(
        self, links: Sequence[int], points: np.ndarray, X: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(J_p X (k, 3, m), dJ_p dq (k, 3))`` for joint-space columns ``X = [dq, ...]`` (nv, m).

        The filters need ``J_p`` only applied to a few vectors (``dq``, ``M^-1`` times the drive and
        the correction's torque direction), so ``J_p`` itself is never formed: one product gives
        the WORLD twists (and, with ``dJ_w``, the acceleration at ``ddq = 0``) over each point's
        support, and one shift to ``p`` turns them into point quantities (module docstring).
        """
        out = self._motion(self._support2[links][:, None, :], points, self.stacked(X))
        return out[:, :, :-1], out[:, :, -1]

    def _motion(self, S: np.ndarray, points: np.ndarray, Xs: np.ndarray) -> np.ndarray:
        self._form()
        k = points.shape[0]
        R = (self._JJ * S) @ Xs  # (k, 6, m + 1): WORLD twists of X's columns; last: dJ_w dq
        Px = (points @ _SKEW).reshape(k, 3, 3)  # [p]x
        out = R[:, :3] - Px @ R[:, 3:]  # v_o + w x p per column; last: a_o + alpha x p
        Wx = (R[:, 3:, 0] @ _SKEW).reshape(k, 3, 3)  # [w]x, w = angular velocity (column dq)
        out[:, :, -1:] += Wx @ out[:, :, :1]  # + w x v_p: classical acceleration at ddq = 0
        return out

    def point_kinematics(self, link: str, point: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(J_i (3, 7), dJ_i dq (3,))`` of the material point of ``link`` at ``point`` (world)."""
        Jp, drift = self.jacobians([self.links.index(link)], np.asarray(point, dtype=float)[None], dq)
        return Jp[0], drift[0]

    def closest_points(
        self, obstacle: MovingObstacle, dq: np.ndarray, max_surface_distance: float = np.inf
    ) -> list[LinkPoint]:
        """One :class:`LinkPoint` per link (its closest capsule) within ``max_surface_distance``."""
        ps = self.nearest((obstacle,), max_surface_distance)
        if not ps.link:
            return []
        points = ps.point
        Jp, drift = self.jacobians(ps.link, points, dq)
        vel = Jp @ dq
        rho_o = ps.obstacle_point
        return [
            LinkPoint(
                self.links[li],
                obstacle.name,
                points[i],
                rho_o[i],
                ps.radius[i],
                ps.surface_distance[i],
                Jp[i],
                drift[i],
                vel[i],
            )
            for i, li in enumerate(ps.link)
        ]

"""The robot geometry MPVI's barrier protects: the EE point of Paper VI, or the hand and its wrist.

Paper VI's barrier (Eq. 25, ``h = |rho - rho_obs| - R``) protects one point, the EE ``rho``. The
Panda hand is about 20 cm across, so an obstacle beside the palm or a finger is not seen by it. With
``protected_geometry: hand`` every primitive ``i`` of :data:`MPVI_HAND_LINKS`' URDF collision
capsules (:func:`pandahrc.safety.protected.hand_geometry`, the geometry MuJoCo collides with) and
every obstacle ``o`` give a barrier of their own: the hand, both fingers and ``panda_link7``, the
last arm link, which carries the hand. Link 7 is rigid with the EE like the hand (both hang on joint
7), so the construction below holds for it exactly as for the hand; its capsules reach 7 cm around
the flange axis (its flange lug ~10 cm) where the palm reaches 5 cm across its own axis, so an
obstacle that passes the face of the palm as the hand moves past it can meet link 7 above it. This
goes beyond Paper VI (the Cartesian filter of Paper IV protects the hand and fingers,
:mod:`pandahrc.safety.cartesian_filter`, there through each point's own Jacobian; link 7 is one of
the null-space filter's links, Paper V).

Construction. MPVI's model (Eqs. 8-11, 41-42) predicts the EE translation only; the orientation
is held by the rotational impedance and is not part of the horizon. Over one horizon the
orientation is therefore taken as the current measured one ``R``: the closest axis point
``c_oi`` of primitive ``i`` to obstacle ``o`` at the current state is a point fixed to the EE
frame, at the offset ``d_oi = c_oi - rho = R (R^T (c_oi - p_tcp))`` from ``rho``, and its
barrier at horizon step ``j`` is Eq. 25 on ``rho_j + d_oi``::

    h_oi,j = |rho_j + d_oi - rho_o| - R_oi,     R_oi = r_i + r_o + clearance

(``r_i`` the capsule radius, ``r_o`` the obstacle's own radius, ``clearance`` the surface
distance kept: ``protection_clearance``; ``D_s`` is not used for these spheres, so a virtual
point obstacle of Paper VI, ``r_o = 0``, needs the size of what it stands for as ``r_o`` or as the
clearance). That is Eq. 25 for ``rho_j`` with the obstacle centre
moved to ``rho_o - d_oi``, so every row built on Eq. 25 takes it unchanged: the linearized
barrier (Eqs. 36-39), the horizon rows (Eqs. 51-55, 58-59), the current-state row of
:mod:`pandahrc.mpvi.problem` and the 1-step law of Paper IV (fallback and baseline). The QP of
Eq. 44 keeps its structure with ``n_obs n_prim`` spheres instead of ``n_obs`` (one row block
each); the Hessian and the condensed model do not change.

The current-state row of :mod:`pandahrc.mpvi.problem` (``psi = h + h_dot / gamma``) takes each
point's own velocity: the moved centre moves at ``-omega x d_oi`` while the EE turns at
``omega`` (:meth:`ProtectedPoints.center_velocities`), so ``h_dot = n^T (rho_dot + omega x d_oi)``.
The rotation term matters when the operator holds the hand against the barrier while the EE
turns at a few centiradians per second (``mpvi_assembly_camera``, 30 N): with the EE's velocity
alone the hand settles ~1.3 mm below the row's 1 mm margin (min h -0.28 mm), with each point's
own velocity above it (min h +0.25 mm).

What the construction neglects, and why it is kept: over the horizon, the rotation of the EE
(the point's velocity ``omega x d_oi`` beyond the current state) and the closest point sliding
along a capsule axis. Both are re-evaluated every 1 ms cycle (offsets and closest points from
the measured state), so they enter as a model error of the kind the current-state row's margin
absorbs, not as a drift; the alternative, each point's own Jacobian in the prediction, needs the
rotational dynamics in MPVI's model (Paper VI decouples the translation in modal coordinates,
Eqs. 10-11), which the paper does not have. ``tcp`` (the node's default) is Paper VI: one
sphere per obstacle, ``R = r_o + D_s``, the arithmetic unchanged bit for bit.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pandahrc.geometry import Sphere
from pandahrc.model.dynamics import RobotModel
from pandahrc.mpvi.protection_kernel import moved_centers
from pandahrc.safety.protected import HAND_LINKS, ProtectedGeometry, hand_geometry

#: The links whose collision capsules ``protected_geometry: hand`` protects: the last arm link,
#: rigid with the hand it carries (module docstring), the hand and both fingers.
MPVI_HAND_LINKS: tuple[str, ...] = ("panda_link7", *HAND_LINKS)


class ProtectedPoints:
    """Per obstacle and protected primitive, the moved sphere of Eq. 25 (module docstring).

    Sphere ``o n + i`` (``n`` primitives) belongs to obstacle ``o`` and primitive ``i``: its centre
    ``rho_o - d_oi`` (:meth:`centers`, per cycle) and radius ``R_oi = r_i + r_o + clearance``
    (:meth:`radii`, per obstacle set). The primitives must be rigid with the EE frame (link 7, the
    hand and the fingers of the Panda model hang on joint 7): their axis ends are fixed in the EE frame,
    so the current EE pose ``(rho, R)`` places them, ``a_w = rho + R a_ee``, without a kinematics call.
    """

    def __init__(
        self, geometry: ProtectedGeometry, model: RobotModel | None = None, compiled: bool = True
    ) -> None:
        """``compiled``: :func:`pandahrc.mpvi.protection_kernel.moved_centers` (False: numpy)."""
        geometry.check()
        self.compiled = bool(compiled)
        model = model or RobotModel()
        pm = model.model
        ee = pm.frames[model.ee_frame_id]
        ee_inv = ee.placement.inverse()
        a_ee, b_ee = [], []
        for p in geometry.primitives:
            if not pm.existFrame(p.link):
                raise ValueError(f"protected primitive on {p.link!r}: no such robot frame")
            frame = pm.frames[pm.getFrameId(p.link)]
            if frame.parentJoint != ee.parentJoint:
                raise ValueError(f"protected primitive on {p.link!r} is not rigid with the EE frame")
            ee_from_link = ee_inv * frame.placement
            a_ee.append(ee_from_link.act(np.asarray(p.a, dtype=float)))
            b_ee.append(ee_from_link.act(np.asarray(p.b, dtype=float)))
        self.geometry = geometry
        self.clearance = float(geometry.clearance)
        self.count = len(geometry.primitives)
        self._a = np.array(a_ee)  # axis ends in the EE frame (n, 3) [m]
        self._ab = np.array(b_ee) - self._a
        ab2 = np.einsum("ij,ij->i", self._ab, self._ab)
        self._ab2 = np.where(ab2 > 0.0, ab2, 1.0)  # a sphere (a == b): s = 0 / 1, its centre
        self._radius = np.array([p.radius for p in geometry.primitives], dtype=float)
        self._obstacle_centers = np.zeros((0, 3))  # rho_o (n_obs, 3) [m]
        self.points = np.zeros((0, 3))  # c_oi of the last centers() call, row o n + i [m]

    def radii(self, obstacles: Sequence[Sphere]) -> np.ndarray:
        """``R_oi = r_i + r_o + clearance`` (n_obs n,) [m]; keeps the centres for :meth:`centers`."""
        self._obstacle_centers = np.array([o.center for o in obstacles], dtype=float).reshape(-1, 3)
        self.points = np.zeros((self._obstacle_centers.shape[0] * self.count, 3))
        r_o = np.array([float(o.radius) for o in obstacles], dtype=float)
        return (r_o[:, None] + self._radius[None, :] + self.clearance).reshape(-1)

    def centers(self, rho: np.ndarray, rotation: np.ndarray, out: np.ndarray) -> np.ndarray:
        """``out[o n + i] = rho_o - (c_oi - rho)`` at the EE pose ``rho``, ``rotation`` (base <- EE)
        for the obstacles of the last :meth:`radii`; ``c_oi``, the closest point of primitive
        ``i``'s axis to ``rho_o``, is kept in :attr:`points`."""
        if not self._obstacle_centers.shape[0]:
            return out
        if self.compiled:
            moved_centers(
                rho, rotation, self._a, self._ab, self._ab2, self._obstacle_centers, self.points, out
            )
            return out
        c = self._obstacle_centers[:, None, :]
        a_w = rho + self._a @ rotation.T  # (n, 3)
        ab_w = self._ab @ rotation.T
        s = np.einsum("oij,ij->oi", c - a_w, ab_w) / self._ab2  # (n_obs, n)
        np.clip(s, 0.0, 1.0, out=s)
        points = (a_w + s[:, :, None] * ab_w).reshape(-1, 3)
        self.points = points
        np.subtract(np.broadcast_to(c, (c.shape[0], self.count, 3)).reshape(-1, 3), points, out=out)
        out += rho
        return out

    def center_velocities(self, rho: np.ndarray, omega: np.ndarray, out: np.ndarray) -> np.ndarray:
        """``out[o n + i] = -omega x (c_oi - rho)``: the velocity of moved centre ``o n + i`` while the
        EE turns at ``omega`` [rad/s] (base frame), the closest points ``c_oi`` of the last
        :meth:`centers` held fixed to the EE (their sliding along the axis neglected)."""
        d = self.points - rho
        wx, wy, wz = float(omega[0]), float(omega[1]), float(omega[2])
        out[:, 0] = wz * d[:, 1] - wy * d[:, 2]
        out[:, 1] = wx * d[:, 2] - wz * d[:, 0]
        out[:, 2] = wy * d[:, 0] - wx * d[:, 1]
        return out


def protected_points(
    protected_geometry: str, clearance: float, model: RobotModel | None = None
) -> ProtectedPoints | None:
    """``None`` for ``tcp`` (Paper VI's EE point), else the capsules of :data:`MPVI_HAND_LINKS`."""
    if protected_geometry == "tcp":
        return None
    if protected_geometry != "hand":
        raise ValueError(f"protected_geometry must be tcp or hand, got {protected_geometry!r}")
    return ProtectedPoints(mpvi_hand_geometry(model, clearance), model)


def mpvi_hand_geometry(model: RobotModel | None = None, clearance: float = 0.0) -> ProtectedGeometry:
    """The collision capsules of :data:`MPVI_HAND_LINKS` (link 7, the hand, both fingers) of
    ``model``'s URDF (default: the package's Panda), keeping ``clearance`` [m]."""
    urdf = model.description.urdf if model is not None else None
    return hand_geometry(urdf, clearance, MPVI_HAND_LINKS)

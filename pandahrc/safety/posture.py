"""Desired posture closest to joint mid-range with a given EE pose (Paper V Eq. 16).

``q_D = argmin 1/2 |q_D - q_mid|^2  s.t.  p(q_D) = xi_D``. Its first-order conditions are
``p(q_D) = xi_D`` and ``(I - J^+ J)(q_D - q_mid) = 0`` (the gradient lies in the row space of
``J``). The iteration ``q <- q + J^+ e(q) + (I - J^+ J)(q_mid - q)`` (Newton on the constraint,
full step toward ``q_mid`` in the null space) converges to such a point from a nearby start;
:meth:`MidRangePosture.track` runs a few iterations per control cycle, warm-started from the
previous ``q_D``, so a moving ``xi_D`` is followed.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from pandahrc.model.dynamics import RobotModel
from pandahrc.model.inverse_kinematics import rotation_error
from pandahrc.model.limits import PANDA_LIMITS


class PostureResult(NamedTuple):
    q: np.ndarray  # q_D (7,) [rad]
    pose_error: float  # |[p_D - p(q_D); log(R_D R(q_D)^T)]| [m, rad mixed]
    stationarity: float  # |(I - J^+ J)(q_D - q_mid)| [rad], 0 at the optimum of Eq. 16
    iterations: int


class MidRangePosture:
    """Solver of Eq. 16 on its own pinocchio data."""

    def __init__(self, model: RobotModel | None = None, q_mid: np.ndarray | None = None) -> None:
        self.robot = model or RobotModel()
        self.model = self.robot.model
        self.data = self.model.createData()
        self.fid = self.robot.ee_frame_id
        self.q_mid = PANDA_LIMITS.q_mid.copy() if q_mid is None else np.asarray(q_mid, dtype=float)
        self.q_min, self.q_max = PANDA_LIMITS.q_min, PANDA_LIMITS.q_max

    def _residuals(self, q: np.ndarray, p_d: np.ndarray, R_d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m, d = self.model, self.data
        pin.framesForwardKinematics(m, d, q)
        oMf = d.oMf[self.fid]
        e = np.concatenate([p_d - oMf.translation, rotation_error(oMf.rotation, R_d)])
        J = pin.computeFrameJacobian(m, d, q, self.fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return e, J

    def track(
        self, position_d: np.ndarray, rotation_d: np.ndarray, q_start: np.ndarray, iterations: int = 2
    ) -> PostureResult:
        """``iterations`` steps of the iteration above from ``q_start`` (clipped to the limits)."""
        q = np.asarray(q_start, dtype=float).copy()
        for _ in range(iterations):
            e, J = self._residuals(q, position_d, rotation_d)
            J_pinv = J.T @ np.linalg.inv(J @ J.T)
            P = np.eye(7) - J_pinv @ J
            q = np.clip(q + J_pinv @ e + P @ (self.q_mid - q), self.q_min, self.q_max)
        e, J = self._residuals(q, position_d, rotation_d)
        J_pinv = J.T @ np.linalg.inv(J @ J.T)
        P = np.eye(7) - J_pinv @ J
        return PostureResult(
            q, float(np.linalg.norm(e)), float(np.linalg.norm(P @ (q - self.q_mid))), iterations
        )

    def solve(
        self,
        position_d: np.ndarray,
        rotation_d: np.ndarray,
        q_start: np.ndarray,
        tol: float = 1e-10,
        max_iter: int = 100,
    ) -> PostureResult:
        """Iterate to convergence (pose error and stationarity below ``tol``)."""
        q = np.asarray(q_start, dtype=float)
        res = self.track(position_d, rotation_d, q, 0)
        for k in range(1, max_iter + 1):
            res = self.track(position_d, rotation_d, res.q, 1)
            if res.pose_error < tol and res.stationarity < tol:
                return PostureResult(res.q, res.pose_error, res.stationarity, k)
        return PostureResult(res.q, res.pose_error, res.stationarity, max_iter)

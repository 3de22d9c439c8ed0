"""Pose and velocity of a robot link, the operator's view of where its hand is."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from pandahrc.geometry.vectors import cross3
from pandahrc.model.dynamics import RobotModel


class BodyPose(NamedTuple):
    """A link frame in the base frame (its origin is MuJoCo's body origin, the URDF link frame)."""

    position: np.ndarray  # (3,) origin [m]
    rotation: np.ndarray  # (3, 3) base <- body
    linear_velocity: np.ndarray  # (3,) origin velocity, base axes [m/s]
    angular_velocity: np.ndarray  # (3,) base axes [rad/s]

    def point(self, point_in_body: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World position ``o + R p`` and velocity ``v + w x (R p)`` of a point fixed in the body."""
        r = self.rotation @ np.asarray(point_in_body, dtype=float)
        return self.position + r, self.linear_velocity + cross3(self.angular_velocity, r)


def body_pose(model: RobotModel, q: np.ndarray, dq: np.ndarray, body: str) -> BodyPose:
    """Forward kinematics and frame velocity (LOCAL_WORLD_ALIGNED) of ``body`` at ``(q, dq)``."""
    if not model.model.existFrame(body):
        raise ValueError(f"unknown robot body {body!r}")
    fid = model.model.getFrameId(body)
    pin.forwardKinematics(model.model, model.data, q, dq)
    oMf = pin.updateFramePlacement(model.model, model.data, fid)
    vel = pin.getFrameVelocity(model.model, model.data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    return BodyPose(oMf.translation.copy(), oMf.rotation.copy(), vel.linear.copy(), vel.angular.copy())

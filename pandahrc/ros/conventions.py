"""Message <-> array conversion, time stamps and the one place where force signs flip.

Sign convention: the algorithms use the wrench/torque exerted ON the robot. The franka
topics (``external_joint_torques``, ``external_wrench_in_base_frame``) use libfranka's sign,
robot ON the environment, i.e. the negative. :func:`libfranka_sign` is the only conversion;
apply it when publishing and when reading those topics.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, WrenchStamped
from sensor_msgs.msg import JointState

from pandahrc.model.limits import JOINT_NAMES

BASE_FRAME = "panda_link0"
EE_FRAME = "panda_hand_tcp"


class MessageRejected(ValueError):
    """A received message that is refused (never acted upon); the text says why."""


def libfranka_sign(values: np.ndarray) -> np.ndarray:
    """Force on robot <-> libfranka's reported value (robot on environment): ``-values``."""
    return -np.asarray(values, dtype=float)


def stamp_to_ns(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns: int, out: Time | None = None) -> Time:
    t = out if out is not None else Time()
    t.sec = int(ns // 1_000_000_000)
    t.nanosec = int(ns % 1_000_000_000)
    return t


def joint_vector(msg: JointState, field: str, expected: int = 7) -> np.ndarray:
    """A finite 7-vector from ``position``/``velocity``/``effort``, else :class:`MessageRejected`.

    If ``name`` is filled it must list the Panda joints; values are reordered accordingly.
    """
    values = np.asarray(getattr(msg, field), dtype=float)
    if values.shape != (expected,):
        raise MessageRejected(f"JointState.{field} needs {expected} values, got {values.size}")
    if not np.all(np.isfinite(values)):
        raise MessageRejected(f"JointState.{field} contains NaN/inf")
    names = list(msg.name)
    if names and names != list(JOINT_NAMES[:expected]):
        try:
            order = [names.index(n) for n in JOINT_NAMES[:expected]]
        except ValueError:
            raise MessageRejected(f"JointState.name {names} does not list the Panda joints") from None
        values = values[order]
    return values


def joint_state_or_refuse(msg: JointState, logger: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """``(q, dq)`` from a state message, or ``None`` after a throttled warning with the reason.

    The one way nodes read ``/joint_states``: a malformed state is refused, never acted upon.
    """
    try:
        return joint_vector(msg, "position"), joint_vector(msg, "velocity")
    except MessageRejected as exc:
        logger.warning(f"joint state refused: {exc}", throttle_duration_sec=1.0)
        return None


def fill_joint_state(
    msg: JointState,
    stamp_ns: int,
    position: np.ndarray | None = None,
    velocity: np.ndarray | None = None,
    effort: np.ndarray | None = None,
) -> JointState:
    """Fill a reused JointState in place (names set once by :func:`new_joint_state`)."""
    ns_to_stamp(stamp_ns, msg.header.stamp)
    if position is not None:
        msg.position = position.tolist()
    if velocity is not None:
        msg.velocity = velocity.tolist()
    if effort is not None:
        msg.effort = effort.tolist()
    return msg


def new_joint_state(frame_id: str = "") -> JointState:
    msg = JointState()
    msg.name = list(JOINT_NAMES)
    msg.header.frame_id = frame_id
    return msg


def fill_wrench(msg: WrenchStamped, stamp_ns: int, wrench: np.ndarray) -> WrenchStamped:
    ns_to_stamp(stamp_ns, msg.header.stamp)
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = (float(v) for v in wrench)
    return msg


def wrench_vector(msg: WrenchStamped) -> np.ndarray:
    f, t = msg.wrench.force, msg.wrench.torque
    w = np.array([f.x, f.y, f.z, t.x, t.y, t.z])
    if not np.all(np.isfinite(w)):
        raise MessageRejected("WrenchStamped contains NaN/inf")
    return w


def fill_pose(
    msg: PoseStamped, stamp_ns: int, position: np.ndarray, quaternion_xyzw: np.ndarray
) -> PoseStamped:
    ns_to_stamp(stamp_ns, msg.header.stamp)
    p, o = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z = (float(v) for v in position)
    o.x, o.y, o.z, o.w = (float(v) for v in quaternion_xyzw)
    return msg


def pose_vectors(msg: PoseStamped) -> tuple[np.ndarray, np.ndarray]:
    """Position and unit quaternion ``[x, y, z, w]`` from a PoseStamped, or :class:`MessageRejected`."""
    p, o = msg.pose.position, msg.pose.orientation
    pos = np.array([p.x, p.y, p.z])
    quat = np.array([o.x, o.y, o.z, o.w])
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(quat))):
        raise MessageRejected("pose contains NaN/inf")
    n = np.linalg.norm(quat)
    if not 0.9 < n < 1.1:
        raise MessageRejected(f"pose orientation is not a unit quaternion (norm {n:.3f})")
    if msg.header.frame_id not in ("", BASE_FRAME, "world"):
        raise MessageRejected(f"pose frame {msg.header.frame_id!r} is not the base frame {BASE_FRAME!r}")
    return pos, quat / n

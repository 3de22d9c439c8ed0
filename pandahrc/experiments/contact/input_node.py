"""The contact episode's inputs in the node chain: the reference trajectory and the person.

One node of the experiment, composed with the real ones:

- it publishes the episode's reference trajectory (nav_msgs/Path, pose ``i`` active from its
  stamp) on ``/cartesian_impedance_controller/reference_trajectory`` until the controller holds
  it (``delivered()``, checked in-process), and only then offers the applied wrench the hardware
  waits for, so the first state already meets the reference;
- it answers every joint state with the person's wrench
  (:class:`~pandahrc.experiments.contact.operator.PegOperatorStage`), reading the EE pose and
  the ground-truth contact wrench the hardware sends before the joint state.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.node import Node

from pandahrc.experiments.contact.operator import PegOperatorStage, PersonInput
from pandahrc.ros import topics
from pandahrc.ros.codecs import (
    JointStateCodec,
    JointStateSample,
    PoseSample,
    PoseStampedCodec,
    WrenchSample,
    WrenchStampedCodec,
)
from pandahrc.ros.conventions import BASE_FRAME, ns_to_stamp
from pandahrc.ros.transport import STATE_QOS, Outlet, subscribe


def reference_path(times_ns: Sequence[int], poses: Sequence[tuple[np.ndarray, np.ndarray]]) -> Path:
    """A nav_msgs/Path of stamped EE poses (position, quaternion ``[x, y, z, w]``) in the base frame."""
    msg = Path()
    msg.header.frame_id = BASE_FRAME
    for t, (p, q) in zip(times_ns, poses, strict=True):
        ps = PoseStamped()
        ps.header.frame_id = BASE_FRAME
        ns_to_stamp(int(t), ps.header.stamp)
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = (float(v) for v in p)
        o = ps.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in q)
        msg.poses.append(ps)
    return msg


class EpisodeInputNode(Node):
    """The reference, then ``stage.step`` per joint state; a lockstep resend gets the same wrench."""

    def __init__(self, stage: PegOperatorStage, reference: Path, fast: bool = True, **kwargs: Any) -> None:
        super().__init__("contact_episode_inputs", **kwargs)
        self.stage = stage
        self.fast = fast
        self.delivered: Callable[[], bool] = lambda: False  # set once the controller exists
        self._reference = reference
        self.pub_reference = self.create_publisher(Path, topics.IMPEDANCE_REFERENCE, 5)
        self.pub: Outlet | None = None  # the applied wrench, offered once the reference is held
        self._last: Any = None
        self._pose: PoseSample | None = None
        self._contact: WrenchSample | None = None
        subscribe(self, PoseStampedCodec(BASE_FRAME), topics.CURRENT_POSE, self._on_pose, STATE_QOS, fast)
        subscribe(
            self, WrenchStampedCodec(BASE_FRAME), topics.GT_CONTACT_WRENCH, self._on_contact, STATE_QOS, fast
        )
        subscribe(self, JointStateCodec(7, 7, 7), topics.JOINT_STATES, self._on_state, STATE_QOS, fast)
        self._timer = self.create_timer(0.01, self._offer_reference)

    def _offer_reference(self) -> None:
        if self.delivered():
            self._timer.cancel()
            if self.pub is None:
                body = WrenchStampedCodec(self.stage.body)
                self.pub = Outlet(self, body, topics.APPLIED_WRENCH, STATE_QOS, self.fast)
        elif self.pub_reference.get_subscription_count() > 0:
            self.pub_reference.publish(self._reference)

    def _on_pose(self, msg: PoseSample) -> None:
        self._pose = msg

    def _on_contact(self, msg: WrenchSample) -> None:
        self._contact = msg

    def _on_state(self, msg: JointStateSample) -> None:
        if self.pub is None:
            raise RuntimeError("a joint state before the controller held the reference trajectory")
        if self._last is None or msg.stamp_ns != self._last.stamp_ns:
            pose, contact = self._pose, self._contact
            if pose is None or pose.stamp_ns != msg.stamp_ns:
                raise RuntimeError(
                    f"no EE pose for the state at {msg.stamp_ns} ns (the hardware sends it first)"
                )
            if contact is None or contact.stamp_ns != msg.stamp_ns:
                raise RuntimeError(
                    f"no contact wrench for the state at {msg.stamp_ns} ns (the hardware sends it first)"
                )
            inputs = PersonInput(msg.stamp_ns, msg.position, msg.velocity, pose.position, contact.wrench)
            self._last = self.stage.step(inputs)
        self.pub.publish(self._last.stamp_ns, self._last.wrench)

"""An experiment's own input as a node: answers every joint state with the wrench of a stage.

A scripted person of an experiment (a stage whose ``step`` takes a :class:`StateWithPose` and
returns an :class:`~pandahrc.stages.human_operator.AppliedWrench`) runs in the direct loop as
it is and in the node chain inside this node, which publishes ``/hardware/applied_wrench``
stamped like the state (the hardware waits for it in lockstep). An output with a
``classifier_state`` is also published, before the wrench, as the contact classifier's state
(std_msgs/UInt8 on ``/contact_classifier/state``): a scripted label the controllers read for
the next state.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from rclpy.node import Node

from pandahrc.ros import topics
from pandahrc.ros.codecs import (
    JointStateCodec,
    JointStateSample,
    PoseSample,
    PoseStampedCodec,
    UInt8Codec,
    WrenchStampedCodec,
)
from pandahrc.ros.conventions import BASE_FRAME
from pandahrc.ros.transport import STATE_QOS, Outlet, subscribe

CLASSIFIER_STATE = "/contact_classifier/state"


class StateWithPose(NamedTuple):
    """What an experiment's input reads of a state: joints and the measured EE pose."""

    stamp_ns: int
    q: np.ndarray  # (7,) rad
    dq: np.ndarray  # (7,) rad/s
    ee_position: np.ndarray  # (3,) m, base frame (the hardware's current_pose)
    ee_quaternion: np.ndarray | None = None  # (4,) [x, y, z, w], base frame (the same message)


class WrenchInputNode(Node):
    """``stage.step`` per joint state; a lockstep resend gets the same wrench again."""

    def __init__(self, name: str, stage: Any, fast: bool = True, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.stage = stage
        self._last: Any = None
        self.pub = Outlet(self, WrenchStampedCodec(stage.body), topics.APPLIED_WRENCH, STATE_QOS, fast)
        self.pub_label = Outlet(self, UInt8Codec(), CLASSIFIER_STATE, 20, fast)
        self._pose: PoseSample | None = None
        # the hardware publishes a state's pose before its joint state
        subscribe(self, PoseStampedCodec(BASE_FRAME), topics.CURRENT_POSE, self._on_pose, STATE_QOS, fast)
        subscribe(self, JointStateCodec(7, 7, 7), topics.JOINT_STATES, self._on_state, STATE_QOS, fast)

    def _on_pose(self, msg: PoseSample) -> None:
        self._pose = msg

    def _on_state(self, msg: JointStateSample) -> None:
        if self._last is None or msg.stamp_ns != self._last.stamp_ns:
            pose = self._pose
            if pose is None or pose.stamp_ns != msg.stamp_ns:
                raise RuntimeError(
                    f"no EE pose for the state at {msg.stamp_ns} ns (the hardware sends it first)"
                )
            inputs = StateWithPose(msg.stamp_ns, msg.position, msg.velocity, pose.position, pose.quaternion)
            self._last = self.stage.step(inputs)
        if self._last.classifier_state is not None:
            self.pub_label.publish(int(self._last.classifier_state))
        self.pub.publish(self._last.stamp_ns, self._last.wrench)

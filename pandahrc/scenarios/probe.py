"""A node that records selected topics into arrays, for scenario metrics (not a bag)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from pandahrc.nodes.hardware_node import STATE_QOS
from pandahrc.ros.conventions import stamp_to_ns


def _joint_state(msg: JointState) -> tuple[int, list[float]]:
    return stamp_to_ns(msg.header.stamp), [*msg.position, *msg.velocity, *msg.effort]


def _wrench(msg: WrenchStamped) -> tuple[int, list[float]]:
    f, t = msg.wrench.force, msg.wrench.torque
    return stamp_to_ns(msg.header.stamp), [f.x, f.y, f.z, t.x, t.y, t.z]


def _pose(msg: PoseStamped) -> tuple[int, list[float]]:
    p, o = msg.pose.position, msg.pose.orientation
    return stamp_to_ns(msg.header.stamp), [p.x, p.y, p.z, o.x, o.y, o.z, o.w]


EXTRACTORS: dict[type, Callable[[Any], tuple[int, list[float]]]] = {
    JointState: _joint_state,
    WrenchStamped: _wrench,
    PoseStamped: _pose,
}


class Series:
    """Time-stamped rows of one topic; ``t`` [s] and ``values`` (n, k) once :meth:`arrays` is called."""

    def __init__(self) -> None:
        self._t: list[int] = []
        self._v: list[list[float]] = []

    def append(self, t_ns: int, values: list[float]) -> None:
        if self._t and t_ns <= self._t[-1]:
            return  # duplicates (lockstep resends) and reordering are dropped
        self._t.append(t_ns)
        self._v.append(values)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(self._t, dtype=np.int64) * 1e-9, np.asarray(self._v, dtype=float)

    def __len__(self) -> int:
        return len(self._t)


class Probe(Node):
    """Subscribes ``topics`` (name -> message type) and keeps every message as a row."""

    def __init__(self, topics: dict[str, type], **kwargs: Any) -> None:
        super().__init__("scenario_probe", **kwargs)
        self.series: dict[str, Series] = {name: Series() for name in topics}
        self._counter = 0
        for name, msg_type in topics.items():
            if msg_type is Float64MultiArray:
                self.create_subscription(msg_type, name, self._array_cb(name), STATE_QOS)
            else:
                extract = EXTRACTORS[msg_type]
                self.create_subscription(msg_type, name, self._cb(name, extract), STATE_QOS)

    def _cb(self, name: str, extract: Callable[[Any], tuple[int, list[float]]]) -> Callable[[Any], None]:
        series = self.series[name]

        def callback(msg: Any) -> None:
            t, v = extract(msg)
            series.append(t, v)

        return callback

    def _array_cb(self, name: str) -> Callable[[Float64MultiArray], None]:
        series = self.series[name]

        def callback(msg: Float64MultiArray) -> None:
            self._counter += 1  # no stamp: rows are indexed by arrival
            series.append(self._counter, list(msg.data))

        return callback

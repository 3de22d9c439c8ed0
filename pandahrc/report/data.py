"""A bag loaded for plotting: per-topic arrival times and, for known types, numeric arrays.

One pass over the bag: every message's ``log_time`` is kept (counts, rates, gaps); messages
of the topics a figure asked for are deserialized and flattened by a per-type extractor into
a ``(N, k)`` float array with named columns. Types without an extractor (``nav_msgs/Path``,
``visualization_msgs/MarkerArray``, ...) keep only their last message in :attr:`TopicSeries.last`.
Time axis: seconds since the bag start, from ``log_time`` (receive or simulated time).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pandahrc.bags.errors import BagError
from pandahrc.bags.reader import BagReader, TopicInfo

Row = list[float]


def _stamp(msg: Any) -> float:
    s = msg.header.stamp
    return s.sec + s.nanosec * 1e-9


def _pose(msg: Any) -> tuple[list[str], Row]:
    p, q = msg.pose.position, msg.pose.orientation
    return ["x", "y", "z", "qx", "qy", "qz", "qw"], [p.x, p.y, p.z, q.x, q.y, q.z, q.w]


def _wrench(msg: Any) -> tuple[list[str], Row]:
    f, m = msg.wrench.force, msg.wrench.torque
    return ["fx", "fy", "fz", "mx", "my", "mz"], [f.x, f.y, f.z, m.x, m.y, m.z]


def _joint_state(msg: Any) -> tuple[list[str], Row]:
    names = list(msg.name) or [
        f"joint{i + 1}" for i in range(max(len(msg.position), len(msg.velocity), len(msg.effort)))
    ]
    cols: list[str] = []
    row: Row = []
    for field_name in ("position", "velocity", "effort"):
        values = list(getattr(msg, field_name))
        values += [float("nan")] * (len(names) - len(values))
        cols += [f"{field_name}.{n}" for n in names]
        row += values[: len(names)]
    return cols, row


def status_labels(msg: Any) -> list[str]:
    """Line labels of a Float64MultiArray: ``layout.dim[0].label`` if it lists names, else ``[i]``."""
    n = len(msg.data)
    if msg.layout.dim:
        names = [s.strip() for s in msg.layout.dim[0].label.split(",")]
        if len(names) == n and all(names):
            return names
    return [f"[{i}]" for i in range(n)]


def _multi_array(msg: Any) -> tuple[list[str], Row]:
    return status_labels(msg), [float(v) for v in msg.data]


#: type -> (message -> (column names, row)); the header stamp is taken when the type has one
EXTRACTORS: dict[str, Callable[[Any], tuple[list[str], Row]]] = {
    "geometry_msgs/msg/PoseStamped": _pose,
    "geometry_msgs/msg/WrenchStamped": _wrench,
    "sensor_msgs/msg/JointState": _joint_state,
    "std_msgs/msg/Float64MultiArray": _multi_array,
}


@dataclass
class TopicSeries:
    """Decoded samples of one topic."""

    topic: str
    type: str
    t: np.ndarray  # [s] since bag start (log_time)
    stamp: np.ndarray  # header stamps [s] (NaN where the type has no header)
    values: np.ndarray  # (N, k)
    columns: list[str]
    last: Any = None  # the last decoded message

    def column(self, name: str) -> np.ndarray:
        return self.values[:, self.columns.index(name)]

    def block(self, prefix: str) -> tuple[list[str], np.ndarray]:
        """Columns ``prefix.*`` (e.g. ``effort`` of a JointState): names and ``(N, k)`` values."""
        idx = [i for i, c in enumerate(self.columns) if c.startswith(prefix + ".")]
        return [self.columns[i][len(prefix) + 1 :] for i in idx], self.values[:, idx]


@dataclass
class BagData:
    """What the figure makers and the summary read."""

    path: Path
    topics: dict[str, TopicInfo]
    start_ns: int
    end_ns: int
    arrivals: dict[str, np.ndarray] = field(default_factory=dict)  # log times [s] since start
    series: dict[str, TopicSeries] = field(default_factory=dict)
    damage: str | None = None

    @property
    def duration_s(self) -> float:
        return max(0, self.end_ns - self.start_ns) * 1e-9

    def types(self) -> dict[str, str]:
        return {name: info.type for name, info in self.topics.items()}


class _Accumulator:
    def __init__(self, topic: str, type_name: str, extractor: Callable[[Any], tuple[list[str], Row]] | None):
        self.topic, self.type, self.extractor = topic, type_name, extractor
        self.t: list[float] = []
        self.stamp: list[float] = []
        self.rows: list[Row] = []
        self.columns: list[str] = []
        self.last: Any = None

    def add(self, t: float, msg: Any) -> None:
        self.last = msg
        if self.extractor is None:
            return
        cols, row = self.extractor(msg)
        if len(cols) > len(self.columns):
            self.columns = cols
        self.t.append(t)
        self.stamp.append(_stamp(msg) if hasattr(msg, "header") else float("nan"))
        self.rows.append(row)

    def series(self) -> TopicSeries:
        width = len(self.columns)
        values = np.full((len(self.rows), width), np.nan)
        for i, row in enumerate(self.rows):
            values[i, : len(row)] = row[:width]
        return TopicSeries(
            self.topic,
            self.type,
            np.asarray(self.t),
            np.asarray(self.stamp),
            values,
            list(self.columns),
            self.last,
        )


def load(path: str | Path, decode: Iterable[str]) -> BagData:
    """Read the bag once: arrival times of every topic, decoded series of ``decode`` topics."""
    from rclpy.serialization import deserialize_message

    bag = BagReader(path)
    data = BagData(Path(path), bag.topics, bag.start_ns, bag.end_ns, damage=bag.damage)
    wanted = [t for t in dict.fromkeys(decode) if t in bag.topics]
    classes: dict[str, Any] = {}
    for topic in wanted:
        try:
            classes[topic] = bag.message_classes([topic])[topic]
        except BagError:
            continue  # type not installed: counted, not plotted
    acc = {t: _Accumulator(t, bag.topics[t].type, EXTRACTORS.get(bag.topics[t].type)) for t in classes}
    arrivals: dict[str, list[float]] = {t: [] for t in bag.topics}
    t0 = bag.start_ns
    for raw in bag.messages():
        t = (raw.log_time - t0) * 1e-9
        arrivals[raw.topic].append(t)
        a = acc.get(raw.topic)
        if a is not None:
            a.add(t, deserialize_message(raw.data, classes[raw.topic]))
    data.arrivals = {k: np.asarray(v) for k, v in arrivals.items()}
    data.series = {k: a.series() for k, a in acc.items()}
    data.damage = bag.damage  # reading can find a damaged chunk the summary did not show
    return data

"""A demonstration bag as the IRLC reference ``xi_R`` (Paper III Sec. 2): the EE pose stream
(``geometry_msgs/PoseStamped`` on ``/franka_robot_state_broadcaster/current_pose``) read back
as a time-indexed :class:`~pandahrc.learning.pose_trajectory.PoseTrajectory` on the 1 ms grid,
and what makes a bag unusable as one.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pandahrc.learning.pose_bag import BagError, read_poses
from pandahrc.learning.pose_trajectory import PoseTrajectory
from pandahrc.ros.topics import CURRENT_POSE

DEMO_TOPIC = CURRENT_POSE
MIN_DURATION = 0.5  # s, shorter demonstrations are refused
MAX_GAP = 0.05  # s, a larger gap between consecutive poses means lost data


class DemonstrationError(ValueError):
    """A demonstration that cannot be recorded or used; one-line message."""


def load_demonstration(bag: str | Path, topic: str = DEMO_TOPIC) -> PoseTrajectory:
    """The demonstration ``xi_R`` of a bag as a 1 ms time-indexed trajectory (timing kept).

    Raises :class:`BagError` for an unreadable/truncated bag or a missing pose topic and
    :class:`DemonstrationError` for unusable content (too short, gaps, unordered stamps).
    """
    series = read_poses(bag, topic)
    t = (series.stamps_ns - series.stamps_ns[0]) * 1e-9
    if t.size < 2 or t[-1] < MIN_DURATION:
        raise DemonstrationError(
            f"demonstration in {str(bag)!r} lasts {t[-1] if t.size else 0.0:.3f} s "
            f"(< {MIN_DURATION} s) on {topic}"
        )
    gaps = np.diff(t)
    if np.any(gaps <= 0):
        raise DemonstrationError(f"demonstration in {str(bag)!r} has repeated or unordered stamps on {topic}")
    if gaps.max() > MAX_GAP:
        k = int(np.argmax(gaps))
        raise DemonstrationError(
            f"demonstration in {str(bag)!r} has a {gaps.max() * 1e3:.0f} ms gap at t = {t[k]:.3f} s "
            f"on {topic} "
            "(lost messages)"
        )
    norms = np.linalg.norm(series.quaternions, axis=1)
    if np.any(np.abs(norms - 1.0) > 1e-3):
        raise DemonstrationError(f"demonstration in {str(bag)!r} has non-unit quaternions on {topic}")
    return PoseTrajectory.from_samples(series.stamps_ns * 1e-9, series.positions, series.quaternions)


__all__ = ["DEMO_TOPIC", "BagError", "DemonstrationError", "load_demonstration"]

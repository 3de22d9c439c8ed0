"""Panda joint limits from the official joint-limit table.

Source: Franka docs ``control-parameters-joint-panda.csv`` (same numbers in libfranka 0.9.2
``rate_limiting.h`` and franka_ros ``joint_limits.yaml``). Do not take Panda numbers from
libfranka >= 0.10, which ships FR3 values.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

JOINT_NAMES: tuple[str, ...] = tuple(f"panda_joint{i}" for i in range(1, 8))


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits, SI units, arrays of length 7."""

    q_min: np.ndarray  # rad
    q_max: np.ndarray  # rad
    dq_max: np.ndarray  # rad/s
    ddq_max: np.ndarray  # rad/s^2
    dddq_max: np.ndarray  # rad/s^3
    tau_max: np.ndarray  # Nm
    dtau_max: np.ndarray  # Nm/s

    @property
    def q_mid(self) -> np.ndarray:
        """Joint mid-range (rad), used as the null-space posture target in Paper V Eq. 16."""
        return 0.5 * (self.q_min + self.q_max)


PANDA_LIMITS = JointLimits(
    q_min=np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973]),
    q_max=np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973]),
    dq_max=np.array([2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100]),
    ddq_max=np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]),
    dddq_max=np.array([7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0]),
    tau_max=np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]),
    dtau_max=np.full(7, 1000.0),
)

#: Cartesian limits (docs ``control_parameters.rst``): translation m/s, rotation rad/s.
CARTESIAN_VELOCITY_MAX = (1.7, 2.5)

#: A comfortable start configuration (franka_ros2 fake-hardware initial q).
Q_READY = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])

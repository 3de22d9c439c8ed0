"""Time-indexed end-effector pose trajectories in the 6-D pose vector ``xi`` of Paper III.

Paper III writes the EE pose as a vector ``xi in R^6`` (position and orientation, Sec. 2.1) and
adds/subtracts poses freely (Eqs. 11, 13, 17). The physically consistent reading used here:
``xi = [p ; phi]`` with ``p`` the position [m] and ``phi = log(R R_0^T)`` the rotation vector
[rad] of the orientation relative to a fixed chart orientation ``R_0`` (the first pose of the
demonstration), expressed in the base frame. In this chart the update law (13) and its closed
form (17) are exact linear vector algebra; the chart is valid for rotations below pi from
``R_0`` (the tasks here stay within a few degrees). ``dxi`` is the time derivative of these
coordinates (finite differences on the 1 ms grid), which for small ``phi`` equals the angular
velocity.

References are time-indexed: sample ``k`` is the pose at ``t_k = t_0 + k h``, ``h = 1 ms``; the
demonstration's timing is kept (no time scaling).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pandahrc.control.orientation import matrix_from_quat, quat_from_matrix

SAMPLE_PERIOD = 1e-3  # h [s], the robot's control period


def rotation_log(R: np.ndarray) -> np.ndarray:
    """Rotation vector ``theta * axis`` [rad] of the rotation matrix ``R`` (theta in [0, pi])."""
    cos_t = np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0)
    theta = float(np.arccos(cos_t))
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if theta < 1e-9:
        return 0.5 * w
    if np.pi - theta < 1e-6:
        # near pi: axis from the symmetric part
        A = 0.5 * (R + np.eye(3))
        axis = A[:, int(np.argmax(np.diag(A)))]
        axis = axis / np.linalg.norm(axis)
        return theta * axis
    return theta / (2.0 * np.sin(theta)) * w


def rotation_exp(phi: np.ndarray) -> np.ndarray:
    """Rotation matrix of the rotation vector ``phi`` [rad] (Rodrigues)."""
    theta = float(np.linalg.norm(phi))
    K = np.array([[0.0, -phi[2], phi[1]], [phi[2], 0.0, -phi[0]], [-phi[1], phi[0], 0.0]])
    if theta < 1e-9:
        return np.eye(3) + K
    return np.eye(3) + np.sin(theta) / theta * K + (1.0 - np.cos(theta)) / theta**2 * (K @ K)


@dataclass(frozen=True)
class PoseChart:
    """The chart ``xi = [p ; log(R R_0^T)]`` around a fixed orientation ``R_0``."""

    rotation0: np.ndarray  # (3, 3) R_0, base <- EE

    def to_vector(self, position: np.ndarray, quaternion: np.ndarray) -> np.ndarray:
        """``xi = [p ; log(R(q) R_0^T)]`` [m; rad] for one pose (quaternion ``[x, y, z, w]``)."""
        R = matrix_from_quat(np.asarray(quaternion, dtype=float))
        return np.concatenate([np.asarray(position, dtype=float), rotation_log(R @ self.rotation0.T)])

    def to_vectors(self, positions: np.ndarray, quaternions: np.ndarray) -> np.ndarray:
        """Row-wise :meth:`to_vector`: (N, 3), (N, 4) -> (N, 6)."""
        return np.array([self.to_vector(p, q) for p, q in zip(positions, quaternions, strict=True)])

    def to_pose(self, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Inverse chart: position [m] and quaternion ``[x, y, z, w]`` of ``xi``."""
        return np.asarray(xi[:3], dtype=float).copy(), quat_from_matrix(rotation_exp(xi[3:]) @ self.rotation0)


def time_derivative(xi: np.ndarray, dt: float = SAMPLE_PERIOD) -> np.ndarray:
    """``dxi/dt`` by central differences (one-sided at the ends), same shape as ``xi``."""
    xi = np.asarray(xi, dtype=float)
    if xi.shape[0] < 2:
        return np.zeros_like(xi)
    return np.gradient(xi, dt, axis=0)


@dataclass
class PoseTrajectory:
    """A time-indexed trajectory on the 1 ms grid: ``xi[k]`` is the pose at ``t0 + k h``."""

    chart: PoseChart
    xi: np.ndarray  # (N, 6) [m; rad]
    t0: float = 0.0  # s, time of sample 0

    def __post_init__(self) -> None:
        self.xi = np.asarray(self.xi, dtype=float)
        if self.xi.ndim != 2 or self.xi.shape[1] != 6 or self.xi.shape[0] < 2:
            raise ValueError(f"a pose trajectory needs (N >= 2, 6) samples, got {self.xi.shape}")
        if not np.all(np.isfinite(self.xi)):
            raise ValueError("pose trajectory contains NaN/inf")

    def __len__(self) -> int:
        return int(self.xi.shape[0])

    @property
    def duration(self) -> float:
        """``(N - 1) h`` [s]."""
        return (len(self) - 1) * SAMPLE_PERIOD

    @property
    def times(self) -> np.ndarray:
        """``t0 + k h`` [s]."""
        return self.t0 + SAMPLE_PERIOD * np.arange(len(self))

    def velocity(self) -> np.ndarray:
        """``dxi/dt`` [m/s; rad/s], (N, 6)."""
        return time_derivative(self.xi)

    def pose(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Position and quaternion of sample ``k``."""
        return self.chart.to_pose(self.xi[k])

    def with_values(self, xi: np.ndarray) -> PoseTrajectory:
        """The same time grid and chart with other values."""
        return PoseTrajectory(self.chart, np.asarray(xi, dtype=float).copy(), self.t0)

    def first(self, duration: float) -> PoseTrajectory:
        """The samples of the first ``duration`` seconds (all of them if it is longer)."""
        n = min(len(self), int(round(duration / SAMPLE_PERIOD)) + 1)
        return self.with_values(self.xi[:n])

    @classmethod
    def from_samples(
        cls,
        times: np.ndarray,
        positions: np.ndarray,
        quaternions: np.ndarray,
        chart: PoseChart | None = None,
    ) -> PoseTrajectory:
        """Resample stamped poses onto the 1 ms grid from the first stamp (linear in the chart).

        The timing of the samples is kept (no time scaling); the chart orientation defaults
        to the first sample's orientation. Quaternions are sign-aligned before use.
        """
        t = np.asarray(times, dtype=float)
        P = np.asarray(positions, dtype=float)
        Q = np.asarray(quaternions, dtype=float)
        if t.ndim != 1 or t.size < 2 or P.shape != (t.size, 3) or Q.shape != (t.size, 4):
            raise ValueError("from_samples needs >= 2 stamped poses with (N,), (N, 3), (N, 4) shapes")
        if np.any(np.diff(t) <= 0):
            raise ValueError("pose stamps must be strictly increasing")
        chart = chart or PoseChart(matrix_from_quat(Q[0]))
        xi_s = chart.to_vectors(P, Q)
        grid = t[0] + SAMPLE_PERIOD * np.arange(int(np.floor((t[-1] - t[0]) / SAMPLE_PERIOD + 1e-9)) + 1)
        xi = np.column_stack([np.interp(grid, t, xi_s[:, j]) for j in range(6)])
        return cls(chart, xi, float(t[0]))

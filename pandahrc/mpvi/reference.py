"""Time-indexed position reference ``rho_d(t)`` sampled over the horizon (Paper VI Eqs. 39, 43, 74).

A piecewise-linear path through ``(t_i, p_i)``: held at ``p_0`` before ``t_0`` and at ``p_n`` after
``t_n`` (velocity 0 there). ``linear_ramp`` is Eq. 74; a single point is a fixed equilibrium.
"""

from __future__ import annotations

from bisect import bisect_right

import numpy as np


class PathReference:
    """``rho_d(t)`` and ``rho_d_dot(t)`` of a piecewise-linear path (m-dimensional)."""

    def __init__(self, times: np.ndarray, positions: np.ndarray) -> None:
        t = np.asarray(times, dtype=float).reshape(-1)
        p = np.asarray(positions, dtype=float)
        if p.ndim != 2 or p.shape[0] != t.size or t.size == 0:
            raise ValueError(f"path needs n times and (n, m) positions, got {t.shape} and {p.shape}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))):
            raise ValueError("path contains NaN/inf")
        if np.any(np.diff(t) < 0):
            raise ValueError("path times must not decrease")
        self.times = t
        self.positions = p
        dt = np.diff(t)
        slopes = np.zeros((t.size + 1, p.shape[1]))  # segment i: between t_{i-1} and t_i (0 and n: held)
        ok = dt > 0
        slopes[1:-1][ok] = np.diff(p, axis=0)[ok] / dt[ok, None]
        self._slopes = slopes
        self._origin = np.vstack([p[:1], p])  # segment start positions
        self._start = np.concatenate([t[:1], t])
        self._times_list = t.tolist()
        self._velocity_rows: dict[tuple[int, int], np.ndarray] = {}  # read-only (n, m) slope rows

    @classmethod
    def linear_ramp(
        cls, start: np.ndarray, end: np.ndarray, duration: float, t0: float = 0.0
    ) -> PathReference:
        """Eq. 74: ``rho_d(t) = rho_0 + (rho_F - rho_0) (t - t0) / duration``, held outside."""
        if duration <= 0:
            raise ValueError(f"ramp duration must be > 0 s, got {duration}")
        return cls(np.array([t0, t0 + duration]), np.vstack([start, end]))

    @classmethod
    def fixed(cls, position: np.ndarray) -> PathReference:
        return cls(np.zeros(1), np.asarray(position, dtype=float).reshape(1, -1))

    @property
    def dim(self) -> int:
        return self.positions.shape[1]

    @property
    def end_time(self) -> float:
        return float(self.times[-1])

    def sample(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities (len(times), m) at ``times`` [s]."""
        t = np.asarray(times, dtype=float)
        seg = np.searchsorted(self.times, t, side="right")  # 0 before start, n after end
        slope = self._slopes[seg]
        pos = self._origin[seg] + slope * (t - self._start[seg])[:, None]
        return pos, slope

    def sample_ahead(self, t: float, lead: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``sample(t + lead)`` for ascending ``lead``; when all of them fall on one segment (the
        usual case over a 1 s horizon) three array operations instead of a gather.

        The velocity is then a cached read-only array of the segment's slope."""
        seg = bisect_right(self._times_list, t)
        if seg != bisect_right(self._times_list, t + float(lead[-1])):
            return self.sample(t + lead)
        slope = self._slopes[seg]
        pos = np.multiply.outer(lead + (t - float(self._start[seg])), slope)
        pos += self._origin[seg]
        vel = self._velocity_rows.get((seg, pos.shape[0]))
        if vel is None:
            vel = np.tile(slope, (pos.shape[0], 1))
            vel.flags.writeable = False
            self._velocity_rows[(seg, pos.shape[0])] = vel
        return pos, vel

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        p, v = self.sample(np.array([t]))
        return p[0], v[0]

"""The recent estimated wrench and EE velocity, for the contact-time backward search (Alg. 1 L. 4/10)."""

from __future__ import annotations

import numpy as np


class SignalHistory:
    """Last ``capacity`` samples: force (3) [N], moment (3) [Nm], velocity (3) [m/s], time [ns]."""

    def __init__(self, capacity: int) -> None:
        if capacity < 2:
            raise ValueError(f"history needs capacity >= 2, got {capacity}")
        self.capacity = int(capacity)
        self._force = np.zeros((self.capacity, 3))
        self._velocity = np.zeros((self.capacity, 3))
        self._moment = np.zeros((self.capacity, 3))
        self._time = np.zeros(self.capacity, dtype=np.int64)
        self.count = 0  # samples pushed since reset

    def reset(self) -> None:
        self.count = 0

    def push(
        self, time_ns: int, force: np.ndarray, velocity: np.ndarray, moment: np.ndarray | None = None
    ) -> None:
        slot = self.count % self.capacity
        self._force[slot] = force
        self._moment[slot] = 0.0 if moment is None else moment
        self._velocity[slot] = velocity
        self._time[slot] = time_ns
        self.count += 1

    @property
    def size(self) -> int:
        """Samples held (``<= capacity``)."""
        return min(self.count, self.capacity)

    def recent(self, length: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The last ``min(length, size)`` samples in time order: (time_ns, force, velocity, moment)."""
        n = min(int(length), self.size)
        idx = (np.arange(self.count - n, self.count)) % self.capacity
        return self._time[idx], self._force[idx], self._velocity[idx], self._moment[idx]

"""The recent estimated wrench and EE velocity the detector looks back on (Alg. 1 L. 4/10, robust tests).

Two sources with the same :meth:`recent` interface (:class:`pandahrc.contact.evidence.Signals`):
:class:`SignalHistory`, the live detector's ring buffer, and :class:`RecordedSignals`, a cursor
into a recorded episode (the offline replay). Both return the last samples in time order, the
moment ``None`` when it was never given, so live and replayed evidence are computed by the same
functions (:mod:`pandahrc.contact.evidence`).
"""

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
        self.has_moment = False  # a moment was given with some sample since reset

    def reset(self) -> None:
        self.count = 0
        self.has_moment = False

    def push(
        self, time_ns: int, force: np.ndarray, velocity: np.ndarray, moment: np.ndarray | None = None
    ) -> None:
        slot = self.count % self.capacity
        self._force[slot] = force
        if moment is None:
            self._moment[slot] = 0.0
        else:
            self._moment[slot] = moment
            self.has_moment = True
        self._velocity[slot] = velocity
        self._time[slot] = time_ns
        self.count += 1

    @property
    def size(self) -> int:
        """Samples held (``<= capacity``)."""
        return min(self.count, self.capacity)

    def recent(self, length: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
        """The last ``min(length, size)`` samples in time order: (time_ns, force, velocity, moment | None)."""
        n = min(int(length), self.size)
        start = (self.count - n) % self.capacity
        if start + n <= self.capacity:  # contiguous: views, no copy
            idx: slice | np.ndarray = slice(start, start + n)
        else:
            idx = (np.arange(self.count - n, self.count)) % self.capacity
        moment = self._moment[idx] if self.has_moment else None
        return self._time[idx], self._force[idx], self._velocity[idx], moment


class RecordedSignals:
    """A recorded episode seen up to sample :attr:`index` (inclusive), as the live history would hold it."""

    def __init__(
        self,
        time_ns: np.ndarray,
        force: np.ndarray,
        velocity: np.ndarray,
        moment: np.ndarray | None,
        capacity: int,
    ) -> None:
        self.time_ns, self.force, self.velocity, self.moment = time_ns, force, velocity, moment
        self.capacity = int(capacity)
        self.index = 0

    @property
    def has_moment(self) -> bool:
        return self.moment is not None

    def recent(self, length: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
        n = min(int(length), self.capacity, self.index + 1)
        lo, hi = self.index + 1 - n, self.index + 1
        moment = None if self.moment is None else self.moment[lo:hi]
        return self.time_ns[lo:hi], self.force[lo:hi], self.velocity[lo:hi], moment

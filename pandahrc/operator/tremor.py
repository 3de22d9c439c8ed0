"""Physiological tremor: band-limited hand displacement (default 8-12 Hz), seeded."""

from __future__ import annotations

import numpy as np


class Tremor:
    """Sum of ``components`` sinusoids per axis, frequencies uniform in ``band``, random phases.

    ``x(t) = sum_j a sin(2 pi f_j t + phi_j)`` with ``a = rms sqrt(2 / components)``, so each axis has
    the requested RMS [m] and no energy outside the band.
    """

    def __init__(
        self,
        rms: float,
        rng: np.random.Generator,
        band: tuple[float, float] = (8.0, 12.0),
        components: int = 6,
        axes: int = 3,
    ) -> None:
        if rms < 0 or not np.isfinite(rms):
            raise ValueError(f"tremor rms must be >= 0, got {rms}")
        lo, hi = band
        if not 0.0 < lo < hi:
            raise ValueError(f"tremor band must satisfy 0 < lo < hi, got {band}")
        self.rms = float(rms)
        self.band = (float(lo), float(hi))
        self._omega = 2.0 * np.pi * rng.uniform(lo, hi, size=(axes, components))
        self._phase = rng.uniform(0.0, 2.0 * np.pi, size=(axes, components))
        self._amp = self.rms * np.sqrt(2.0 / components)

    def displacement(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Tremor displacement [m] and its velocity [m/s] at time ``t`` [s]."""
        arg = self._omega * t + self._phase
        return self._amp * np.sin(arg).sum(axis=1), self._amp * (self._omega * np.cos(arg)).sum(axis=1)

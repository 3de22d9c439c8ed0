"""Null-space motion added to the MPC velocity reference (Paper I Sec. 2.2, Eqs. 15-19).

    gamma = J(q) dq                                             (15)  EE twist
    dq    = J^+ gamma + N(q) dq_a,  N = I - J^+ J               (16)  J^+ Moore-Penrose
    n     = N(q) dq_a / |N(q) dq_a|                             (17)  unit null-space vector
    dq_NS = n alpha sin(2 pi (t - t_0) / T)                     (18)
    dq_ref = dq_MPC + dq_NS                                     (19)

``n`` is re-sampled every ``sampling_period`` (Exp. 1: 1, 2, 5, 10 ms) from the measured
configuration and held in between, while the sine is evaluated every cycle. For a full-rank
6x7 Jacobian the null space is one-dimensional, so ``n`` is unique up to its sign; the
arbitrary ``dq_a`` only picks the sign. We use ``dq_a`` = the previous unit vector (so the sign
never flips between samples, nor across a :meth:`NullSpaceMotion.reset` for a new goal) and
``initial_direction`` for the very first sample.

``T`` is the trajectory length (Exp. 2: "the sinusoidal scaling function's period was equal to
the length of the trajectory", so the first and last references are 0) or a fixed period
(Exp. 1: 1 Hz).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from scipy.linalg.lapack import dsyev


def nullspace_projector(J: np.ndarray) -> np.ndarray:
    """``N = I - J^+ J`` (Eq. 16) with the Moore-Penrose pseudo-inverse."""
    return np.eye(J.shape[1]) - np.linalg.pinv(J) @ J


def unit_nullspace_vector(J: np.ndarray, dq_a: np.ndarray) -> np.ndarray:
    """Eq. 17. Raises ``ValueError`` when ``dq_a`` has no null-space component.

    For a full-row-rank ``J``, ``J^+ = J^T (J J^T)^-1`` so ``N dq_a = dq_a - J^T (J J^T)^-1 J dq_a``
    (one 6x6 solve, ~5x cheaper than the SVD); near a singularity (condition number of ``J J^T``
    1e8 or more, from its eigenvalues: LAPACK's symmetric solver, a third of ``np.linalg.cond``'s
    SVD) the SVD pseudo-inverse is used.
    """
    a = np.asarray(dq_a, dtype=float)
    JJt = J @ J.T
    eig = dsyev(JJt, compute_v=0)[0]  # ascending
    if eig[0] > 0.0 and eig[-1] < 1e8 * eig[0]:
        v = a - J.T @ np.linalg.solve(JJt, J @ a)
    else:
        v = nullspace_projector(J) @ a
    norm = float(np.linalg.norm(v))
    if norm < 1e-9:
        raise ValueError("dq_a is orthogonal to the null space of J")
    return v / norm


@dataclass(frozen=True)
class NullSpaceSettings:
    alpha: float = 0.0  # amplitude of Eq. 18 [rad/s]; 0 disables
    sampling_period: float = 1e-3  # re-sample n every k ms [s]
    period: float | None = None  # T of Eq. 18 [s]; None = trajectory length
    initial_direction: np.ndarray = field(
        default_factory=lambda: np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0])
    )  # dq_a of the first sample (picks the sign: joint 3 positive)

    def validate(self) -> None:
        if not (math.isfinite(self.alpha) and self.alpha >= 0.0):
            raise ValueError(f"alpha must be a finite number >= 0, got {self.alpha}")
        if not self.sampling_period >= 1e-3 - 1e-12:
            raise ValueError(f"sampling_period must be >= 1 ms (robot rate), got {self.sampling_period}")
        if self.period is not None and not self.period > 0.0:
            raise ValueError(f"period must be > 0, got {self.period}")


class NullSpaceOutput(NamedTuple):
    dq_ns: np.ndarray  # (7,) n alpha sin(2 pi (t - t0) / T) (Eq. 18) [rad/s]
    unit: np.ndarray  # (7,) the held unit vector n (Eq. 17)
    scale: float  # alpha sin(2 pi (t - t0) / T) [rad/s]
    sampled: bool  # n was re-sampled this cycle


class NullSpaceMotion:
    """Eqs. 17-18 with a sampled-and-held unit vector. Real-time safe."""

    def __init__(self, settings: NullSpaceSettings | None = None) -> None:
        self.settings = settings or NullSpaceSettings()
        self.settings.validate()
        self._unit: np.ndarray | None = None
        self._t0 = 0.0
        self._period = 1.0
        self._next_index = 0
        self._ticks_per_sample = max(1, int(round(self.settings.sampling_period / 1e-3)))

    @property
    def active(self) -> bool:
        return self.settings.alpha > 0.0

    def reset(self, t0: float, trajectory_length: float) -> None:
        """Start the sine at ``t0``; ``T`` = the settings' period, else ``trajectory_length``.

        The held vector is kept as the next sample's ``dq_a`` (sign continuity while still moving).
        """
        period = self.settings.period if self.settings.period is not None else trajectory_length
        if not period > 0.0:
            raise ValueError(f"null-space period must be > 0, got {period}")
        self._t0 = float(t0)
        self._period = float(period)
        self._next_index = 0

    def due(self, t: float) -> bool:
        """Whether ``compute(t, ...)`` will re-sample ``n`` (so the caller needs a fresh Jacobian)."""
        tick = int(math.floor((t - self._t0) / 1e-3 + 1e-6))
        return self._unit is None or tick >= self._next_index * self._ticks_per_sample

    def scale(self, t: float) -> float:
        """``alpha sin(2 pi (t - t0) / T)`` [rad/s]."""
        return self.settings.alpha * math.sin(2.0 * math.pi * (t - self._t0) / self._period)

    def compute(self, t: float, J: np.ndarray | None) -> NullSpaceOutput:
        """Eq. 18 at time ``t``; ``J`` (6x7, measured q) is needed when :meth:`due` is true."""
        sampled = False
        if self.due(t):
            if J is None:
                raise ValueError("a Jacobian is needed to re-sample the null-space vector")
            dq_a = self.settings.initial_direction if self._unit is None else self._unit
            try:
                self._unit = unit_nullspace_vector(J, dq_a)
            except ValueError:
                # dq_a happened to be orthogonal to the null space: take the basis vector, keep the sign
                _, _, vt = np.linalg.svd(J)
                n = vt[-1]
                ref = dq_a if self._unit is None else self._unit
                self._unit = n if float(n @ ref) >= 0.0 else -n
            tick = int(math.floor((t - self._t0) / 1e-3 + 1e-6))
            self._next_index = tick // self._ticks_per_sample + 1
            sampled = True
        assert self._unit is not None
        s = self.scale(t)
        return NullSpaceOutput(self._unit * s, self._unit.copy(), s, sampled)

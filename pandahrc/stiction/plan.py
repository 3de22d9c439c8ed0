"""One MPC solution as a continuous-time joint plan (the reference the 1 kHz stream samples).

A plan starts at ``t0`` with state ``x_0`` and holds the jerk nodes ``u_0 .. u_H`` spaced ``h``
apart (``t0 + H h = T_F``). Between nodes the jerk is linearly interpolated (the predictive
first-order hold of Paper I Eq. 5: "a linear interpolation of the calculated input sequence is
used to provide references at the sampling rate of the robot"), so the state at any instant
is exact (:func:`pandahrc.stiction.foh.state_within`). After ``T_F`` the plan holds the goal
at rest. ``velocity_linear`` offers the cruder alternative (node velocities linearly
interpolated) for comparison.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from pandahrc.stiction.foh import foh_model, foh_step, state_within


class PlanSample(NamedTuple):
    """The plan at one instant (per joint, SI)."""

    q: np.ndarray  # (7,) position [rad]
    dq: np.ndarray  # (7,) velocity [rad/s]
    ddq: np.ndarray  # (7,) acceleration [rad/s^2]
    jerk: np.ndarray  # (7,) linearly interpolated jerk [rad/s^3]


@dataclass(frozen=True)
class JointPlan:
    """Piecewise-cubic-in-acceleration joint plan of one MPC solve."""

    t0: float  # plan start t_k [s]
    h: float  # node spacing (Eq. 14) [s]
    x: np.ndarray  # (H+1, 3, 7) node states [q; dq; ddq] at t0 + j h
    u: np.ndarray  # (H+1, 7) jerk nodes [rad/s^3]; u[H] = 0
    goal: np.ndarray  # (7,) goal position q_F [rad]

    @property
    def horizon(self) -> int:
        return self.u.shape[0] - 1

    @property
    def t_final(self) -> float:
        """``T_F = t0 + H h`` [s]."""
        return self.t0 + self.horizon * self.h

    @classmethod
    def from_inputs(cls, t0: float, h: float, x0: np.ndarray, u: np.ndarray, goal: np.ndarray) -> JointPlan:
        """Integrate Eq. 5 node to node from ``x0`` (3, 7) with jerk nodes ``u`` (H+1, 7)."""
        model = foh_model(h)
        H = u.shape[0] - 1
        x = np.empty((H + 1, 3, u.shape[1]))
        x[0] = x0
        for j in range(H):
            x[j + 1] = foh_step(model, x[j], u[j], u[j + 1])
        return cls(float(t0), float(h), x, u, np.asarray(goal, dtype=float).copy())

    def _locate(self, t: float) -> tuple[int, float]:
        tau = t - self.t0
        if tau <= 0.0:
            return 0, 0.0
        j = min(int(tau // self.h), self.horizon - 1)
        return j, min(tau - j * self.h, self.h)

    def sample(self, t: float) -> PlanSample:
        """Exact state at ``t`` (clamped to ``t0`` before the start; the goal at rest after ``T_F``)."""
        if t >= self.t_final:
            x = self.x[-1]
            return PlanSample(x[0].copy(), x[1].copy(), x[2].copy(), np.zeros(self.u.shape[1]))
        j, tau = self._locate(t)
        x = state_within(self.x[j], self.u[j], self.u[j + 1], self.h, tau)
        jerk = self.u[j] + (self.u[j + 1] - self.u[j]) * (tau / self.h)
        return PlanSample(x[0], x[1], x[2], jerk)

    def velocity_linear(self, t: float) -> np.ndarray:
        """Node velocities linearly interpolated at ``t`` [rad/s] (not Eq. 5; for comparison)."""
        if t >= self.t_final:
            return self.x[-1, 1].copy()
        j, tau = self._locate(t)
        w = tau / self.h
        return (1.0 - w) * self.x[j, 1] + w * self.x[j + 1, 1]

    def node_times(self) -> np.ndarray:
        return self.t0 + self.h * np.arange(self.horizon + 1)

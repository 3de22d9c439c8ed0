"""HRI mode of the dual-mode controller: ``tau = tau_ext`` (Paper I Eq. 21), entered bumplessly.

The robot adds gravity and its own friction compensation, so the command is the estimated
external torque alone (torque ON the robot). At the switch from the velocity interface the
torque the velocity controller was applying (``tau_applied``, libfranka ``tau_J_d``) is faded
into ``tau_ext`` over ``blend_time``:

    w   = min(1, (t - t_switch) / blend_time)
    tau = w tau_ext + (1 - w) tau_applied(t_switch)
    tau <- tau_prev + clip(tau - tau_prev, +-delta_tau_max)        (per 1 ms cycle)

so the torque never jumps by more than the robot's rate limit (1000 Nm/s).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class LeadThroughOutputs(NamedTuple):
    tau: np.ndarray  # (7,) blended, rate-limited command w/o gravity [Nm]
    blend: float  # w in [0, 1]


class LeadThrough:
    """Eq. 21 with a bumpless start. Real-time safe."""

    def __init__(self, blend_time: float = 0.05, delta_tau_max: float = 1.0) -> None:
        if not blend_time >= 0.0:
            raise ValueError(f"blend_time must be >= 0, got {blend_time}")
        if not delta_tau_max > 0.0:
            raise ValueError(f"delta_tau_max must be > 0, got {delta_tau_max}")
        self.blend_time = float(blend_time)
        self.delta_tau_max = float(delta_tau_max)
        self._t0 = 0.0
        self._tau_start = np.zeros(7)
        self._tau_prev = np.zeros(7)

    def reset(self, t: float, tau_applied: np.ndarray) -> None:
        """Enter HRI mode at ``t``; ``tau_applied`` = torque being applied now (w/o gravity) [Nm]."""
        self._t0 = float(t)
        self._tau_start = np.asarray(tau_applied, dtype=float).copy()
        self._tau_prev = self._tau_start.copy()

    def compute(self, t: float, tau_ext: np.ndarray) -> LeadThroughOutputs:
        w = 1.0 if self.blend_time == 0.0 else min(1.0, max(0.0, (t - self._t0) / self.blend_time))
        tau = w * np.asarray(tau_ext, dtype=float) + (1.0 - w) * self._tau_start
        step = self.delta_tau_max
        tau = self._tau_prev + np.clip(tau - self._tau_prev, -step, step)
        self._tau_prev = tau
        return LeadThroughOutputs(tau, w)

"""A simulated operator's hand for offline lead-through runs (Exp. 4 and the guidance-effort study).

The hand grips the EE and follows a smooth seeded target (sum of sinusoids per axis), acting
on the robot like a spring-damper, with a rotational spring holding the grip orientation:

    F   = K (p_target(t) - p) - D v                     [N], base frame, at the EE point
    tau = K_r e_R - D_r w,   e_R = axis-angle of R_0 R^T [Nm]
    |F| <= F_max, faded in over ``ramp`` seconds.

:meth:`HandGuidance.wrench_about` moves the torque to a body origin (what
``SimulatedPanda.apply_wrench`` takes). Used when :mod:`pandahrc.operator` is not available.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pandahrc.geometry.vectors import cross3


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """Axis-angle vector of a rotation matrix [rad]."""
    c = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    angle = float(np.arccos(c))
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = np.sin(angle)
    if s < 1e-9:
        return 0.5 * w
    return angle / (2.0 * s) * w


@dataclass(frozen=True)
class HandGuidanceSettings:
    stiffness: float = 150.0  # K [N/m]
    damping: float = 25.0  # D [Ns/m]
    rotational_stiffness: float = 4.0  # K_r [Nm/rad]
    rotational_damping: float = 0.4  # D_r [Nms/rad]
    amplitude: tuple[float, float, float] = (0.08, 0.12, 0.06)  # per-axis target amplitude [m]
    frequency_range: tuple[float, float] = (0.1, 0.45)  # sinusoid frequencies [Hz]
    components: int = 3  # sinusoids per axis
    max_force: float = 25.0  # [N]
    ramp: float = 0.5  # fade-in [s]


class HandGuidance:
    """Seeded hand-guidance force. ``wrench(t, p, R, v, w)`` -> force, torque at the EE point."""

    def __init__(
        self,
        p0: np.ndarray,
        R0: np.ndarray,
        seed: int,
        settings: HandGuidanceSettings | None = None,
        t0: float = 0.0,
    ) -> None:
        self.settings = s = settings or HandGuidanceSettings()
        rng = np.random.default_rng(seed)
        self.p0 = np.asarray(p0, dtype=float).copy()
        self.R0 = np.asarray(R0, dtype=float).copy()
        self.t0 = float(t0)
        self.freq = rng.uniform(*s.frequency_range, size=(3, s.components))
        self.phase = rng.uniform(0.0, 2.0 * np.pi, size=(3, s.components))
        weights = rng.uniform(0.3, 1.0, size=(3, s.components))
        self.amp = weights / weights.sum(axis=1, keepdims=True) * np.asarray(s.amplitude)[:, None]

    def target(self, t: float) -> np.ndarray:
        """``p_target(t)``: starts at ``p0`` (each sinusoid offset by its value at t0)."""
        tau = t - self.t0
        arg = 2.0 * np.pi * self.freq * tau + self.phase
        return self.p0 + np.sum(self.amp * (np.sin(arg) - np.sin(self.phase)), axis=1)

    def wrench(
        self, t: float, p: np.ndarray, R: np.ndarray, v: np.ndarray, w: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        s = self.settings
        fade = min(1.0, max(0.0, (t - self.t0) / s.ramp)) if s.ramp > 0 else 1.0
        force = s.stiffness * (self.target(t) - p) - s.damping * v
        n = float(np.linalg.norm(force))
        if n > s.max_force:
            force *= s.max_force / n
        torque = s.rotational_stiffness * rotation_vector(self.R0 @ R.T) - s.rotational_damping * w
        return fade * force, fade * torque

    @staticmethod
    def wrench_about(
        force: np.ndarray, torque_at_point: np.ndarray, point: np.ndarray, origin: np.ndarray
    ) -> np.ndarray:
        """Torque about ``origin`` of a wrench given at ``point``: ``tau + (point - origin) x F``."""
        return torque_at_point + cross3(point - origin, force)


@dataclass(frozen=True)
class CorrectionPushSettings:
    direction: tuple[float, float, float] = (0.0, 1.0, 0.0)  # correction direction d (base frame)
    distance: float = 0.03  # where the hand wants the EE: p_onset + distance d [m]
    stiffness: float = 150.0  # hand spring [N/m]
    damping: float = 25.0  # [Ns/m]
    force_rate: float = 20.0  # how fast the hand's force can build up [N/s]
    hold: float = 0.6  # push duration before letting go [s]
    release: float = 0.1  # force fade-out [s]


class CorrectionPush:
    """An operator correcting the path: ``F = clip_{|F| <= r (t - t_on)}(K (p_on + s d - p) - D v)``.

    The force builds up at most at ``force_rate`` (a hand cannot step its force), so the force
    at which the EE starts to give way along ``d`` measures the effort needed to start the
    motion. After ``hold`` s the hand lets go (linear fade over ``release`` s).
    """

    def __init__(self, t_on: float, p_on: np.ndarray, settings: CorrectionPushSettings | None = None) -> None:
        self.settings = s = settings or CorrectionPushSettings()
        d = np.asarray(s.direction, dtype=float)
        self.direction = d / np.linalg.norm(d)
        self.t_on = float(t_on)
        self.p_on = np.asarray(p_on, dtype=float).copy()
        self.target = self.p_on + s.distance * self.direction

    @property
    def t_off(self) -> float:
        """End of the fade-out [s]."""
        return self.t_on + self.settings.hold + self.settings.release

    def active(self, t: float) -> bool:
        return self.t_on <= t < self.t_off

    def force(self, t: float, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        s = self.settings
        if not self.active(t):
            return np.zeros(3)
        f = s.stiffness * (self.target - p) - s.damping * v
        cap = s.force_rate * (t - self.t_on)
        n = float(np.linalg.norm(f))
        if n > cap:
            f = f * (cap / n) if n > 0 else f
        t_rel = t - self.t_on - s.hold
        if t_rel > 0.0:
            f = f * max(0.0, 1.0 - t_rel / s.release)
        return f

    def displacement(self, p: np.ndarray) -> float:
        """EE displacement along ``d`` since the onset [m]."""
        return float((np.asarray(p) - self.p_on) @ self.direction)

"""Joint friction of the simulated Panda: Coulomb + viscous + a non-repeatable stiction band.

Plant truth (torque friction exerts on joint i, opposing motion):

    tau_f,i(dq) = -F_c,i tanh(dq_i / v_t) - b_i dq_i - s_i(k)        (smooth part applied explicitly)
    s_i(k): a dry-friction constraint (MuJoCo ``frictionloss``) of magnitude
            S_i exp(-(dq_i / v_s)^2), with the breakaway excess S_i ~ |N(0, sigma_s,i^2)|
            re-drawn (seeded) every time joint i enters the band |dq_i| < v_s.

Stiction therefore needs ``|tau| > S_i`` to break away and ``S_i`` is not repeatable, as the
thesis describes (Ch. 3.1, Fig. 3.1; Paper I Fig. 2, Eq. 20).

The robot compensates the repeatable part internally (libfranka ``tau_c = tau_d + tau_f + tau_g``)
with :class:`FrictionCompensation`, a model whose coefficients are ``model_scale`` times the
truth, so what a controller feels is the model error plus the stiction.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class FrictionParameters:
    """Per-joint friction coefficients (SI)."""

    coulomb: np.ndarray = field(default_factory=lambda: np.array([0.5, 0.5, 0.4, 0.4, 0.2, 0.2, 0.15]))  # Nm
    viscous: np.ndarray = field(default_factory=lambda: np.array([0.15, 0.15, 0.1, 0.1, 0.04, 0.04, 0.03]))
    stiction_sigma: np.ndarray = field(
        default_factory=lambda: np.array([0.12, 0.12, 0.22, 0.12, 0.05, 0.05, 0.04])
    )  # Nm, scale of the half-normal breakaway excess; joint 3 tuned to Paper I Exp. 4 (0.13 Nm spread)
    stiction_velocity: float = 0.01  # v_s [rad/s]
    tanh_velocity: float = 0.01  # v_t [rad/s]

    def scaled(self, scale: float) -> FrictionParameters:
        """The same law with Coulomb and viscous coefficients times ``scale`` (no stiction)."""
        return FrictionParameters(
            coulomb=self.coulomb * scale,
            viscous=self.viscous * scale,
            stiction_sigma=np.zeros(7),
            stiction_velocity=self.stiction_velocity,
            tanh_velocity=self.tanh_velocity,
        )


class JointFriction:
    """The plant's true friction, with seeded stiction draws."""

    def __init__(self, params: FrictionParameters, rng: np.random.Generator) -> None:
        self.params = params
        self._rng = rng
        self._in_band = np.zeros(7, dtype=bool)
        self._excess = np.zeros(7)

    def smooth_torque(self, dq: np.ndarray) -> np.ndarray:
        """Explicit part ``-F_c tanh(dq/v_t) - b dq`` [Nm] (torque on the joint)."""
        p = self.params
        return -p.coulomb * np.tanh(dq / p.tanh_velocity) - p.viscous * dq

    def stiction_magnitude(self, dq: np.ndarray) -> np.ndarray:
        """Dry-friction constraint magnitude ``S exp(-(dq/v_s)^2)`` [Nm], re-drawing S on band entry."""
        p = self.params
        in_band = np.abs(dq) < p.stiction_velocity
        entering = in_band & ~self._in_band
        if entering.any():
            draws = np.abs(self._rng.normal(0.0, 1.0, size=7)) * p.stiction_sigma
            self._excess = np.where(entering, draws, self._excess)
        self._in_band = in_band
        return self._excess * np.exp(-((dq / p.stiction_velocity) ** 2))


class FrictionCompensation:
    """Internal friction model ``tau_f = F_c' tanh(dq/v_t) + b' dq`` (added to the motor torque)."""

    def __init__(self, params: FrictionParameters) -> None:
        self.params = params

    def torque(self, dq: np.ndarray) -> np.ndarray:
        p = self.params
        return p.coulomb * np.tanh(dq / p.tanh_velocity) + p.viscous * dq

"""Joint friction estimated from the estimated external torque (Paper I Eq. 24, Exp. 4).

Paper I writes the rigid-body dynamics from the motor's side (Eq. 20),
``M ddq + C dq + g + tau_fric = tau_mot``, commands ``tau_mot = tau_ext`` (Eq. 21) and
estimates ``tau_fric_hat = tau_ext_hat - (M ddq + C dq + g)`` (Eq. 24).

Reading on this plant (link-side torque sensors, like the Panda): the robot adds gravity and
its own friction compensation, so the total motor torque is ``tau_d + g + tau_f,comp`` with
``tau_d`` the command (``tau_J_d``). The friction acts between motor and sensor, so the link
sees ``tau_J = tau_d + g + tau_f,comp + tau_f`` and the momentum observer on ``tau_J`` estimates
the *human's* torque only: ``tau_ext_hat ~ tau_h`` (friction is not in it). The link balance is

    M ddq + C dq + g = (tau_d + g) + tau_h - tau_fric,     tau_fric = -(tau_f + tau_f,comp)

i.e. Eq. 20 with ``tau_mot = tau_d + g`` plus the human's push, which under Eq. 21 is (a
filtered copy of) the commanded torque itself. Hence, with the paper's g term cancelled by
the robot's own gravity compensation,

    tau_fric_hat = tau_d + tau_ext_hat - (M ddq + C dq)                         (Eq. 24 here)

the residual friction (after the robot's internal compensation, i.e. what the operator has
to overcome) in the sign of Eq. 20 (positive when it opposes positive velocity).
``ddq`` is the backward difference of the measured velocity. ``tau_ext_hat`` has been through
the observer (first order, gain ``K_O``) and libfranka's low-pass filter; the other terms are
passed through the same two filters, so that ``tau_fric_hat = F[tau_fric]`` (F = observer +
filter) instead of mixing filtered and unfiltered signals.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from pandahrc.model.dynamics import RobotModel


@dataclass(frozen=True)
class FrictionEstimateSettings:
    observer_gain: float = 150.0  # K_O of the robot's observer [1/s]
    cutoff_hz: float = 100.0  # the robot's tau_ext_hat_filtered low-pass [Hz]
    dt: float = 1e-3  # [s]


class FrictionEstimate(NamedTuple):
    tau_fric: np.ndarray  # (7,) F[tau_d - (M ddq + C dq)] + tau_ext_hat  [Nm], Eq. 20 sign
    rigid_body: np.ndarray  # (7,) M ddq + C dq (unfiltered) [Nm]


class FrictionEstimator:
    """Eq. 24 with matched filtering. Feed the states in time order (one per cycle)."""

    def __init__(
        self, model: RobotModel | None = None, settings: FrictionEstimateSettings | None = None
    ) -> None:
        self.model = model or RobotModel()
        self.settings = s = settings or FrictionEstimateSettings()
        self.a1 = min(1.0, s.observer_gain * s.dt)
        self.a2 = 1.0 if s.cutoff_hz >= 1000.0 else s.dt / (s.dt + 1.0 / (2.0 * np.pi * s.cutoff_hz))
        self._dq_prev: np.ndarray | None = None
        self._y1 = np.zeros(7)
        self._y2 = np.zeros(7)

    def reset(self) -> None:
        self._dq_prev = None
        self._y1 = np.zeros(7)
        self._y2 = np.zeros(7)

    def update(
        self, q: np.ndarray, dq: np.ndarray, tau_ext_hat: np.ndarray, tau_commanded: np.ndarray
    ) -> FrictionEstimate:
        """One state: measured ``q, dq``, observer ``tau_ext_hat`` and the applied ``tau_J_d``."""
        dq = np.asarray(dq, dtype=float)
        ddq = np.zeros(7) if self._dq_prev is None else (dq - self._dq_prev) / self.settings.dt
        self._dq_prev = dq.copy()
        dyn = self.model.compute(q, dq)
        rigid = dyn.M @ ddq + dyn.coriolis
        x = np.asarray(tau_commanded, dtype=float) - rigid
        self._y1 += self.a1 * (x - self._y1)
        self._y2 += self.a2 * (self._y1 - self._y2)
        return FrictionEstimate(self._y2 + np.asarray(tau_ext_hat, dtype=float), rigid)


class VelocityBinnedSpread(NamedTuple):
    edges: np.ndarray  # (nb+1,) bin edges of joint velocity [rad/s]
    std: np.ndarray  # (nb,) std of the friction estimate per bin [Nm] (nan if too few samples)
    count: np.ndarray  # type: ignore[assignment]  # (nb,) samples per bin (shadows tuple.count)
    near_zero: float  # std in the bin containing 0 [Nm]
    elsewhere: float  # mean of the other bins' std [Nm]
    ratio: float  # near_zero / elsewhere


def spread_by_velocity(
    dq: np.ndarray, tau_fric: np.ndarray, bin_width: float, v_max: float, min_count: int = 200
) -> VelocityBinnedSpread:
    """Exp. 4 / Fig. 8: std of the friction estimate per joint-velocity bin (one joint).

    Bins of ``bin_width`` centred on 0 (the "vicinity of zero velocity" is the central bin)
    over ``[-v_max, v_max]``; bins with fewer than ``min_count`` samples are ignored.
    """
    half = bin_width / 2.0
    n_side = int(np.ceil((v_max - half) / bin_width))
    edges = half + bin_width * np.arange(-n_side - 1, n_side + 1)
    idx = np.digitize(dq, edges) - 1
    nb = edges.size - 1
    std = np.full(nb, np.nan)
    count = np.zeros(nb, dtype=int)
    for b in range(nb):
        sel = idx == b
        count[b] = int(sel.sum())
        if count[b] >= min_count:
            std[b] = float(np.std(tau_fric[sel]))
    centre = n_side
    near = float(std[centre])
    others = np.delete(std, centre)
    others = others[np.isfinite(others)]
    elsewhere = float(np.mean(others)) if others.size else float("nan")
    ratio = near / elsewhere if others.size else float("nan")
    return VelocityBinnedSpread(edges, std, count, near, elsewhere, ratio)

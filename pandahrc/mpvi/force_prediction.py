"""Human-force prediction over the horizon (Paper VI Eqs. 45-47, 76-77).

    F_hat(t | t_k) = F_k + r_k (t - t_k)                                       (Eqs. 45, 76)

- ``zero``: ``F_hat = 0`` (the robot ignores the guidance it feels);
- ``constant``: ``r_k = 0``, ``F_hat = F_k``;
- ``linear``: ``r_k`` = least-squares slope (Eq. 77) over the ``N_r`` samples before the current
  one (``t_{k-i}``, i = 1..N_r, as Eq. 77).

Reading of Eq. 77 (documented choice): the paper fits the slope of the recorded signal over the
last ``N_r = 10`` samples "as a moving average to avoid the detrimental effects of measurement
noise"; here each of the ``N_r`` samples is the mean of the external-force estimate over one
``sample_period`` (default 10 ms, so the fit spans 0.1 s = one horizon step). With
``sample_period`` = the control period (1 ms) this is the literal 10-sample fit, whose slope noise
(x ~110/s on the estimate's noise) dominates a 1 s extrapolation.
"""

from __future__ import annotations

import numpy as np

from pandahrc.mpvi.parameters import PREDICTORS


class ForcePredictor:
    """Keeps the recent force history and extrapolates it with one of the three models."""

    def __init__(
        self, model: str = "linear", samples: int = 10, sample_period: float = 0.01, dim: int = 3
    ) -> None:
        if model not in PREDICTORS:
            raise ValueError(f"force predictor must be one of {list(PREDICTORS)}, got {model!r}")
        if samples < 2:
            raise ValueError(f"the least-squares slope needs >= 2 samples, got {samples}")
        if sample_period <= 0:
            raise ValueError(f"sample_period must be > 0 s, got {sample_period}")
        self.model = model
        self.samples = int(samples)
        self.sample_period = float(sample_period)
        self.dim = dim
        idx = np.arange(self.samples, dtype=float)
        centered = idx - idx.mean()
        # slope = sum w_i f_i for uniformly spaced samples (Eq. 77)
        self._weights = centered / (float(centered @ centered) * self.sample_period)
        self.reset()

    def reset(self) -> None:
        self._history = np.zeros((self.samples, self.dim))
        self._count = 0  # block means stored (saturates at ``samples``)
        self._acc = np.zeros(self.dim)
        self._acc_n = 0
        self._block_start: float | None = None
        self.current = np.zeros(self.dim)
        self.slope = np.zeros(self.dim)

    def update(self, t: float, force: np.ndarray) -> None:
        """Add the estimate at time ``t`` [s] (force on the robot [N])."""
        self.current = np.asarray(force, dtype=float)
        if self._block_start is not None and t >= self._block_start + self.sample_period - 1e-9:
            # close the block [start, start + period): its mean is one of the N_r samples
            self._history[:-1] = self._history[1:]
            self._history[-1] = self._acc / self._acc_n
            self._count = min(self._count + 1, self.samples)
            self._acc[:] = 0.0
            self._acc_n = 0
            self._block_start = None
            if self._count == self.samples:
                self.slope = self._weights @ self._history
        if self._block_start is None:
            self._block_start = t
        self._acc += self.current
        self._acc_n += 1

    def slope_now(self) -> np.ndarray:
        """``r_k`` of the selected model [N/s] (zero until ``N_r`` samples exist)."""
        return self.slope if self.model == "linear" else np.zeros(self.dim)

    def predict(self, lead_times: np.ndarray, model: str | None = None) -> np.ndarray:
        """``F_hat(t_k + tau | t_k)`` for each lead time ``tau`` [s] -> (len, dim) [N] (Eq. 76)."""
        model = self.model if model is None else model
        tau = np.asarray(lead_times, dtype=float)[:, None]
        if model == "zero":
            return np.zeros((tau.shape[0], self.dim))
        if model == "constant":
            return np.broadcast_to(self.current, (tau.shape[0], self.dim)).copy()
        if model == "linear":
            return self.current + tau * self.slope
        raise ValueError(f"unknown force model {model!r}")

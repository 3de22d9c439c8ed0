"""Human-force prediction over the horizon (Paper VI Eqs. 45-47, 76-77).

    F_hat(t | t_k) = F_k + r_k (t - t_k)                                       (Eqs. 45, 76)

- ``zero``: ``F_hat = 0`` (the robot ignores the guidance it feels);
- ``constant``: ``r_k = 0``, ``F_hat = F_k``;
- ``linear``: ``r_k`` = least-squares slope (Eq. 77) over the ``N_r`` samples before the current
  one (``t_{k-i}``, i = 1..N_r, as Eq. 77) of the force itself;
- ``jerk``: Eq. 77 as printed, ``r_k = Lambda x`` (least-squares slope of the Cartesian
  *acceleration* ``p_ddot`` over the same ``N_r`` samples), i.e. the jerk times an effective mass
  ``Lambda`` (the text: "the slope r_k ... was chosen proportional to the Cartesian acceleration
  ... using a least-squares method that considered the previous N_r = 10 values of the Cartesian
  acceleration"; the factor is not given; ``Lambda`` = the translational Cartesian inertia
  ``(J_t M^-1 J_t^T)^-1`` passed per update, or a fixed ``effective_mass``). It needs the
  acceleration in :meth:`ForcePredictor.update`, which :class:`pandahrc.mpvi.MpviController` does
  not pass, so it is not one of the node's ``predictor`` values (``PREDICTORS``): it is evaluated
  offline on a run's recorded motion (:mod:`pandahrc.experiments.mpvi.force_metrics`).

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

MODELS = (*PREDICTORS, "jerk")  # every model of this class; the controller offers PREDICTORS


class ForcePredictor:
    """Keeps the recent force history and extrapolates it with one of the three models."""

    def __init__(
        self,
        model: str = "linear",
        samples: int = 10,
        sample_period: float = 0.01,
        dim: int = 3,
        effective_mass: float | np.ndarray | None = None,
    ) -> None:
        if model not in MODELS:
            raise ValueError(f"force predictor must be one of {list(MODELS)}, got {model!r}")
        if samples < 2:
            raise ValueError(f"the least-squares slope needs >= 2 samples, got {samples}")
        if sample_period <= 0:
            raise ValueError(f"sample_period must be > 0 s, got {sample_period}")
        self.model = model
        self.samples = int(samples)
        self.sample_period = float(sample_period)
        self.dim = dim
        self.effective_mass = None if effective_mass is None else np.asarray(effective_mass, dtype=float)
        idx = np.arange(self.samples, dtype=float)
        centered = idx - idx.mean()
        # slope = sum w_i f_i for uniformly spaced samples (Eq. 77)
        self._weights = centered / (float(centered @ centered) * self.sample_period)
        self.reset()

    def reset(self) -> None:
        self._history = np.zeros((self.samples, self.dim))
        self._acc_history = np.zeros((self.samples, self.dim))  # jerk model: block means of p_ddot
        self._acc_sum = np.zeros(self.dim)
        self._mass: np.ndarray | None = None
        self._count = 0  # block means stored (saturates at ``samples``)
        self._acc = np.zeros(self.dim)
        self._acc_n = 0
        self._block_start: float | None = None
        self.current = np.zeros(self.dim)
        self.slope = np.zeros(self.dim)

    def update(
        self,
        t: float,
        force: np.ndarray,
        acceleration: np.ndarray | None = None,
        mass: np.ndarray | None = None,
    ) -> None:
        """Add the estimate at time ``t`` [s] (force on the robot [N]).

        The ``jerk`` model also needs the Cartesian ``acceleration`` [m/s^2] at ``t`` and the
        effective ``mass`` [kg] (scalar or (dim, dim); default: the constructor's ``effective_mass``).
        """
        jerk = self.model == "jerk"
        if jerk:
            if acceleration is None:
                raise ValueError("the jerk model (Eq. 77 on p_ddot) needs the Cartesian acceleration")
            if mass is not None:
                self._mass = np.asarray(mass, dtype=float)
            elif self.effective_mass is not None:
                self._mass = self.effective_mass
            else:
                raise ValueError("the jerk model needs an effective mass (constructor or update)")
        self.current = np.asarray(force, dtype=float)
        if self._block_start is not None and t >= self._block_start + self.sample_period - 1e-9:
            # close the block [start, start + period): its mean is one of the N_r samples
            self._history[:-1] = self._history[1:]
            self._history[-1] = self._acc / self._acc_n
            if jerk:
                self._acc_history[:-1] = self._acc_history[1:]
                self._acc_history[-1] = self._acc_sum / self._acc_n
                self._acc_sum[:] = 0.0
            self._count = min(self._count + 1, self.samples)
            self._acc[:] = 0.0
            self._acc_n = 0
            self._block_start = None
            if self._count == self.samples:
                if jerk:
                    assert self._mass is not None
                    jerk_fit = self._weights @ self._acc_history  # Eq. 77 on p_ddot [m/s^3]
                    self.slope = self._mass @ jerk_fit if self._mass.ndim == 2 else self._mass * jerk_fit
                else:
                    self.slope = self._weights @ self._history
        if self._block_start is None:
            self._block_start = t
        self._acc += self.current
        if jerk:
            self._acc_sum += np.asarray(acceleration, dtype=float)
        self._acc_n += 1

    def slope_now(self) -> np.ndarray:
        """``r_k`` of the selected model [N/s] (zero until ``N_r`` samples exist)."""
        return self.slope if self.model in ("linear", "jerk") else np.zeros(self.dim)

    def predict(self, lead_times: np.ndarray, model: str | None = None) -> np.ndarray:
        """``F_hat(t_k + tau | t_k)`` for each lead time ``tau`` [s] -> (len, dim) [N] (Eq. 76)."""
        model = self.model if model is None else model
        tau = np.asarray(lead_times, dtype=float)[:, None]
        if model == "zero":
            return np.zeros((tau.shape[0], self.dim))
        if model == "constant":
            return np.broadcast_to(self.current, (tau.shape[0], self.dim)).copy()
        if model in ("linear", "jerk"):
            return self.current + tau * self.slope
        raise ValueError(f"unknown force model {model!r}")

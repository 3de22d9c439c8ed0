"""Condensed prediction over the horizon (Paper VI Eqs. 49-50), per decoupled modal axis.

``X = M_p U + N_p x_k`` with the lower block-Toeplitz ``M_p`` (blocks ``Phi^{j-l} Gamma``) and
``N_p = [Phi; ...; Phi^h]``. Per modal axis the blocks are 2x1 Markov parameters

    g_n = Phi^n Gamma = (e^{A (n+1) T} - e^{A n T}) A^-1 B = (1/k) [alpha_{n+1} - alpha_n,
                                                                   -a (beta_{n+1} - beta_n)]

(see :func:`pandahrc.mpvi.impedance_model.transition_coefficients`), so the whole prediction
comes from ``alpha, beta`` at the ``h + 1`` instants ``j T`` (no matrix powers), and the
Toeplitz matrices are one gather from ``g`` with a precomputed index.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from pandahrc.mpvi.impedance_model import ModalModel, axis_rates, transition_coefficients


class Prediction(NamedTuple):
    """The condensed matrices of one axis set (m modal axes, horizon h)."""

    position: np.ndarray  # (m, h, h) P_i[j, l] = position row of g_{j-l} (lower Toeplitz) [m/N]
    velocity: np.ndarray  # (m, h, h) V_i[j, l] = velocity row of g_{j-l} [m/(s N)]
    alpha: np.ndarray  # (m, h + 1) alpha_i(j T), j = 0..h
    beta: np.ndarray  # (m, h + 1) beta_i(j T) [s]
    a: np.ndarray  # (m,) k lambda_i [1/s^2]
    b: np.ndarray  # (m,) d lambda_i [1/s]


class CondensedPrediction:
    """Builds Eq. 50 for a fixed horizon and step; :meth:`build` once per model update."""

    def __init__(self, horizon: int, step: float) -> None:
        self.horizon = int(horizon)
        self.step = float(step)
        h = self.horizon
        self.times = self.step * np.arange(h + 1)
        j, l = np.meshgrid(np.arange(h), np.arange(h), indexing="ij")
        # index into g padded with a zero block at position h (upper triangle)
        self._toeplitz = np.where(j >= l, j - l, h)

    def build(self, model: ModalModel) -> Prediction:
        """Markov parameters and Toeplitz matrices of Eq. 50 for ``model``."""
        a, b = axis_rates(model)
        alpha, beta = transition_coefficients(a, b, self.times)
        m, h = a.size, self.horizon
        g = np.zeros((m, h + 1, 2))
        g[:, :h, 0] = (alpha[:, 1:] - alpha[:, :-1]) / model.stiffness
        g[:, :h, 1] = -a[:, None] * (beta[:, 1:] - beta[:, :-1]) / model.stiffness
        gathered = g[:, self._toeplitz, :]  # (m, h, h, 2)
        return Prediction(gathered[..., 0], gathered[..., 1], alpha, beta, a, b)

    @staticmethod
    def free_response(
        pred: Prediction, x0_position: np.ndarray, x0_velocity: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``N_p x_k`` per axis: positions and velocities (m, h) at steps 1..h."""
        al, be = pred.alpha[:, 1:], pred.beta[:, 1:]
        p0, v0 = x0_position[:, None], x0_velocity[:, None]
        acc0 = -pred.a[:, None] * p0 - pred.b[:, None] * v0
        return al * p0 + be * v0, al * v0 + be * acc0

    @staticmethod
    def forced_response(pred: Prediction, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``M_p U`` per axis for modal inputs ``U`` (m, h): positions and velocities (m, h)."""
        return np.einsum("ijl,il->ij", pred.position, U), np.einsum("ijl,il->ij", pred.velocity, U)

    def predict(
        self, pred: Prediction, x0_position: np.ndarray, x0_velocity: np.ndarray, U: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Eq. 49: modal positions and velocities (m, h) at steps 1..h for inputs ``U`` (m, h)."""
        fp, fv = self.free_response(pred, x0_position, x0_velocity)
        up, uv = self.forced_response(pred, U)
        return fp + up, fv + uv

    @staticmethod
    def dense_matrices(pred: Prediction, axis: int) -> tuple[np.ndarray, np.ndarray]:
        """``M_p`` (2h x h) and ``N_p`` (2h x 2) of Eq. 50 for one axis, rows [pos_1, vel_1, pos_2, ...]."""
        h = pred.position.shape[1]
        Mp = np.empty((2 * h, h))
        Mp[0::2] = pred.position[axis]
        Mp[1::2] = pred.velocity[axis]
        al, be = pred.alpha[axis, 1:], pred.beta[axis, 1:]
        a, b = pred.a[axis], pred.b[axis]
        Np = np.empty((2 * h, 2))
        Np[0::2, 0], Np[0::2, 1] = al, be
        Np[1::2, 0], Np[1::2, 1] = -a * be, al - b * be
        return Mp, Np

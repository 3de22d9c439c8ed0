"""Predictive first-order-hold (FOH) sampling of one joint's triple integrator (Paper I Eqs. 2-9).

Continuous model of joint i (Eqs. 2-4): state ``x = [q, dq, ddq]``, input the jerk ``u``,

    dx/dt = A_c x + B_c u,   A_c = [[0,1,0],[0,0,1],[0,0,0]],   B_c = [0,0,1]^T.

With the jerk linearly interpolated between samples ``u_k`` and ``u_{k+1}`` spaced ``h`` apart
(predictive FOH, Astrom & Wittenmark), the exact sampled model is Eq. 5:

    x_{k+1} = Phi x_k + (1/h) Gamma1 u_{k+1} + (Gamma - (1/h) Gamma1) u_k

    Phi    = [[1, h, h^2/2], [0, 1, h], [0, 0, 1]]
    Gamma  = [h^3/6, h^2/2, h]^T
    Gamma1 = [h^4/24, h^3/6, h^2/2]^T

and with ``zeta_k = x_k - D u_k`` the standard form (Eqs. 7-9):

    zeta_{k+1} = A zeta_k + B u_k,   x_k = C zeta_k + D u_k,
    A = Phi,   B = Gamma + (1/h)(Phi - I) Gamma1,   C = I,   D = Gamma1 / h.

The 7 joints are decoupled (``A_c = blkdiag(...)``), so everything here is per joint (3x3) and
the 21-state matrices of the paper are ``blkdiag`` of seven copies.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class FohModel(NamedTuple):
    """Sampled triple integrator for one joint at sampling period ``h`` (all SI, per joint)."""

    h: float  # sampling period [s]
    Phi: np.ndarray  # (3, 3) e^{A_c h}
    Gamma: np.ndarray  # (3,) int_0^h e^{A_c s} B_c ds = [h^3/6, h^2/2, h]
    Gamma1: np.ndarray  # (3,) int_0^h e^{A_c (h-s)} B_c s ds = [h^4/24, h^3/6, h^2/2]
    A: np.ndarray  # (3, 3) = Phi (Eq. 7)
    B: np.ndarray  # (3,) = Gamma + (Phi - I) Gamma1 / h (Eq. 7)
    D: np.ndarray  # (3,) = Gamma1 / h (Eqs. 8-9)


def transition(tau: float) -> np.ndarray:
    """``Phi(tau) = e^{A_c tau}`` of the triple integrator."""
    return np.array([[1.0, tau, 0.5 * tau * tau], [0.0, 1.0, tau], [0.0, 0.0, 1.0]])


def input_gain(tau: float) -> np.ndarray:
    """``Gamma(tau) = [tau^3/6, tau^2/2, tau]``: response to a unit constant jerk over ``tau``."""
    return np.array([tau**3 / 6.0, 0.5 * tau * tau, tau])


def ramp_gain(tau: float) -> np.ndarray:
    """``Gamma1(tau) = [tau^4/24, tau^3/6, tau^2/2]``: response to a unit-slope jerk ramp over ``tau``."""
    return np.array([tau**4 / 24.0, tau**3 / 6.0, 0.5 * tau * tau])


def foh_model(h: float) -> FohModel:
    """The matrices of Eqs. 5-9 for sampling period ``h`` > 0."""
    if not (h > 0.0 and np.isfinite(h)):
        raise ValueError(f"FOH sampling period must be a positive finite number, got {h}")
    Phi = transition(h)
    Gamma = input_gain(h)
    Gamma1 = ramp_gain(h)
    B = Gamma + (Phi - np.eye(3)) @ Gamma1 / h
    return FohModel(h, Phi, Gamma, Gamma1, Phi, B, Gamma1 / h)


def foh_step(
    model: FohModel, x: np.ndarray, u_k: np.ndarray | float, u_next: np.ndarray | float
) -> np.ndarray:
    """Eq. 5: ``x_{k+1}`` from ``x_k`` (shape (3,) or (3, n) for n joints) and the two jerk samples."""
    uk = np.asarray(u_k, dtype=float)
    un = np.asarray(u_next, dtype=float)
    return (
        model.Phi @ x
        + np.multiply.outer(model.Gamma1 / model.h, un)
        + np.multiply.outer(model.Gamma - model.Gamma1 / model.h, uk)
    )


def state_within(x_k: np.ndarray, u_k: np.ndarray, u_next: np.ndarray, h: float, tau: float) -> np.ndarray:
    """Exact state at ``t_k + tau`` (0 <= tau <= h) under the linearly interpolated jerk.

    ``x(t_k + tau) = Phi(tau) x_k + Gamma(tau) u_k + Gamma1(tau) (u_{k+1} - u_k) / h`` — the
    continuous-time counterpart of Eq. 5 evaluated inside the interval (this is what the 1 kHz
    reference stream samples). ``x_k``: (3, n), ``u_k``/``u_next``: (n,), returns (3, n).
    """
    t = float(tau)
    slope = (np.asarray(u_next, dtype=float) - np.asarray(u_k, dtype=float)) / h
    return (
        transition(t) @ x_k + np.multiply.outer(input_gain(t), u_k) + np.multiply.outer(ramp_gain(t), slope)
    )

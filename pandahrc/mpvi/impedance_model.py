"""The impedance error dynamics as an LPV model (Paper VI Eqs. 8-11) and its ZOH discretization (41-42).

State ``x = [d_rho, d_rho_dot]`` with ``d_rho = rho_d - rho`` (translation, m = 3; m = 2 for the
double integrator of Sec. 5), input ``u`` = the external force (Eq. 9):

    x_dot = A x + B u,   A = [[0, I], [-W K, -W D]],   B = [[0], [-W]]          (Eqs. 8, 10, 11)

with ``W = M_xi^-1`` restricted to translation. Physically consistent reading (documented here
because the paper's Eq. 10 carries ``C_xi``): the torque law compensates the joint-space Coriolis
term (``tau = J^T F + ... + C(q, dq) dq``, as franka's impedance controller), so the Cartesian
dynamics become ``rho_ddot = W (F + F_ext) + dJ dq`` and the ``C_xi`` block of Eq. 10 reduces to
the drift ``dJ dq``, neglected (it is second order in the velocity); ``W = (J M^-1 J^T)_tt`` is
the translational block of ``M_xi^-1`` (Paper IV Eq. 19), i.e. the acceleration per unit force
while the rotational impedance keeps the orientation (rotational force ~ 0). Moving reference:
with the paper's law ``F = K d_rho - D rho_dot`` (Eq. 7, the default) the error dynamics are
Eq. 8 with the known input ``-D rho_d_dot`` added to the external force (``rho_d_ddot = 0`` on a
ramp), which is how the controller passes it; with the reference velocity fed forward
(``F = K d_rho + D d_rho_dot``, parameter ``reference_velocity_feedforward``) Eq. 8 holds as
written. For a fixed reference both are the same.

Decoupled axes: with isotropic ``K = k I`` and ``D = d I`` (the paper's values), ``W = V diag(lambda)
V^T`` (orthonormal ``V``) decouples Eq. 8 into m independent 2-state systems in the modal
coordinates ``eps = V^T d_rho``: ``eps_ddot = -k lambda eps - d lambda eps_dot - lambda V^T u``.
``Q = diag(q_p I, q_v I)`` and ``R = r I`` are invariant under ``V``, so the cost decouples too.
Each axis' transition matrix has the closed form ``e^{A_i t} = alpha_i(t) I + beta_i(t) A_i``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.linalg
from scipy.linalg.lapack import dsyev

from pandahrc.mpvi.mobility_kernel import translational_mobility_kernel


class ModalModel(NamedTuple):
    """Eq. 8 in modal coordinates (one 2-state system per axis)."""

    mobility: np.ndarray  # (m,) lambda_i, eigenvalues of W = M_xi^-1 (translation) [1/kg]
    basis: np.ndarray  # (m, m) V, orthonormal eigenvectors: W = V diag(lambda) V^T
    stiffness: float  # k of K = k I [N/m]
    damping: float  # d of D = d I [Ns/m]


def translational_mobility(M: np.ndarray, J: np.ndarray) -> np.ndarray:
    """``W = J_t M^-1 J_t^T`` (3x3, [1/kg]): translational block of ``M_xi^-1`` (Eq. 3, Paper IV Eq. 19).

    One compiled call (:mod:`pandahrc.mpvi.mobility_kernel`); numpy's solve if the Cholesky fails."""
    W = np.empty((3, 3))
    if translational_mobility_kernel(M, J, W):
        return W
    Jt = J[:3]
    return Jt @ np.linalg.solve(M, Jt.T)


def modal_model(W: np.ndarray, stiffness: float, damping: float) -> ModalModel:
    """Diagonalise ``W`` (symmetric positive definite) for the decoupled form of Eq. 8."""
    lam, V, info = dsyev(W)  # LAPACK symmetric eigensolver, eigenvalues ascending (as numpy's eigh)
    if info != 0:
        lam, V = np.linalg.eigh(0.5 * (W + W.T))
    return ModalModel(lam, V, float(stiffness), float(damping))


def lpv_matrices(W: np.ndarray, stiffness: float, damping: float) -> tuple[np.ndarray, np.ndarray]:
    """Full ``A`` (2m x 2m) and ``B`` (2m x m) of Eqs. 10-11 for ``K = k I``, ``D = d I``, C_xi neglected."""
    m = W.shape[0]
    A = np.zeros((2 * m, 2 * m))
    A[:m, m:] = np.eye(m)
    A[m:, :m] = -stiffness * W
    A[m:, m:] = -damping * W
    B = np.vstack([np.zeros((m, m)), -W])
    return A, B


def transition_coefficients(a: np.ndarray, b: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``alpha, beta`` (m, len(times)): ``e^{A_i t} = alpha I + beta A_i``, ``A_i = [[0, 1], [-a_i, -b_i]]``.

    Closed form of the 2x2 matrix exponential (eigenvalues ``s +- mu``, ``s = -b/2``,
    ``mu^2 = s^2 - a``): ``alpha = e^{st} (cosh(mu t) - s sinh(mu t)/mu)``, ``beta = e^{st} sinh(mu t)/mu``,
    with ``cos``/``sin`` for ``mu^2 < 0`` and the limit ``sinh(mu t)/mu -> t`` at ``mu = 0``.
    """
    s = (-0.5 * b)[:, None]
    mu2 = (0.25 * b * b - a)[:, None]
    w = np.sqrt(np.abs(mu2))
    t = times[None, :]
    wt = w * t
    osc = mu2 < 0.0
    cosine = np.where(osc, np.cos(wt), np.cosh(wt))
    small = wt < 1e-7
    safe_w = np.where(w > 0.0, w, 1.0)
    shc = np.where(small, t, np.where(osc, np.sin(wt), np.sinh(wt)) / safe_w)
    decay = np.exp(s * t)
    return decay * (cosine - s * shc), decay * shc


def axis_rates(model: ModalModel) -> tuple[np.ndarray, np.ndarray]:
    """``a_i = k lambda_i`` [1/s^2] and ``b_i = d lambda_i`` [1/s] of each modal axis."""
    return model.stiffness * model.mobility, model.damping * model.mobility


def zoh(model: ModalModel, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 42 per modal axis: ``Phi_i = e^{A_i T}`` (m, 2, 2), ``Gamma_i = int_0^T e^{A_i s} ds B_i`` (m, 2).

    ``B_i = [0, -lambda_i]``; ``Gamma_i = A_i^-1 (Phi_i - I) B_i = (Phi_i - I) [1/k, 0]`` since
    ``A_i^-1 B_i = [1/k, 0]`` (``det A_i = k lambda_i > 0``).
    """
    a, b = axis_rates(model)
    alpha, beta = transition_coefficients(a, b, np.array([step]))
    al, be = alpha[:, 0], beta[:, 0]
    Phi = np.empty((a.size, 2, 2))
    Phi[:, 0, 0] = al
    Phi[:, 0, 1] = be
    Phi[:, 1, 0] = -a * be
    Phi[:, 1, 1] = al - b * be
    Gamma = np.stack([(al - 1.0) / model.stiffness, -a * be / model.stiffness], axis=1)
    return Phi, Gamma


def zoh_expm(A: np.ndarray, B: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 42 for any ``(A, B)``: exponential of the augmented matrix ``[[A, B], [0, 0]]`` (reference)."""
    n, m = B.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = A
    aug[:n, n:] = B
    E = scipy.linalg.expm(aug * step)
    return E[:n, :n], E[:n, n:]

"""Compiled moved centres of the protected hand and finger capsules for the 1 kHz MPVI step (see
:meth:`pandahrc.mpvi.protection.ProtectedPoints.centers`, which calls it; its numpy version,
``ProtectedPoints(..., compiled=False)``, is the tests' oracle)."""

from __future__ import annotations

import numba
import numpy as np
from numba import types

from pandahrc.compiled.types import IN1, IN2, OUT2


@numba.njit(types.void(IN1, IN2, IN2, IN2, IN1, IN2, OUT2, OUT2), cache=True)
def moved_centers(
    rho: np.ndarray,
    rotation: np.ndarray,
    a_ee: np.ndarray,
    ab_ee: np.ndarray,
    ab2: np.ndarray,
    obstacle_centers: np.ndarray,
    points: np.ndarray,
    out: np.ndarray,
) -> None:
    """Row ``o n + i`` (obstacle ``o`` of ``obstacle_centers`` (n_obs, 3), primitive ``i`` of the
    axes ``a_ee + s ab_ee``, ``s`` in [0, 1], (n, 3) in the EE frame, ``ab2 = |ab_ee|^2`` or 1 for a
    sphere): ``points`` the closest axis point ``c_oi = a_w + s ab_w`` to ``rho_o`` with
    ``a_w = rho + R a_ee``, ``ab_w = R ab_ee`` (``R`` = ``rotation``, base <- EE), and ``out`` the
    moved centre ``rho_o - (c_oi - rho)`` (Eq. 25, :mod:`pandahrc.mpvi.protection`)."""
    n = a_ee.shape[0]
    a_w = np.empty(3)
    ab_w = np.empty(3)
    for i in range(n):
        for r in range(3):
            a_w[r] = (
                rho[r]
                + rotation[r, 0] * a_ee[i, 0]
                + rotation[r, 1] * a_ee[i, 1]
                + rotation[r, 2] * a_ee[i, 2]
            )
            ab_w[r] = (
                rotation[r, 0] * ab_ee[i, 0] + rotation[r, 1] * ab_ee[i, 1] + rotation[r, 2] * ab_ee[i, 2]
            )
        for o in range(obstacle_centers.shape[0]):
            s = 0.0
            for r in range(3):
                s += (obstacle_centers[o, r] - a_w[r]) * ab_w[r]
            s /= ab2[i]
            if s < 0.0:
                s = 0.0
            elif s > 1.0:
                s = 1.0
            row = o * n + i
            for r in range(3):
                c = a_w[r] + s * ab_w[r]
                points[row, r] = c
                out[row, r] = obstacle_centers[o, r] - c + rho[r]

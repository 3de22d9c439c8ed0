"""Compiled Cartesian impedance torque shell of MPVI (:class:`pandahrc.mpvi.torque.ImpedanceTorque`).

The same arithmetic as ``ImpedanceTorque.compute`` (thesis Eq. 2.31, Paper II Eqs. 1-3) in one
numba call instead of ~20 small numpy calls:

    F = K (-e) - D (J dq - [v_d, 0]) + [F_ff, 0],   -e = [p_d - p, R vec],   E = R^T R_d,
    vec = [E21 - E12, E02 - E20, E10 - E01] / (4 w),   w = sqrt(1 + tr E) / 2
    y = k_n (q_ns - q) - d_n dq
    tau = J^T (F - (J J^T + l^2 I)^-1 J y) + y + C dq,   rate-limited to |tau - tau_prev| <= step

(the orientation error by the rotation-matrix shortcut; when ``w^2 = 1 + tr E <= 0.04`` the kernel
returns ``False`` and the caller uses the quaternion path of the numpy implementation, as it does
when the Cholesky factorisation fails).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from pandahrc.compiled.cholesky import cholesky_solve
from pandahrc.compiled.types import BOOL, F8, IN1, IN2, OUT1


@numba.njit(
    BOOL(IN1, IN1, IN2, IN1, IN2, IN1, IN1, IN1, IN1, IN2, IN1, IN1, F8, F8, IN1, F8, IN1, F8, OUT1, OUT1),
    cache=True,
)
def impedance_torque(
    q: np.ndarray,
    dq: np.ndarray,
    J: np.ndarray,
    p: np.ndarray,
    R: np.ndarray,
    coriolis: np.ndarray,
    p_d: np.ndarray,
    v_d: np.ndarray,
    force_ff: np.ndarray,
    R_d: np.ndarray,
    K: np.ndarray,
    D: np.ndarray,
    kn: float,
    dn: float,
    q_ns: np.ndarray,
    reg: float,
    tau_prev: np.ndarray,
    step: float,
    tau: np.ndarray,
    F: np.ndarray,
) -> bool:
    """Fill ``tau`` (7,) [Nm] and ``F`` (6,) [N; Nm]; ``False`` (``tau`` not written) when
    ``1 + tr E <= 0.04`` or ``J J^T + l^2 I`` is not numerically positive definite."""
    E = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            E[i, j] = R[0, i] * R_d[0, j] + R[1, i] * R_d[1, j] + R[2, i] * R_d[2, j]
    w2 = 1.0 + E[0, 0] + E[1, 1] + E[2, 2]
    if w2 <= 0.04:
        return False
    s = 0.5 / math.sqrt(w2)
    vec0 = (E[2, 1] - E[1, 2]) * s
    vec1 = (E[0, 2] - E[2, 0]) * s
    vec2 = (E[1, 0] - E[0, 1]) * s
    err = np.empty(6)
    for i in range(3):
        err[i] = p_d[i] - p[i]
        err[3 + i] = R[i, 0] * vec0 + R[i, 1] * vec1 + R[i, 2] * vec2
    for r in range(6):
        tw = 0.0
        for c in range(7):
            tw += J[r, c] * dq[c]
        if r < 3:
            tw -= v_d[r]
        F[r] = K[r] * err[r] - D[r] * tw
        if r < 3:
            F[r] += force_ff[r]
    y = np.empty(7)
    for c in range(7):
        y[c] = kn * (q_ns[c] - q[c]) - dn * dq[c]
    # x = (J J^T + reg I)^-1 J y by Cholesky
    A = np.empty((6, 6))
    rhs = np.empty(6)
    for r in range(6):
        s2 = 0.0
        for c in range(7):
            s2 += J[r, c] * y[c]
        rhs[r] = s2
        for k in range(r + 1):
            s2 = 0.0
            for c in range(7):
                s2 += J[r, c] * J[k, c]
            A[r, k] = s2
        A[r, r] += reg
    x = np.empty(6)
    if not cholesky_solve(A, rhs, x):
        return False
    for c in range(7):
        t = 0.0
        for r in range(6):
            t += J[r, c] * (F[r] - x[r])
        t += y[c] + coriolis[c]
        d = t - tau_prev[c]
        if d > step:
            d = step
        elif d < -step:
            d = -step
        tau[c] = tau_prev[c] + d
    return True

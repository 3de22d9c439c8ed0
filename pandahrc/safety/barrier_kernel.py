"""Compiled per-step kernel of the null-space filter: closest points, point motion, barrier rows.

One numba-compiled call does, for every obstacle and link, what :meth:`RobotCapsules.nearest`,
:meth:`RobotCapsules.candidate_motion` and :func:`pandahrc.safety.barrier.barrier_scalars` do in
numpy / Python (they stay the readable reference; ``test_safety_barrier_kernel.py`` checks the
kernel against them to 1e-12):

1. world capsule axes ``a_w = T [a; 1]``, ``ab_w = T [b - a; 0]`` from the joint placements;
2. per capsule the closest axis point to the obstacle (point-segment for a sphere, Ericson's
   segment-segment for a capsule obstacle, RTCD 5.1.9), per link the capsule of smallest surface
   distance (the first on ties), kept when within the activation distance; when more than
   ``max_points`` are kept, the nearest ones in ascending distance (stable on ties);
3. per kept point ``p`` of a link with support ``S`` (:mod:`pandahrc.safety.capsules`)::

       [J_p X]_c = [J_w X_c]_lin,S + [J_w X_c]_ang,S x p            (columns dq, ddq_free, M^-1 N^T)
       dJ_p dq = [dJ_w dq]_lin,S + [dJ_w dq]_ang,S x p + w x (J_p dq),    w = [J_w dq]_ang,S

4. the barrier scalars ``(h, d, d - D_s, v_rel, hdot_free, b)`` of Paper V Eqs. 31, 33 (Paper IV
   Eqs. 31, 40, 44) with the obstacle's velocity and acceleration, and the row coefficient
   ``c_i = -drho_i^T J_i M^-1 N^T`` (Eq. 32 with ``M^-1 N^T = Z^T / M_N``; the QP row is
   ``A'_i = c_i [Z dq_err, -v_N]``, Eq. 34).

The numpy path costs ~40 small numpy calls per step (~35 us at rest, 1.5-2x that inside the
1 kHz loop where the caches are cold); the kernel replaces them by one call.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from pandahrc.compiled.types import F8, I8, IN1, IN2, IN3, INT_IN1, OUT2
from pandahrc.safety.barrier import ROOT_FLOOR

#: columns of the kernel's output rows (one row per kept point)
LINK, OBSTACLE, CAPSULE, RADIUS, SURFACE = 0, 1, 2, 3, 4
POINT = slice(5, 8)  # rho_i on the capsule axis [m]
DELTA = slice(8, 11)  # drho_i = rho_i - rho_o [m]
MOTION = slice(11, 23)  # (3, 4) row-major: [J_p dq, J_p ddq_free, J_p M^-1 N^T, dJ_p dq]
H, DIST, CLEAR, V_REL, HDOT, B, COEF = 23, 24, 25, 26, 27, 28, 29
N_COLUMNS = 30

#: obstacle kinds
SPHERE, CAPSULE_OBSTACLE = 0, 1

#: kernel return values below zero
DEGENERATE = -1  # a point coincides with its obstacle point (|drho| < 1e-9)


@numba.njit(cache=True)
def _clip01(x: float) -> float:
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)


@numba.njit(cache=True)
def _segment_segment(p1: np.ndarray, d1: np.ndarray, p2: np.ndarray, d2: np.ndarray) -> tuple[float, float]:
    """Parameters ``(s, t)`` of the closest points ``p1 + s d1``, ``p2 + t d2`` (Ericson 5.1.9).

    The same branches as :func:`pandahrc.geometry.segments.closest_points_segment_segment`.
    """
    eps = 1e-18
    a = d1[0] * d1[0] + d1[1] * d1[1] + d1[2] * d1[2]
    e = d2[0] * d2[0] + d2[1] * d2[1] + d2[2] * d2[2]
    r0, r1, r2 = p1[0] - p2[0], p1[1] - p2[1], p1[2] - p2[2]
    f = d2[0] * r0 + d2[1] * r1 + d2[2] * r2
    if a <= eps and e <= eps:
        return 0.0, 0.0
    if a <= eps:
        return 0.0, _clip01(f / e)
    c = d1[0] * r0 + d1[1] * r1 + d1[2] * r2
    if e <= eps:
        return _clip01(-c / a), 0.0
    b = d1[0] * d2[0] + d1[1] * d2[1] + d1[2] * d2[2]
    denom = a * e - b * b
    s = _clip01((b * f - c * e) / denom) if denom > eps else 0.0
    t = (b * s + f) / e
    if t < 0.0:
        return _clip01(-c / a), 0.0
    if t > 1.0:
        return _clip01((b - c) / a), 1.0
    return s, t


@numba.njit(
    I8(
        IN2, INT_IN1, IN3, IN1, INT_IN1, I8, IN2, IN2, IN2, IN2, INT_IN1, IN2, IN2, IN1, IN2, IN2,
        F8, F8, F8, I8, F8, I8, OUT2, OUT2,
    ),
    cache=True,
)  # fmt: skip
def barrier_rows(
    placements: np.ndarray,
    cap_joint: np.ndarray,
    ends: np.ndarray,
    cap_radius: np.ndarray,
    cap_link: np.ndarray,
    n_links: int,
    support: np.ndarray,
    J_w: np.ndarray,
    dJ_w: np.ndarray,
    X: np.ndarray,
    obs_kind: np.ndarray,
    obs_a: np.ndarray,
    obs_b: np.ndarray,
    obs_radius: np.ndarray,
    obs_velocity: np.ndarray,
    obs_acceleration: np.ndarray,
    safety_distance: float,
    braking_acceleration: float,
    gamma: float,
    exponent: int,
    max_surface_distance: float,
    max_points: int,
    out: np.ndarray,
    extra: np.ndarray,
) -> int:
    """Fill ``out[:k]`` (columns above) for the ``k`` kept points; return ``k`` or :data:`DEGENERATE`.

    ``placements`` (n_joints, 12) every joint's placement ``[R (column-major), p]``, ``cap_joint``
    the joint of each capsule, ``ends`` (n_caps, 4, 2) homogeneous ``[a, b - a]`` in the joint
    frame, ``support`` (n_links, 2 nv) the mask of ``[J_w, dJ_w]``, ``J_w`` and ``dJ_w`` (6, nv)
    the WORLD joint Jacobian and its time derivative, ``X`` (2 nv, 4) ``[[dq, ddq_free, M^-1 N^T, 0],
    [0, 0, 0, dq]]``; obstacle arrays per obstacle (``obs_b`` is unused for spheres).
    ``out`` needs ``n_obstacles * n_links`` rows.

    Further columns of ``X`` beyond the fourth are more input directions ``g_e`` (zero in the
    lower half): ``extra[i, e] = -drho_i^T J_i g_e`` (the Cartesian filter's three force
    directions ``M^-1 J^T e_x, e_y, e_z``, Paper IV Eq. 43 through the point's own Jacobian);
    ``extra`` needs ``X.shape[1] - 4`` columns and as many rows as ``out``.
    """
    n_caps = cap_joint.shape[0]
    n_obs = obs_kind.shape[0]
    nv = J_w.shape[1]
    nv2 = 2 * nv
    n_extra = X.shape[1] - 4
    a_w = np.empty((n_caps, 3))
    ab_w = np.empty((n_caps, 3))
    for c in range(n_caps):
        P = placements[cap_joint[c]]  # R[r, k] = P[3 k + r], p[r] = P[9 + r]
        for r in range(3):
            a_w[c, r] = P[r] * ends[c, 0, 0] + P[3 + r] * ends[c, 1, 0] + P[6 + r] * ends[c, 2, 0] + P[9 + r]
            ab_w[c, r] = P[r] * ends[c, 0, 1] + P[3 + r] * ends[c, 1, 1] + P[6 + r] * ends[c, 2, 1]
    # closest capsule point per (obstacle, link)
    k = 0
    p_link = np.empty(3)
    p_obs = np.empty(3)
    for j in range(n_obs):
        r_o = obs_radius[j]
        for li in range(n_links):
            best = -1
            best_d = 0.0
            for c in range(n_caps):
                if cap_link[c] != li:
                    continue
                if obs_kind[j] == SPHERE:
                    num = 0.0
                    den = 0.0
                    for r in range(3):
                        num += (obs_a[j, r] - a_w[c, r]) * ab_w[c, r]
                        den += ab_w[c, r] * ab_w[c, r]
                    s = _clip01(num / den) if den > 0.0 else 0.0  # a == b: a sphere
                    for r in range(3):
                        p_link[r] = a_w[c, r] + s * ab_w[c, r]
                        p_obs[r] = obs_a[j, r]
                else:
                    d_obs = obs_b[j] - obs_a[j]
                    s_o, t = _segment_segment(obs_a[j], d_obs, a_w[c], ab_w[c])
                    for r in range(3):
                        p_link[r] = a_w[c, r] + t * ab_w[c, r]
                        p_obs[r] = obs_a[j, r] + s_o * d_obs[r]
                dx, dy, dz = p_link[0] - p_obs[0], p_link[1] - p_obs[1], p_link[2] - p_obs[2]
                surface = math.sqrt(dx * dx + dy * dy + dz * dz) - cap_radius[c] - r_o
                if best < 0 or surface < best_d:
                    best, best_d = c, surface
                    out[k, 5], out[k, 6], out[k, 7] = p_link[0], p_link[1], p_link[2]
                    out[k, 8], out[k, 9], out[k, 10] = dx, dy, dz
            if best >= 0 and best_d <= max_surface_distance:
                out[k, LINK] = li
                out[k, OBSTACLE] = j
                out[k, CAPSULE] = j * n_caps + best
                out[k, RADIUS] = cap_radius[best]
                out[k, SURFACE] = best_d
                k += 1
    if k > max_points:  # the nearest max_points, ascending distance, stable (insertion sort)
        order = np.arange(k)
        for i in range(1, k):
            o = order[i]
            m = i - 1
            while m >= 0 and out[order[m], SURFACE] > out[o, SURFACE]:
                order[m + 1] = order[m]
                m -= 1
            order[m + 1] = o
        kept = out[order[:max_points], :].copy()
        out[:max_points, :] = kept
        k = max_points
    # point motion and barrier scalars
    R = np.empty((6, 4))
    for i in range(k):
        li = int(out[i, LINK])
        j = int(out[i, OBSTACLE])
        for r in range(6):
            for col in range(4):
                acc = 0.0
                for q in range(nv):  # [J_w, dJ_w] [X_upper; X_lower], in this order
                    if support[li, q] != 0.0:
                        acc += J_w[r, q] * X[q, col]
                for q in range(nv, nv2):
                    if support[li, q] != 0.0:
                        acc += dJ_w[r, q - nv] * X[q, col]
                R[r, col] = acc
        px, py, pz = out[i, 5], out[i, 6], out[i, 7]
        for col in range(4):  # v_o + w x p per column (last: a_o + alpha x p)
            wx, wy, wz = R[3, col], R[4, col], R[5, col]
            out[i, 11 + col] = R[0, col] + wy * pz - wz * py
            out[i, 15 + col] = R[1, col] + wz * px - wx * pz
            out[i, 19 + col] = R[2, col] + wx * py - wy * px
        wx, wy, wz = R[3, 0], R[4, 0], R[5, 0]  # + w x v_p: classical acceleration at ddq = 0
        vx, vy, vz = out[i, 11], out[i, 15], out[i, 19]
        out[i, 14] += wy * vz - wz * vy
        out[i, 18] += wz * vx - wx * vz
        out[i, 22] += wx * vy - wy * vx
        # barrier scalars (barrier_scalars, Eqs. 31, 40, 44)
        dx, dy, dz = out[i, 8], out[i, 9], out[i, 10]
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        if d < 1e-9:
            return DEGENERATE
        vx = out[i, 11] - obs_velocity[j, 0]
        vy = out[i, 15] - obs_velocity[j, 1]
        vz = out[i, 19] - obs_velocity[j, 2]
        ax = out[i, 12] + out[i, 14] - obs_acceleration[j, 0]
        ay = out[i, 16] + out[i, 18] - obs_acceleration[j, 1]
        az = out[i, 20] + out[i, 22] - obs_acceleration[j, 2]
        rho_v = dx * vx + dy * vy + dz * vz
        v_rel = rho_v / d
        c = d - (safety_distance + out[i, RADIUS] + obs_radius[j])
        root = math.sqrt(2.0 * braking_acceleration * abs(c))
        h = math.copysign(root, c) + v_rel
        root = max(root, ROOT_FLOOR)
        vv = vx * vx + vy * vy + vz * vz
        rho_a = dx * ax + dy * ay + dz * az
        out[i, H] = h
        out[i, DIST] = d
        out[i, CLEAR] = c
        out[i, V_REL] = v_rel
        out[i, HDOT] = braking_acceleration * v_rel / root + (vv - v_rel * v_rel) / d + rho_a / d
        out[i, B] = (
            braking_acceleration * rho_v / root + vv - v_rel * v_rel + rho_a + d * (gamma * h**exponent)
        )
        out[i, COEF] = -(dx * out[i, 13] + dy * out[i, 17] + dz * out[i, 21])
        for e in range(n_extra):  # -drho^T (v_o + w x p) of each further input direction
            col = 4 + e
            lx = ly = lz = wx = wy = wz = 0.0
            for q in range(nv):
                if support[li, q] != 0.0:
                    x = X[q, col]
                    lx += J_w[0, q] * x
                    ly += J_w[1, q] * x
                    lz += J_w[2, q] * x
                    wx += J_w[3, q] * x
                    wy += J_w[4, q] * x
                    wz += J_w[5, q] * x
            extra[i, e] = -(
                dx * (lx + wy * pz - wz * py) + dy * (ly + wz * px - wx * pz) + dz * (lz + wx * py - wy * px)
            )
    return k

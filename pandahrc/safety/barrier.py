"""Safety control barrier function with braking distance (Paper IV Eqs. 25-44, Paper V Eqs. 31-33).

For a point ``rho`` of the robot (the EE in Paper IV, the closest point of link ``i`` in
Paper V) and the closest point ``rho_o`` of an obstacle::

    drho  = rho - rho_o,   d = |drho|,   n = drho / d                      (Eq. 26)
    v     = relative velocity of rho w.r.t. the obstacle,  v_rel = n^T v   (Eq. 29)
    h     = sqrt(2 a_br (d - D_s)) + v_rel                                 (Eq. 31)
    dh/dt = a_br v_rel / sqrt(2 a_br (d - D_s)) + (|v|^2 - v_rel^2) / d
            + n^T (a_free + G du)                                          (Eq. 40)

where ``a_free`` is the relative acceleration of the point without correction (drift of the
rigid-body dynamics plus the nominal input: ``-Phi v + Gamma u_nom`` in Eq. 34) and ``G`` maps the
correction input ``du`` to the point's acceleration (``Gamma`` of Eq. 36, or ``J_i M^-1`` of
Eq. 32 composed with the null-space map of Eq. 34). The condition ``dh/dt >= -kappa(h)``,
``kappa(h) = gamma h^Z`` (Eq. 6, 41), multiplied by ``d`` as in the paper, is the row::

    A du <= b,   A = -drho^T G,
    b = a_br drho^T v / sqrt(2 a_br (d - D_s)) + |v|^2 - (drho^T v)^2 / d^2
        + drho^T a_free + d gamma h^Z                                      (Eqs. 42-44, 32-33)

``b`` is Eq. 44 shifted by the nominal input (``b' = b_CBF - A_CBF u_nom``, Eq. 34): the QP
variable is the correction, so ``du = 0`` (pass-through) is feasible iff ``b >= 0``.

Outside the safe set (``d < D_s``, where Eq. 31 is undefined) ``h`` is continued as
``-sqrt(2 a_br (D_s - d)) + v_rel`` (negative, continuous, same derivative formula with
``|.|`` under the root) so that the filter pushes back instead of failing; the root is floored
at ``ROOT_FLOOR`` to keep the derivative finite at ``d = D_s``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from pandahrc.safety.parameters import BarrierParameters

ROOT_FLOOR = 1e-6  # m/s, lower bound of sqrt(2 a_br |d - D_s|) in the derivative


class BarrierRow(NamedTuple):
    """One barrier at one instant; every field gives its formula and unit."""

    h: float  # sqrt(2 a_br (d - D_s)) + v_rel (Eq. 31) [m/s]
    distance: float  # d = |drho| (Eq. 26) [m]
    clearance: float  # d - D_s [m]; >= 0 iff outside the protective sphere
    v_rel: float  # n^T v (Eq. 29) [m/s]
    hdot_free: float  # dh/dt at du = 0 (Eq. 40 with the nominal input) [m/s^2]
    gradient: np.ndarray  # d(dh/dt)/d(du) = n^T G [m/s^2 per unit of du]
    A: np.ndarray  # -drho^T G (Eq. 43 / 32) [m^2/s^2 per unit of du]
    b: float  # d (hdot_free + gamma h^Z) (Eq. 44 / 33 shifted by the nominal) [m^2/s^2]


def kappa(h: float, params: BarrierParameters) -> float:
    """Extended class-K function ``kappa(h) = gamma h^Z`` (Z odd, so sign-preserving) [m/s^2]."""
    return params.gamma * h ** int(params.exponent)


def barrier_value(
    delta_rho: np.ndarray, velocity: np.ndarray, safety_distance: float, braking_acceleration: float
) -> float:
    """``h`` of Eq. 31 (continued outside the safe set as described in the module) [m/s]."""
    d = float(math.sqrt(delta_rho @ delta_rho))
    c = d - safety_distance
    root = math.copysign(math.sqrt(2.0 * braking_acceleration * abs(c)), c)
    return root + float(delta_rho @ velocity) / d


def barrier_scalars(
    delta_rho: Sequence[float],
    velocity: Sequence[float],
    acceleration_free: Sequence[float],
    safety_distance: float,
    braking_acceleration: float,
    gamma: float,
    exponent: int,
) -> tuple[float, float, float, float, float, float]:
    """``(h, d, d - D_s, v_rel, hdot_free, b)`` of Eqs. 31, 40, 44 in scalar arithmetic.

    The gain-free part of :func:`braking_barrier` on plain 3-sequences of floats (a numpy call on
    a 3-vector costs about a microsecond, a float multiply-add a few tens of nanoseconds); the
    row ``A = -drho^T G`` is left to the caller, which knows the structure of ``G``.
    """
    dx, dy, dz = delta_rho
    vx, vy, vz = velocity
    d = math.sqrt(dx * dx + dy * dy + dz * dz)
    if d < 1e-9:
        raise ValueError("barrier point coincides with the obstacle point (|drho| = 0)")
    rho_v = dx * vx + dy * vy + dz * vz
    v_rel = rho_v / d
    c = d - safety_distance
    root = math.sqrt(2.0 * braking_acceleration * abs(c))
    h = math.copysign(root, c) + v_rel
    root = max(root, ROOT_FLOOR)
    vv = vx * vx + vy * vy + vz * vz
    ax, ay, az = acceleration_free
    rho_a = dx * ax + dy * ay + dz * az
    hdot_free = braking_acceleration * v_rel / root + (vv - v_rel * v_rel) / d + rho_a / d
    b = braking_acceleration * rho_v / root + vv - v_rel * v_rel + rho_a + d * (gamma * h**exponent)
    return h, d, c, v_rel, hdot_free, b


def braking_barrier(
    delta_rho: np.ndarray,
    velocity: np.ndarray,
    acceleration_free: np.ndarray,
    input_gain: np.ndarray,
    params: BarrierParameters,
    safety_distance: float | None = None,
) -> BarrierRow:
    """Barrier value, derivative and QP row (Eqs. 31, 40, 42-44).

    ``delta_rho`` (3,) [m], ``velocity`` (3,) relative velocity [m/s], ``acceleration_free`` (3,)
    relative acceleration at zero correction [m/s^2], ``input_gain`` (3, m) acceleration per unit
    correction, ``safety_distance`` = ``D_s,eff`` (defaults to ``params.safety_distance``).
    """
    D_s = params.safety_distance if safety_distance is None else safety_distance
    h, d, c, v_rel, hdot_free, b = barrier_scalars(
        delta_rho.tolist(),
        velocity.tolist(),
        acceleration_free.tolist(),
        D_s,
        params.braking_acceleration,
        params.gamma,
        int(params.exponent),
    )
    A = -(delta_rho @ input_gain)
    return BarrierRow(h, d, c, v_rel, hdot_free, -A / d, A, b)

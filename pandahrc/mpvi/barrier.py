"""Barrier function and its linearization on the protective sphere (Paper VI Eqs. 25-39).

The safety sphere of an obstacle :class:`pandahrc.geometry.Sphere` has radius
``R = sphere.radius + D_s`` (``D_s`` measured from the obstacle's surface, as Paper IV Eq. 25
sums protective radii; the paper's point obstacle is ``radius = 0``, ``R = D_s``).

- ``h = |rho - rho_obs| - R`` (Eq. 25) and ``h_2 = |rho - rho_obs|^2 - R^2`` (Eq. 26);
- forward invariance ``h_2_dot + gamma h_2 >= 0`` (Eq. 28), the quadratic form of Eqs. 29-32;
- linearization around ``z_int = [rho_int, 0]`` with ``rho_int = rho_obs + R n``, ``n`` the unit
  vector of the ray obstacle -> robot (the nearer of its two intersections with the sphere):
  ``n^T (rho + rho_dot / gamma - rho_int) >= 0`` (Eq. 36, divided by ``R > 0``), i.e. the
  "impedance variable" ``rho + rho_dot/gamma`` stays beyond the tangent plane at ``rho_int``.

Why it is safe (the property the tests check): Eq. 36 is the first-order Taylor expansion of
Eq. 29 at ``z_int``; at the linearization point (``rho = rho_int``, ``h = 0``) it is equivalent to
Eq. 28 (``n^T rho_dot >= 0`` <=> ``h_2_dot >= 0``); and it is exactly Eq. 28 for the half-space
barrier ``h_lin = n^T (rho - rho_int)``, whose safe set lies outside the sphere
(``h_lin >= 0 => h >= 0``), so keeping it is conservative for any choice of ``n``.

In the error state ``x = [d_rho, d_rho_dot]`` with ``rho = rho_d - d_rho`` and
``rho_dot = rho_d_dot - d_rho_dot`` (Eq. 34, the reference velocity kept) this is
``A_BF x <= b_BF`` (Eq. 37) with ``A_BF = n^T [I, I/gamma]`` (38) and
``b_BF = n^T (rho_d + rho_d_dot/gamma - rho_int)`` (39; the paper's form has ``rho_d_dot = 0``).
"""

from __future__ import annotations

import numpy as np

from pandahrc.geometry import Sphere


def safety_radius(obstacle: Sphere, safety_distance: float) -> float:
    """``R = radius + D_s`` [m]: the protective sphere of Eqs. 25 and 36."""
    return float(obstacle.radius) + float(safety_distance)


def barrier(rho: np.ndarray, center: np.ndarray, radius: float) -> float:
    """Eq. 25: ``h = |rho - rho_obs| - R`` [m]."""
    return float(np.linalg.norm(rho - center)) - radius


def barrier_squared(rho: np.ndarray, center: np.ndarray, radius: float) -> float:
    """Eq. 26: ``h_2 = |rho - rho_obs|^2 - R^2`` [m^2]."""
    e = rho - center
    return float(e @ e) - radius * radius


def invariance_condition(
    rho: np.ndarray, rho_dot: np.ndarray, center: np.ndarray, radius: float, gamma: float
) -> float:
    """Eq. 28 for Eq. 26: ``h_2_dot + gamma h_2 = 2 (rho - rho_obs)^T rho_dot + gamma h_2`` [m^2/s]."""
    e = rho - center
    return float(2.0 * e @ rho_dot + gamma * (e @ e - radius * radius))


def quadratic_form(center: np.ndarray, radius: float, gamma: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Eqs. 30-32 (scaled as Eq. 28): ``z^T A_z z + B_z z + C_z`` with ``z = [rho, rho_dot]``."""
    m = center.size
    I = np.eye(m)
    A_z = np.block([[gamma * I, I], [I, np.zeros((m, m))]])
    B_z = -2.0 * center @ np.hstack([gamma * I, I])
    C_z = gamma * (float(center @ center) - radius * radius)
    return A_z, B_z, C_z


def ray_direction(rho: np.ndarray, center: np.ndarray) -> np.ndarray:
    """Unit vector of the ray obstacle -> robot (an arbitrary fixed one if they coincide)."""
    e = rho - center
    n = float(np.linalg.norm(e))
    if n < 1e-12:
        out = np.zeros_like(center)
        out[-1] = 1.0
        return out
    return e / n


def linearization_point(rho: np.ndarray, center: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """``rho_int`` and ``n``: where the ray obstacle -> ``rho`` meets the sphere (the nearer intersection)."""
    n = ray_direction(rho, center)
    return center + radius * n, n


def linearized_constraint(
    normal: np.ndarray, rho_int: np.ndarray, gamma: float, rho_d: np.ndarray, rho_d_dot: np.ndarray
) -> tuple[np.ndarray, float]:
    """Eqs. 37-39 in the error state: ``A_BF`` (2m,) and ``b_BF`` with ``A_BF x <= b_BF``."""
    A = np.concatenate([normal, normal / gamma])
    b = float(normal @ (rho_d + rho_d_dot / gamma - rho_int))
    return A, b


def linear_barrier(
    rho: np.ndarray, rho_dot: np.ndarray, normal: np.ndarray, rho_int: np.ndarray, gamma: float
) -> float:
    """Left side of Eq. 36 (divided by R): ``n^T (rho + rho_dot/gamma - rho_int)`` [m]; >= 0 is safe."""
    return float(normal @ (rho + rho_dot / gamma - rho_int))

"""The linearized barrier (Paper VI Eqs. 25-39) is conservative."""

import numpy as np

from pandahrc.geometry import Sphere
from pandahrc.mpvi.barrier import (
    barrier,
    invariance_condition,
    linear_barrier,
    linearization_point,
    linearized_constraint,
    quadratic_form,
    safety_radius,
)

CENTER = np.array([0.4, 0.0, 0.45])
R = 0.05
GAMMA = 5.0


def test_safety_radius_adds_obstacle_radius_and_ds():
    assert np.isclose(safety_radius(Sphere("head", CENTER, 0.1), 0.05), 0.15)
    assert np.isclose(barrier(CENTER + [0.0, 0.2, 0.0], CENTER, 0.15), 0.05)


def test_linearization_point_is_on_the_ray_nearest_to_the_robot():
    rho = CENTER + np.array([0.03, -0.12, 0.04])
    rho_int, n = linearization_point(rho, CENTER, R)
    assert np.isclose(np.linalg.norm(rho_int - CENTER), R)
    assert np.isclose(np.linalg.norm(n), 1.0)
    np.testing.assert_allclose(np.cross(rho_int - CENTER, rho - CENTER), 0.0, atol=1e-15)  # same ray
    far = CENTER - R * n  # the other intersection
    assert np.linalg.norm(rho_int - rho) < np.linalg.norm(far - rho)


def test_linearization_is_the_taylor_expansion_of_eq29_at_z_int():
    rng = np.random.default_rng(0)
    A_z, B_z, C_z = quadratic_form(CENTER, R, GAMMA)
    for _ in range(20):
        rho_int, n = linearization_point(CENTER + rng.normal(size=3), CENTER, R)
        z_int = np.concatenate([rho_int, np.zeros(3)])
        value = z_int @ A_z @ z_int + B_z @ z_int + C_z
        grad = (A_z + A_z.T) @ z_int + B_z
        assert abs(value) < 1e-12  # Eq. 29 is 0 at the linearization point
        # Eq. 36: gradient proportional to (rho_int - rho_obs)^T [I, I/gamma]
        np.testing.assert_allclose(grad / (2.0 * GAMMA * R), np.concatenate([n, n / GAMMA]), atol=1e-12)
        # and the quadratic form is Eq. 28 of Eq. 26
        rho, v = CENTER + rng.normal(size=3), rng.normal(size=3)
        z = np.concatenate([rho, v])
        assert np.isclose(z @ A_z @ z + B_z @ z + C_z, invariance_condition(rho, v, CENTER, R, GAMMA))


def test_satisfying_the_linear_constraint_implies_eq28_at_the_linearization_point():
    rng = np.random.default_rng(1)
    checked = 0
    for _ in range(2000):
        rho_int, n = linearization_point(CENTER + rng.normal(size=3), CENTER, R)
        v = rng.normal(size=3) * 0.2
        rho_d = rho_int + rng.normal(size=3) * 0.05
        rho_d_dot = rng.normal(size=3) * 0.05
        A, b = linearized_constraint(n, rho_int, GAMMA, rho_d, rho_d_dot)
        x = np.concatenate([rho_d - rho_int, rho_d_dot - v])  # the error state at rho = rho_int (Eq. 34)
        satisfied = A @ x <= b
        # Eq. 37 in x is Eq. 36 in z
        assert satisfied == (linear_barrier(rho_int, v, n, rho_int, GAMMA) >= 0.0)
        if satisfied:
            checked += 1
            assert invariance_condition(rho_int, v, CENTER, R, GAMMA) >= -1e-15  # Eq. 28
        else:  # at h = 0 the two are equivalent
            assert invariance_condition(rho_int, v, CENTER, R, GAMMA) < 1e-15
    assert checked > 500


def test_tangent_half_space_lies_in_the_safe_set_and_the_constraint_is_its_cbf():
    rng = np.random.default_rng(2)
    for _ in range(2000):
        rho_int, n = linearization_point(CENTER + rng.normal(size=3), CENTER, R)
        p = CENTER + rng.normal(size=3) * 0.1
        h_lin = float(n @ (p - rho_int))
        if h_lin >= 0.0:
            assert barrier(p, CENTER, R) >= -1e-15  # h_lin >= 0 => h >= 0 (Eq. 25)
        v = rng.normal(size=3)
        # Eq. 36 = Eq. 28 applied to h_lin: h_lin_dot + gamma h_lin >= 0 (divided by gamma)
        assert np.isclose(linear_barrier(p, v, n, rho_int, GAMMA), (n @ v + GAMMA * h_lin) / GAMMA)


def test_away_from_the_sphere_eq36_admits_states_that_eq28_rejects():
    # why the safety argument is the half-space barrier, not Eq. 28 of Eq. 26: on the ray, outside
    # the sphere, Eq. 36 admits an inward velocity up to gamma (d - R), Eq. 28 only up to
    # gamma (d^2 - R^2) / (2 d)
    rho_int, n = linearization_point(CENTER + np.array([0.0, -1.0, 0.0]), CENTER, R)
    for dist in (0.06, 0.1, 0.3):
        rho = CENTER + dist * n
        v = -GAMMA * (dist - R) * n  # exactly on the linear constraint's boundary
        assert np.isclose(linear_barrier(rho, v, n, rho_int, GAMMA), 0.0, atol=1e-15)
        assert invariance_condition(rho, v, CENTER, R, GAMMA) < 0.0  # Eq. 28 alone would reject it

"""The compiled barrier kernel against the numpy / Python path it replaces on the hot path:
``RobotCapsules.nearest`` + ``candidate_motion`` + ``barrier_scalars`` (same points, same order,
same numbers to 1e-12), spheres and capsule obstacles, moving obstacles, the ``max_points`` cut,
and the degenerate case."""

from __future__ import annotations

import numpy as np
import pytest

from pandahrc.geometry import Capsule, Sphere
from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import Q_READY
from pandahrc.safety import barrier_kernel as kern
from pandahrc.safety.barrier import barrier_scalars
from pandahrc.safety.capsules import RobotCapsules
from pandahrc.safety.obstacle_tracking import MovingObstacle
from pandahrc.safety.parameters import BarrierParameters

MODEL = RobotModel()
BARRIER = BarrierParameters(gamma=2.0, exponent=3, safety_distance=0.05, braking_acceleration=10.0)


def _numpy_rows(caps: RobotCapsules, obstacles, X, activation, max_points):
    """The numpy path of the null-space filter before the kernel (its expected output)."""
    pts = caps.nearest(obstacles, activation, max_points)
    motion = caps.candidate_motion(pts.candidates, X)
    out = []
    for i, r in enumerate(pts.row):
        o = obstacles[pts.obstacle[i]]
        m = motion[r]
        dr = pts.candidate_delta[r]
        sc = barrier_scalars(
            dr.tolist(),
            (m[:, 0] - o.velocity).tolist(),
            (m[:, 1] + m[:, 3] - o.acceleration).tolist(),
            BARRIER.safety_distance + pts.radius[i] + o.radius,
            BARRIER.braking_acceleration,
            BARRIER.gamma,
            BARRIER.exponent,
        )
        out.append(
            (
                pts.link[i],
                pts.obstacle[i],
                r,
                pts.radius[i],
                pts.surface_distance[i],
                pts.candidates[r],
                dr,
                m,
                sc,
                -float(dr @ m[:, 2]),
            )
        )
    return out


def _random_obstacles(rng: np.random.Generator) -> tuple[MovingObstacle, ...]:
    return (
        MovingObstacle(
            Sphere("s", rng.normal([0.3, 0.0, 0.5], 0.3), 0.1), rng.normal(0, 0.3, 3), rng.normal(0, 1, 3)
        ),
        MovingObstacle(
            Capsule("c", rng.normal([0.3, 0.2, 0.3], 0.3), rng.normal([0.3, 0.2, 0.8], 0.3), 0.05),
            rng.normal(0, 0.3, 3),
        ),
        MovingObstacle(Sphere("p", rng.normal([0.0, -0.3, 0.6], 0.2), 0.0)),
    )


@pytest.mark.parametrize("max_points", [None, 4])
def test_kernel_matches_numpy_path(max_points):
    caps = RobotCapsules(MODEL)
    rng = np.random.default_rng(3)
    compared = 0
    for _ in range(80):
        q = Q_READY + rng.normal(0.0, 0.5, 7)
        dq = rng.normal(0.0, 0.8, 7)
        X = RobotCapsules.stacked(np.c_[dq, rng.normal(0, 2, 7), rng.normal(0, 1, 7)])
        obstacles = _random_obstacles(rng)
        caps.update(q, dq)
        want = _numpy_rows(caps, obstacles, X, 0.5, max_points)
        got = caps.barrier_rows(obstacles, X, BARRIER, 0.5, max_points).copy()
        assert len(got) == len(want)
        for row, (link, obs, r, radius, surface, point, delta, motion, sc, coef) in zip(
            got, want, strict=True
        ):
            assert (int(row[kern.LINK]), int(row[kern.OBSTACLE]), int(row[kern.CAPSULE])) == (link, obs, r)
            assert row[kern.RADIUS] == radius
            np.testing.assert_allclose(row[kern.SURFACE], surface, atol=1e-12)
            np.testing.assert_allclose(row[kern.POINT], point, atol=1e-12)
            np.testing.assert_allclose(row[kern.DELTA], delta, atol=1e-12)
            np.testing.assert_allclose(row[kern.MOTION].reshape(3, 4), motion, atol=1e-11)
            np.testing.assert_allclose(
                row[[kern.H, kern.DIST, kern.CLEAR, kern.V_REL, kern.HDOT, kern.B]],
                sc,
                rtol=1e-10,
                atol=1e-10,
            )
            np.testing.assert_allclose(row[kern.COEF], coef, atol=1e-11)
            compared += 1
    assert compared > 200  # the random poses put many links within the activation distance


def test_max_points_keeps_the_nearest_in_ascending_distance():
    caps = RobotCapsules(MODEL)
    dq = np.zeros(7)
    caps.update(Q_READY, dq)
    obstacles = (MovingObstacle(Sphere("s", [0.3, 0.0, 0.4], 0.05)),)
    X = RobotCapsules.stacked(np.c_[dq, dq, dq])
    every = caps.barrier_rows(obstacles, X, BARRIER, np.inf, None).copy()
    assert len(every) == len(caps.links)
    three = caps.barrier_rows(obstacles, X, BARRIER, np.inf, 3)
    assert three[:, kern.SURFACE].tolist() == sorted(every[:, kern.SURFACE].tolist())[:3]
    none = caps.barrier_rows(obstacles, X, BARRIER, -1.0, None)
    assert len(none) == 0


def test_point_on_the_obstacle_axis_is_refused():
    caps = RobotCapsules(MODEL)
    dq = np.zeros(7)
    caps.update(Q_READY, dq)
    a, b = caps.segments()[-1][1:3]
    obstacles = (MovingObstacle(Sphere("on_axis", 0.5 * (a + b), 0.01)),)
    with pytest.raises(ValueError, match="coincides"):
        caps.barrier_rows(obstacles, RobotCapsules.stacked(np.c_[dq, dq, dq]), BARRIER, np.inf, None)


def test_further_input_columns_give_each_points_coefficients():
    """Columns of ``X`` after the fourth (zero lower half) are input directions ``g_e``: the kernel's
    ``extra_coefficients[i, e] = -drho_i^T J_i g_e``, the numpy motion of the same column; the
    first four columns' results are unchanged by them."""
    caps = RobotCapsules(MODEL)
    rng = np.random.default_rng(8)
    compared = 0
    for _ in range(30):
        q = Q_READY + rng.normal(0.0, 0.5, 7)
        dq = rng.normal(0.0, 0.8, 7)
        base = RobotCapsules.stacked(np.c_[dq, rng.normal(0, 2, 7), rng.normal(0, 1, 7)])
        G = rng.normal(0.0, 1.0, (7, 3))
        X = np.hstack((base, np.vstack((G, np.zeros((7, 3))))))
        obstacles = _random_obstacles(rng)
        caps.update(q, dq)
        plain = caps.barrier_rows(obstacles, base, BARRIER, 0.5, None).copy()
        assert caps.extra_coefficients.shape == (len(plain), 0)
        got = caps.barrier_rows(obstacles, X, BARRIER, 0.5, None).copy()
        extra = caps.extra_coefficients.copy()
        np.testing.assert_array_equal(got, plain)
        assert extra.shape == (len(got), 3)
        pts = caps.nearest(obstacles, 0.5, None)
        # J_i g_e: the numpy point velocity for dq = g_e (first column of its stacked motion)
        velocity = np.stack(
            [
                caps.candidate_motion(pts.candidates, RobotCapsules.stacked(G[:, [e]]))[:, :, 0]
                for e in range(3)
            ],
            axis=2,
        )
        for i, r in enumerate(pts.row):
            want = -(pts.candidate_delta[r] @ velocity[r])
            np.testing.assert_allclose(extra[i], want, atol=1e-11)
            compared += 1
    assert compared > 60


def test_joint_placements_are_read_where_pinocchio_keeps_them():
    """The kernel reads pinocchio's own ``oMi`` storage (checked layout, no copy per step): after
    each update it holds every placement bit for bit, and the copying path (a layout that does
    not check out) gives the same rows."""
    from pandahrc.safety.capsules import _copy_placements

    caps = RobotCapsules(MODEL)
    assert not caps._oMi_copied  # this pinocchio's layout is the checked one
    copied = RobotCapsules(MODEL)
    copied._oMi_all, copied._oMi_copied = np.zeros_like(copied._oMi_all), True
    rng = np.random.default_rng(5)
    obstacle = MovingObstacle(Sphere("ball", np.array([0.45, 0.1, 0.45]), 0.05))
    X = RobotCapsules.stacked(np.column_stack([rng.normal(size=7) for _ in range(3)]))
    for _ in range(5):
        q, dq = Q_READY + rng.normal(0.0, 0.3, 7), rng.normal(0.0, 0.5, 7)
        caps.update(q, dq)
        copied.update(q, dq)
        for j, oMi in enumerate(caps.data.oMi):
            assert caps._oMi_all[j, :9].tolist() == oMi.rotation.ravel(order="F").tolist()
            assert caps._oMi_all[j, 9:].tolist() == oMi.translation.tolist()
        expected = np.zeros_like(caps._oMi_all)
        _copy_placements(copied.data, expected)
        assert np.array_equal(copied._oMi_all, expected)
        bp = BarrierParameters()
        a = caps.barrier_rows((obstacle,), X, bp).copy()
        b = copied.barrier_rows((obstacle,), X, bp).copy()
        assert np.array_equal(a, b) and len(a) > 0
        # the numpy paths form their per-capsule placements from the same storage
        for i, cap_joint in enumerate(caps._cap_joint):
            assert np.array_equal(caps.segments()[i][1], copied.segments()[i][1])
            assert np.array_equal(caps._placements[i], caps.data.oMi[int(cap_joint)].homogeneous)

"""The one inverse-kinematics solver and rotation error (model package)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from pandahrc.model.dynamics import RobotModel
from pandahrc.model.inverse_kinematics import rotation_error, solve_pose, solve_redundant
from pandahrc.model.limits import PANDA_LIMITS, Q_READY

MODEL = RobotModel()
Q_GOAL = Q_READY + np.array([0.3, 0.2, -0.1, 0.25, 0.1, -0.2, 0.3])


def test_rotation_error_is_the_rotation_vector_from_current_to_desired() -> None:
    R = pin.exp3(np.array([0.1, -0.2, 0.3]))
    w = np.array([0.0, 0.0, 0.5])
    R_d = pin.exp3(w) @ R  # rotated by w in the base frame
    np.testing.assert_allclose(rotation_error(R, R_d), w, atol=1e-14)
    assert np.max(np.abs(rotation_error(R, R))) < 1e-15


def test_solve_pose_reaches_a_reachable_pose_and_says_so() -> None:
    p, R = MODEL.ee_pose(Q_GOAL)
    got = solve_pose(MODEL, p, R, Q_READY)
    assert got.converged and got.position_error < 1e-6 and got.orientation_error < 1e-5
    p_got, R_got = MODEL.ee_pose(got.q)
    assert np.linalg.norm(p_got - p) < 1e-6
    assert np.all(got.q >= PANDA_LIMITS.q_min + 0.1 - 1e-12) and np.all(
        got.q <= PANDA_LIMITS.q_max - 0.1 + 1e-12
    )


def test_an_unreachable_pose_is_not_converged() -> None:
    _, R = MODEL.ee_pose(Q_READY)
    got = solve_pose(MODEL, np.array([2.0, 0.0, 0.5]), R, Q_READY, iterations=50)
    assert not got.converged and got.position_error > 0.5


def test_redundant_choice_prefers_the_current_configuration() -> None:
    p, R = MODEL.ee_pose(Q_GOAL)
    near = solve_redundant(MODEL, p, R, Q_GOAL)
    assert near.converged and near.candidates >= 1
    assert np.max(np.abs(near.q - Q_GOAL)) < 0.05  # no elbow swing from where it is
    with pytest.raises(ValueError, match="prefer must be"):
        solve_redundant(MODEL, p, R, Q_GOAL, prefer="far")


def test_the_damped_projector_leaks_the_preference_into_the_task_and_bad_names_are_refused() -> None:
    p, R = MODEL.ee_pose(Q_GOAL)
    pref = Q_READY + 0.5
    exact = solve_pose(MODEL, p, R, Q_READY, pref, damping=0.05, stop=(0.0, 0.0), iterations=100)
    damped = solve_pose(
        MODEL, p, R, Q_READY, pref, damping=0.05, stop=(0.0, 0.0), iterations=100, projector="damped"
    )
    assert exact.position_error < 1e-9 < 1e-5 < damped.position_error
    with pytest.raises(ValueError, match="projector must be one of exact, damped"):
        solve_pose(MODEL, p, R, Q_READY, projector="pinv")

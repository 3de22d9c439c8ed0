"""The pinocchio model and the MuJoCo plant come from one description and must agree."""

import mujoco
import numpy as np
import pytest

from pandahrc.model import PANDA_LIMITS, RobotModel
from pandahrc.model.dynamics import Payload
from pandahrc.plant.scene import build_scene


@pytest.fixture(scope="module")
def both():
    scene = build_scene({"floor": False})
    return scene, mujoco.MjData(scene.model), RobotModel()


@pytest.mark.parametrize("seed", range(5))
def test_mass_gravity_coriolis_jacobian_match_mujoco(both, seed):
    scene, data, model = both
    rng = np.random.default_rng(seed)
    q = rng.uniform(PANDA_LIMITS.q_min, PANDA_LIMITS.q_max)
    dq = rng.normal(0.0, 1.0, size=7)
    data.qpos[:] = q
    data.qvel[:] = dq
    mujoco.mj_forward(scene.model, data)
    M = np.zeros((7, 7))
    mujoco.mj_fullM(scene.model, data, M)
    dyn = model.compute(q, dq, coriolis_matrix=True)
    np.testing.assert_allclose(dyn.M, M, atol=1e-10)  # includes the armature on both sides
    # MuJoCo's bias force is C dq + g
    np.testing.assert_allclose(dyn.coriolis + dyn.g, data.qfrc_bias, atol=1e-9)
    np.testing.assert_allclose(dyn.C @ dq, dyn.coriolis, atol=1e-9)
    data.qvel[:] = 0.0
    mujoco.mj_forward(scene.model, data)
    np.testing.assert_allclose(dyn.g, data.qfrc_bias, atol=1e-9)
    jp, jr = np.zeros((3, 7)), np.zeros((3, 7))
    mujoco.mj_jacSite(scene.model, data, jp, jr, scene.ee_site_id)
    np.testing.assert_allclose(dyn.J, np.vstack([jp, jr]), atol=1e-10)
    np.testing.assert_allclose(dyn.position, data.site_xpos[scene.ee_site_id], atol=1e-12)


def test_armature_is_in_the_inertia():
    model = RobotModel()
    q = np.zeros(7)
    q[3] = -1.5
    M = model.mass(q)
    model.model.armature[:] = 0.0
    M0 = pin_mass = model.mass(q)
    np.testing.assert_allclose(np.diag(M) - np.diag(pin_mass), 0.1, atol=1e-12)
    assert M0.shape == (7, 7)


def test_coriolis_matrix_makes_dM_minus_2C_skew():
    model = RobotModel()
    rng = np.random.default_rng(1)
    q = rng.uniform(PANDA_LIMITS.q_min, PANDA_LIMITS.q_max)
    dq = rng.normal(size=7)
    eps = 1e-6
    dM = (model.mass(q + eps * dq) - model.mass(q - eps * dq)) / (2 * eps)
    C = model.coriolis(q, dq)
    S = dM - 2 * C
    np.testing.assert_allclose(S, -S.T, atol=1e-6)


def test_payload_changes_gravity_only_for_the_model_that_has_it():
    q = np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.5, 0.8])
    g0 = RobotModel().gravity(q)
    g1 = RobotModel(payload=Payload(1.0)).gravity(q)
    assert np.linalg.norm(g1 - g0) > 0.5
    np.testing.assert_allclose(g1[6], g0[6], atol=0.2)

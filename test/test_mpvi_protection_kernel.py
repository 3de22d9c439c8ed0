"""The compiled moved centres of the protected capsules against their numpy version."""

import numpy as np

from pandahrc.geometry import Sphere
from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import Q_READY
from pandahrc.mpvi.protection import ProtectedPoints, mpvi_hand_geometry
from pandahrc.safety.protected import hand_geometry, tcp_sphere


def test_equals_numpy_on_random_poses_and_obstacles():
    model = RobotModel()
    rng = np.random.default_rng(5)
    for geometry in (mpvi_hand_geometry(model, 0.01), hand_geometry(model.description.urdf), tcp_sphere()):
        compiled, oracle = ProtectedPoints(geometry, model), ProtectedPoints(geometry, model, compiled=False)
        n = compiled.count
        for k in range(20):
            obstacles = tuple(
                Sphere(f"o{j}", rng.uniform([0.1, -0.5, 0.0], [0.7, 0.5, 0.8]), float(rng.uniform(0.0, 0.05)))
                for j in range(1 + k % 3)
            )
            np.testing.assert_array_equal(compiled.radii(obstacles), oracle.radii(obstacles))
            rho, rotation = model.ee_pose(Q_READY + rng.normal(0.0, 0.4, 7))
            got = compiled.centers(rho, rotation, np.zeros((n * len(obstacles), 3)))
            want = oracle.centers(rho, rotation, np.zeros((n * len(obstacles), 3)))
            np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-15)
            np.testing.assert_allclose(compiled.points, oracle.points, rtol=0.0, atol=1e-15)

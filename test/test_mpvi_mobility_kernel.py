"""The compiled W = J_t M^-1 J_t^T against numpy, and its refusal of an indefinite M."""

import numpy as np

from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import Q_READY
from pandahrc.mpvi.impedance_model import translational_mobility
from pandahrc.mpvi.mobility_kernel import translational_mobility_kernel


def test_equals_numpy_on_random_configurations():
    model = RobotModel()
    rng = np.random.default_rng(2)
    for _ in range(20):
        dyn = model.compute(Q_READY + rng.normal(0, 0.4, 7), np.zeros(7))
        Jt = dyn.J[:3]
        np.testing.assert_allclose(
            translational_mobility(dyn.M, dyn.J), Jt @ np.linalg.solve(dyn.M, Jt.T), rtol=1e-12, atol=1e-14
        )


def test_indefinite_inertia_is_refused_and_numpy_takes_over():
    dyn = RobotModel().compute(Q_READY, np.zeros(7))
    M = dyn.M.copy()
    M[0, 0] = -1.0
    assert not translational_mobility_kernel(M, dyn.J, np.empty((3, 3)))
    Jt = dyn.J[:3]
    np.testing.assert_allclose(translational_mobility(M, dyn.J), Jt @ np.linalg.solve(M, Jt.T), rtol=1e-12)

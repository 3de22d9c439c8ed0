"""cross3 against numpy's cross product."""

import numpy as np

from pandahrc.geometry.vectors import cross3


def test_cross3_equals_numpy_cross():
    rng = np.random.default_rng(0)
    for _ in range(100):
        a, b = rng.normal(size=3), rng.normal(size=3)
        np.testing.assert_allclose(cross3(a, b), np.cross(a, b), rtol=1e-15, atol=1e-15)
    np.testing.assert_array_equal(cross3([1, 0, 0], (0.0, 1.0, 0.0)), [0.0, 0.0, 1.0])

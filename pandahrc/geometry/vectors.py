"""3-vector cross product for the 1 kHz paths.

``np.cross`` goes through its generic n-dimensional path (axis normalisation, ``moveaxis``) and
costs ~15-20 us per call on 3-vectors here; the explicit formula costs ~1-2 us.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def cross3(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> np.ndarray:
    """``a x b`` for 3-vectors (same result as ``np.cross``)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])

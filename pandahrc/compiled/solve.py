"""numpy's ``np.linalg.solve`` inside compiled kernels, non-finite systems included.

numba's own ``np.linalg.solve`` calls LAPACK through scipy, whose OpenBLAS is another build than
the one numpy loads. Their LU factorisations agree on some CPUs and not on others (on an Intel
AVX-512 CPU, where OpenBLAS picks its SkylakeX kernels, about one in eight random 6x6 systems
differ in the last bits). So the kernels call the ``dgesv`` of the library numpy itself
loaded, found by its symbol and registered with LLVM under :data:`GESV_SYMBOL` (an external
function, so the kernels stay cacheable), and get numpy's bits on every CPU. With a numpy built on another
LAPACK (no ``scipy_openblas64`` in the process), :data:`NUMPY_GESV` is false and the kernels use
numba's ``np.linalg.solve``: the same routine, equal to numpy's where the two builds agree.
"""

from __future__ import annotations

import ctypes
from pathlib import Path
from typing import Any

import llvmlite.binding as llvm
import numba
import numpy as np
import numpy.linalg  # loads numpy's LAPACK into the process
from numba import types

GESV_SYMBOL = "pandahrc_numpy_dgesv"
"""The LLVM symbol the kernels call: numpy's ILP64 ``dgesv`` (Fortran calling convention)."""


def _numpy_dgesv_address() -> int | None:
    """Address of ``scipy_dgesv_64_`` in the OpenBLAS numpy loaded, or None if it has none."""
    try:
        maps = Path("/proc/self/maps").read_text()
    except OSError:
        return None
    paths = {line.split()[-1] for line in maps.splitlines() if "scipy_openblas64" in line}
    for path in sorted(paths):
        try:
            function = ctypes.CDLL(path).scipy_dgesv_64_
        except (OSError, AttributeError):
            continue
        return ctypes.cast(function, ctypes.c_void_p).value
    return None


_address = _numpy_dgesv_address()
NUMPY_GESV = _address is not None
"""True when the kernels solve with numpy's own LAPACK (see the module docstring)."""
if _address is not None:
    llvm.add_symbol(GESV_SYMBOL, _address)

_P = types.voidptr
_dgesv: Any = types.ExternalFunction(GESV_SYMBOL, types.void(_P, _P, _P, _P, _P, _P, _P, _P))


@numba.njit(cache=True)
def _solve_by_numpy_gesv(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``dgesv`` on copies, as ``np.linalg.solve`` calls it: ``A`` column-major, one right-hand
    side, leading dimensions ``n``; ``info > 0`` (an exactly zero pivot) is numpy's error."""
    n = b.shape[0]
    a = A.T.copy()  # C order of A^T is the column-major layout of A
    x = b.copy()
    dims = np.array([n, 1, max(n, 1)], dtype=np.int64)
    pivots = np.empty(n, dtype=np.int64)
    info = np.zeros(1, dtype=np.int64)
    _dgesv(
        dims[0:1].ctypes,
        dims[1:2].ctypes,
        a.ctypes,
        dims[2:3].ctypes,
        pivots.ctypes,
        x.ctypes,
        dims[2:3].ctypes,
        info.ctypes,
    )
    if info[0] > 0:
        raise np.linalg.LinAlgError("Singular matrix")
    return x


if NUMPY_GESV:

    @numba.njit(cache=True)
    def solve_like_numpy(A: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``A^-1 b`` by numpy's own LAPACK ``gesv`` (``np.linalg.solve``'s bits) for a finite
        system; all NaN when ``A`` or ``b`` holds a NaN or inf, as numpy's LU propagates them. A
        singular ``A`` raises ``LinAlgError`` like numpy."""
        if np.isfinite(A).all() and np.isfinite(b).all():
            return _solve_by_numpy_gesv(A, b)
        return np.full(b.shape[0], np.nan)

else:

    @numba.njit(cache=True)
    def solve_like_numpy(A: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``A^-1 b`` by numba's LAPACK ``gesv`` (scipy's build) for a finite system; all NaN
        when ``A`` or ``b`` holds a NaN or inf (numba's ``solve`` raises there instead). A
        singular ``A`` raises ``LinAlgError`` like numpy."""
        if np.isfinite(A).all() and np.isfinite(b).all():
            return np.linalg.solve(A, b)
        return np.full(b.shape[0], np.nan)

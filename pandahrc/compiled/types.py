"""numba array types of the compiled kernels' explicit signatures.

Inputs are declared read-only with any layout (``'A'``), so C- or Fortran-ordered, strided,
broadcast or read-only arrays are all accepted by the one compiled version, which is compiled
(or loaded from the on-disk cache) when the kernel's module is imported, never in a control
cycle. Outputs are writable arrays of any layout. The ``C`` inputs are C-contiguous: a kernel
that multiplies them with ``np.dot`` calls the same BLAS routine numpy's ``@`` does (in scipy's
OpenBLAS build, whose small products are numpy's to the last bit on every CPU the tests ran on;
linear solves go to numpy's own library, :mod:`pandahrc.compiled.solve`).
"""

from __future__ import annotations

from numba import types

F8 = types.float64
I8 = types.int64
BOOL = types.boolean
IN1, IN2, IN3 = (types.Array(F8, n, "A", readonly=True) for n in (1, 2, 3))
INT_IN1 = types.Array(I8, 1, "A", readonly=True)
INT32_IN1 = types.Array(types.int32, 1, "A", readonly=True)
CIN1, CIN2 = (types.Array(F8, n, "C", readonly=True) for n in (1, 2))
OUT1, OUT2, OUT3 = (types.Array(F8, n, "A") for n in (1, 2, 3))

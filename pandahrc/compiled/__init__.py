"""Support of the numba-compiled kernels: their array types and the small dense linear algebra
they share (the kernels themselves live next to the numpy code they replace)."""

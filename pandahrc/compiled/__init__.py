"""Support of the numba-compiled kernels: their array types and the small dense linear algebra
they share (the kernels themselves live next to the numpy code they replace).

Every kernel module imports this package before it defines its kernels, so its first import
checks the kernels' on-disk caches against their sources
(:func:`~pandahrc.compiled.kernel_cache.check_kernel_caches`): numba alone would keep a kernel
compiled with another module's old code.
"""

from pandahrc.compiled.kernel_cache import check_kernel_caches

check_kernel_caches()

"""One OpenBLAS kernel family on every x86-64 CPU, so lockstep digests agree across machines.

numpy's and scipy's OpenBLAS pick their kernels by the CPU when they load: Haswell's on an AMD
EPYC, SkylakeX's (AVX-512) on an Intel Xeon. The two families sum small products and LU
factorisations in different orders, so left to choose, the same seed gives another joint-state
stream, bit for bit, on an Intel machine than on an AMD one. :func:`pin_openblas_kernels` sets
``OPENBLAS_CORETYPE=Haswell`` (what OpenBLAS reads when it loads) on a CPU that runs those
kernels (AVX2 and FMA), before numpy is imported; the node processes inherit it. It leaves
alone a ``OPENBLAS_CORETYPE`` the user set, a CPU without AVX2, and a process that imported
numpy before ``pandahrc`` (its OpenBLAS has chosen already, and scipy's, loaded later, must
choose the same). On an Intel AVX-512 CPU the pin gives up AVX-512 kernels on matrices of at
most a few dozen rows; on an AMD EPYC, Haswell's are what OpenBLAS picks anyway.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

CORETYPE = "Haswell"
"""OpenBLAS's kernel family pinned on x86-64 CPUs with AVX2 and FMA."""


def _cpu_runs_haswell_kernels() -> bool:
    """True on an x86-64 CPU whose flags (``/proc/cpuinfo``) include AVX2 and FMA."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return False
    for line in text.splitlines():
        if line.startswith("flags"):
            flags = set(line.partition(":")[2].split())
            return {"avx2", "fma"} <= flags
    return False


def pin_openblas_kernels() -> str | None:
    """Set ``OPENBLAS_CORETYPE`` to :data:`CORETYPE` where it takes effect and is safe; return
    the kernel family in force by the environment (None: OpenBLAS chooses by the CPU)."""
    if "OPENBLAS_CORETYPE" in os.environ:
        return os.environ["OPENBLAS_CORETYPE"]
    if "numpy" in sys.modules or not _cpu_runs_haswell_kernels():
        return None
    os.environ["OPENBLAS_CORETYPE"] = CORETYPE
    return CORETYPE

"""OpenBLAS's kernel family is pinned before numpy loads, where that is safe and the user did not choose."""

from __future__ import annotations

import os
import subprocess
import sys

from pandahrc.reproducible_blas import CORETYPE, _cpu_runs_haswell_kernels


def _coretype_in_child(code: str, **env: str) -> str:
    base = {k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"}
    out = subprocess.run(
        [sys.executable, "-c", code + "\nimport os; print(os.environ.get('OPENBLAS_CORETYPE'))"],
        env={**base, **env},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0, out.stderr
    return out.stdout.split()[-1]


def test_importing_pandahrc_first_pins_the_kernels_on_a_cpu_with_avx2_and_fma():
    want = CORETYPE if _cpu_runs_haswell_kernels() else "None"
    assert _coretype_in_child("import pandahrc") == want


def test_a_coretype_the_user_set_is_kept():
    assert _coretype_in_child("import pandahrc", OPENBLAS_CORETYPE="Sandybridge") == "Sandybridge"


def test_after_numpy_was_imported_nothing_is_pinned():
    assert _coretype_in_child("import numpy\nimport pandahrc") == "None"


def test_this_test_run_has_the_pin_its_entry_points_get():
    if _cpu_runs_haswell_kernels():
        assert os.environ.get("OPENBLAS_CORETYPE") == CORETYPE

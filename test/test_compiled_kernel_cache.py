"""The kernels' numba caches are deleted when a numba module changes, and only then."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from pandahrc.compiled.kernel_cache import (
    cache_directories,
    check_kernel_caches,
    delete_caches,
    numba_sources,
)

CALLER = """
import numba
from kpkg.callee import f

@numba.njit(cache=True)
def g(x):
    return f(x) * 2
"""


def _callee(step: int) -> str:
    return f"import numba\n\n@numba.njit(cache=True)\ndef f(x):\n    return x + {step}\n"


def _package(root: Path) -> Path:
    pkg = root / "kpkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "caller.py").write_text(CALLER)
    (pkg / "callee.py").write_text(_callee(1))
    (pkg / "plain.py").write_text("X = 1\n")
    return pkg


def _edit(path: Path, text: str) -> None:
    before = path.stat().st_mtime_ns
    path.write_text(text)
    os.utime(path, ns=(before + 10**9, before + 10**9))  # a later mtime, as an editor's save


def _g_of_1(root: Path, record: Path, check: bool) -> int:
    """``g(1)`` in a fresh process (numba loads its caches), after the check if ``check``."""
    code = textwrap.dedent(
        f"""
        import sys
        from pathlib import Path
        sys.path.insert(0, {str(root)!r})
        from pandahrc.compiled.kernel_cache import check_kernel_caches
        if {check}:
            check_kernel_caches(Path({str(root / "kpkg")!r}), Path({str(record)!r}))
        from kpkg.caller import g
        print(g(1))
        """
    )
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    return int(out.stdout.strip())


def test_a_changed_callee_module_recompiles_its_callers_which_numba_alone_does_not(tmp_path: Path) -> None:
    for check in (False, True):
        root = tmp_path / f"check_{check}"
        root.mkdir()
        pkg = _package(root)
        record = root / "record.json"
        assert _g_of_1(root, record, check) == 4  # (1 + 1) * 2, compiled and cached
        _edit(pkg / "callee.py", _callee(2))
        # numba alone keeps the caller's cache, with the old callee compiled into it
        assert _g_of_1(root, record, check) == (6 if check else 4)


def test_only_a_numba_modules_change_deletes_the_caches(tmp_path: Path) -> None:
    pkg = _package(tmp_path)
    record = tmp_path / "record.json"
    assert numba_sources(pkg) == [pkg / "callee.py", pkg / "caller.py"]
    assert check_kernel_caches(pkg, record) == 0  # the first check: nothing cached yet
    cache = pkg / "__pycache__"
    cache.mkdir()
    files = [cache / "caller.g-5.py311.nbi", cache / "caller.g-5.py311.1.nbc", cache / "callee.f-3.py311.nbi"]
    for f in files:
        f.write_bytes(b"cache")
    other = cache / "plain.cpython-311.pyc"
    other.write_bytes(b"bytecode")

    _edit(pkg / "plain.py", "X = 2\n")  # no numba in it
    assert check_kernel_caches(pkg, record) == 0
    os.utime(pkg / "caller.py")  # touched, the same text
    assert check_kernel_caches(pkg, record) == 0
    assert all(f.exists() for f in files)

    _edit(pkg / "callee.py", _callee(3))
    assert check_kernel_caches(pkg, record) == 3
    assert not any(f.exists() for f in files) and other.exists()
    assert check_kernel_caches(pkg, record) == 0  # recorded: no second deletion


def test_an_unreadable_record_is_checked_again_from_the_sources(tmp_path: Path) -> None:
    pkg = _package(tmp_path)
    record = tmp_path / "record.json"
    record.write_text("{not json")
    cache = pkg / "__pycache__"
    cache.mkdir()
    (cache / "callee.f-3.py311.nbi").write_bytes(b"cache")
    assert check_kernel_caches(pkg, record) == 1  # unknown history: the caches cannot be trusted
    assert check_kernel_caches(pkg, record) == 0


def test_caches_under_numba_cache_dir_are_deleted_too(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from numba.core import config

    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path / "numba_cache"), raising=False)
    pkg = _package(tmp_path)
    dirs = cache_directories(pkg / "callee.py")
    assert dirs[0] == pkg / "__pycache__"
    assert dirs[1].parent == tmp_path / "numba_cache" and dirs[1].name.startswith("kpkg_")
    dirs[1].mkdir(parents=True)
    (dirs[1] / "callee.f-3.py311.nbi").write_bytes(b"cache")
    (dirs[1] / "caller.g-5.py311.nbi").write_bytes(b"not this module's")
    assert delete_caches([pkg / "callee.py"]) == 1
    assert not (dirs[1] / "callee.f-3.py311.nbi").exists() and (dirs[1] / "caller.g-5.py311.nbi").exists()

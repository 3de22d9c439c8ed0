"""numba's on-disk caches of the package's kernels, kept consistent with the sources they came from.

numba (``cache=True``) checks a cached kernel against its own source file only: a kernel that
calls a kernel of another module has the callee's code compiled into it, and keeps the old code
when only the callee's module changes. :func:`check_kernel_caches`, run when
:mod:`pandahrc.compiled` is first imported (before any kernel module defines its kernels),
compares every module that uses numba with what it was when the caches were last checked and,
when any of them differs, deletes the cache files of all of them: each kernel compiles again on
its first call and writes a new cache.

The check costs a ``stat`` per numba module when nothing changed; the record is
``kernel_sources.json`` in this package's ``__pycache__``. Where that cannot be written (a
read-only installation, whose sources do not change either) the check does nothing.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent
"""The ``pandahrc`` package directory."""

RECORD = Path(__file__).resolve().parent / "__pycache__" / "kernel_sources.json"
"""What the numba modules were when the caches were last checked."""

_NUMBA_IMPORTS = (b"import numba", b"from numba")


def numba_sources(package: Path) -> list[Path]:
    """Every module under ``package`` that imports numba, sorted."""
    out = []
    for path in sorted(package.rglob("*.py")):
        with contextlib.suppress(OSError):
            text = path.read_bytes()
            if any(marker in text for marker in _NUMBA_IMPORTS):
                out.append(path)
    return out


def _stat(path: Path) -> list[int] | None:
    try:
        st = path.stat()
    except OSError:
        return None
    return [st.st_mtime_ns, st.st_size]


def _digest(package: Path, sources: list[Path]) -> str:
    h = hashlib.sha256()
    for path in sources:
        h.update(str(path.relative_to(package)).encode() + b"\0")
        h.update(path.read_bytes() + b"\0")
    return h.hexdigest()


def cache_directories(source: Path) -> list[Path]:
    """Where numba may keep the caches of ``source``'s kernels: ``__pycache__`` beside it, and
    numba's ``NUMBA_CACHE_DIR`` or user-wide directory for it (numba's own locators' paths)."""
    dirs = [source.parent / "__pycache__"]
    try:
        from numba.core import config
        from numba.core.caching import UserWideCacheLocator, _CacheLocator
    except ImportError:  # another numba: its in-tree caches only
        return dirs
    subpath = _CacheLocator.get_suitable_cache_subpath(str(source))
    user_dir = getattr(config, "CACHE_DIR", "")  # NUMBA_CACHE_DIR
    if user_dir:
        dirs.append(Path(user_dir) / subpath)
    with contextlib.suppress(Exception):  # numba's fallback where the package is read-only
        dirs.append(Path(UserWideCacheLocator(_any_function, str(source)).get_cache_path()))
    return dirs


def _any_function() -> None:
    """A function for numba's locator to read a line number from (the directory ignores it)."""


def delete_caches(sources: list[Path]) -> int:
    """Delete every numba cache file (``.nbi`` index, ``.nbc`` code) of ``sources``' kernels;
    the number deleted."""
    deleted = 0
    for source in sources:
        for directory in cache_directories(source):
            for path in directory.glob(f"{source.stem}.*.nb[ic]"):
                with contextlib.suppress(OSError):
                    path.unlink()
                    deleted += 1
    return deleted


def check_kernel_caches(package: Path = PACKAGE, record: Path = RECORD) -> int:
    """Delete the kernels' caches when a numba module under ``package`` changed since the last
    check recorded in ``record`` (see the module docstring); the number of cache files deleted."""
    try:
        previous = json.loads(record.read_text())
        files = previous["files"]
        if all(_stat(package / name) == stamp for name, stamp in files.items()):
            return 0  # no numba module touched since the last check
        previous_digest = previous["digest"]
    except (OSError, ValueError, KeyError, TypeError):
        previous_digest = None
    sources = numba_sources(package)
    try:
        digest = _digest(package, sources)
    except OSError:
        return 0
    deleted = 0
    if digest != previous_digest:
        deleted = delete_caches(sources)
    files = {str(p.relative_to(package)): _stat(p) for p in sources}
    with contextlib.suppress(OSError):
        record.parent.mkdir(parents=True, exist_ok=True)
        tmp = record.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps({"digest": digest, "files": files}))
        tmp.replace(record)  # atomic: another process reads the old record or this one
    return deleted

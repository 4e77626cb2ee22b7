"""numba's on-disk caches of a package, dropped when any of the package's sources changed.

numba keys a compiled function's cache on its own source file's time and size only, so a kernel
that calls (and compiles in) a function of another file keeps the old copy when only that other
file changes: after an edit, or an update of an existing checkout, it would give the old numbers
without a word (seen here: ``catenary_fmu.kernels.step`` kept an old ``blocksolve`` solve). The
packages with kernels call :func:`drop_stale_caches` first thing: a digest of all their sources
is kept beside the caches, and where it differs every cache file of the package is deleted, so
numba compiles anew (once) from the sources as they are.

An FMU's bundle is content-addressed and never changes: ``pantocat.fmubuild`` ships the digest
with the compiled kernels, so an extracted FMU keeps them. Where the package's folder cannot be
written numba caches elsewhere (its user-wide folder), which this does not reach.

>>> import pathlib, tempfile
>>> package = pathlib.Path(tempfile.mkdtemp())
>>> (package / "__pycache__").mkdir()
>>> (package / "a.py").write_text("X = 1")
5
>>> drop_stale_caches(package)                       # no digest yet: whatever is there may be stale
True
>>> (package / "__pycache__" / "a.f-1.py311.nbi").write_bytes(b"compiled")
8
>>> drop_stale_caches(package)                       # the sources are those the caches came from
False
>>> (package / "a.py").write_text("X = 2")
5
>>> drop_stale_caches(package), sorted(p.name for p in (package / "__pycache__").iterdir())
(True, ['numba-sources.sha256'])
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

DIGEST_FILE = "numba-sources.sha256"
CACHE_SUFFIXES = (".nbi", ".nbc")


def sources_digest(package_dir: Path) -> str:
    """SHA-256 of the package's Python sources (their paths inside it and their bytes)."""
    digest = hashlib.sha256()
    for path in sorted(Path(package_dir).rglob("*.py")):
        digest.update(path.relative_to(package_dir).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


def drop_stale_caches(package_dir: str | Path) -> bool:
    """Delete the package's numba cache files unless they were written from its current sources;
    True if they were deleted (or there was no digest to tell)."""
    package_dir = Path(package_dir)
    digest_path = package_dir / "__pycache__" / DIGEST_FILE
    current = sources_digest(package_dir)
    try:
        if digest_path.read_text().strip() == current:
            return False
    except OSError:
        pass
    try:
        for path in package_dir.rglob("__pycache__/*"):
            if path.suffix in CACHE_SUFFIXES:
                path.unlink(missing_ok=True)
        digest_path.parent.mkdir(exist_ok=True)
        partial = digest_path.with_name(f".{DIGEST_FILE}.{os.getpid()}")
        partial.write_text(current + "\n")
        os.replace(partial, digest_path)
    except OSError:  # a folder this process may not change: numba caches in its user-wide folder
        pass
    return True

"""numba's on-disk caches of a package's kernels, keyed by all of the package's sources.

numba keys a compiled function's cache on its own source file only, so a kernel that calls (and
compiles in) a function of another file keeps the old copy when only that other file changes:
after an edit, or an update of an existing checkout, it would give the old numbers without a
word (seen here: ``catenary_fmu.kernels.step`` kept an old ``blocksolve`` solve). A package with
kernels calls :func:`key_caches_by_package` first thing: from then on the stamp numba keeps in
the cache index of each of its functions also holds a digest of all the package's sources, taken
when the package is imported (the sources this process compiles from). A cache written from other
sources no longer matches, and numba compiles anew and overwrites it. Nothing is deleted, so no
process removes what another is loading, and a process that keeps running on old sources writes
caches that only processes on the same old sources will take. Where the caches go (beside the
sources, ``NUMBA_CACHE_DIR``, numba's user-wide folder) stays numba's choice. An FMU's bundle
holds the sources its shipped kernels were compiled from, so they load wherever it is extracted.

>>> import pathlib, tempfile
>>> package = pathlib.Path(tempfile.mkdtemp())
>>> _ = (package / "a.py").write_text("X = 1")
>>> before = sources_digest(package)
>>> _ = (package / "a.py").write_text("X = 2")
>>> sources_digest(package) == before
False
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

from numba.core import caching

# The FMI slave scripts of a package (its fmu/ folder) hold no kernels and are not bundled with it.
NOT_COMPILED = ("fmu",)

_DIGESTS: dict[str, str] = {}   # package folder (with a trailing separator) -> its sources' digest
# The class whose list of locators numba tries in turn (CacheImpl in recent numba, _CacheImpl in older).
_CACHE_IMPL = getattr(caching, "CacheImpl", None) or caching._CacheImpl


def sources_digest(package_dir: str | Path) -> str:
    """SHA-256 of the package's Python sources (their paths inside it and their bytes; a file that
    cannot be read, such as an editor's dangling lock link, counts by its name alone)."""
    package_dir = Path(package_dir)
    digest = hashlib.sha256()
    for path in sorted(package_dir.rglob("*.py")):
        relative = path.relative_to(package_dir)
        if relative.parts[0] in NOT_COMPILED:
            continue
        digest.update(relative.as_posix().encode() + b"\0")
        try:
            digest.update(path.read_bytes())
        except OSError:
            pass
        digest.update(b"\0")
    return digest.hexdigest()


def key_caches_by_package(package_dir: str | Path) -> None:
    """Key the numba caches of every function defined under ``package_dir`` by the digest of the
    package's sources as they are now (call it before the package's kernels are imported)."""
    folder = os.path.join(os.path.abspath(package_dir), "")
    _DIGESTS[folder] = sources_digest(folder)
    if PackageDigestLocator not in _CACHE_IMPL._locator_classes:
        _CACHE_IMPL._locator_classes.insert(0, PackageDigestLocator)


class PackageDigestLocator(caching._CacheLocator):
    """numba's own locator for a function of a keyed package, its source stamp joined by the
    package's digest (numba compares the stamp stored in a cache index with this one)."""

    def __init__(self, base: caching._CacheLocator, digest: str):
        self._base, self._digest = base, digest
        self._py_file = base._py_file   # (numba's messages name it)

    @classmethod
    def from_function(cls, py_func, py_file):
        path = os.path.abspath(py_file)
        folder = next((f for f in _DIGESTS if path.startswith(f)), None)
        if folder is None:
            return None
        for other in _CACHE_IMPL._locator_classes:
            base = None if other is cls else other.from_function(py_func, py_file)
            if base is not None:
                return cls(base, _DIGESTS[folder])
        return None

    def ensure_cache_path(self):
        self._base.ensure_cache_path()

    def get_cache_path(self):
        return self._base.get_cache_path()

    def get_source_stamp(self):
        return self._base.get_source_stamp(), self._digest

    def get_disambiguator(self):
        return self._base.get_disambiguator()

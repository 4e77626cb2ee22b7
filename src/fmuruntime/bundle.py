"""An FMU's bundled model code, imported as a package of its own; the pythonfmu it runs on.

- **Bundled, isolated model code** (:class:`Bundle`). An FMU carries its model
  packages (``catenary_fmu`` + ``modelkit``, ``pantograph_fmu`` + ``modelkit``) in
  ``resources/python-bundle``. pythonfmu runs every FMU in the host's interpreter, so
  two FMUs, or an FMU and an installed pantocat of another version, would otherwise
  share ``sys.modules`` (pythonfmu issue #228). The bundle's folder is the search path
  of a package of its own, ``_pantocat_bundle_<id>`` (``<id>`` a digest of the bundled
  files, so two builds of one FMU never mix either), and its modules live only under
  that name: ``_pantocat_bundle_<id>.catenary_fmu.dynamics`` is their ``__name__``, so
  whatever records a module by name (numba's cache) finds it again in the next process.
- **A persistent copy for numba's cache.** The catenary's kernels are compiled by
  numba (about 10 s) and cached next to their source. An FMU is extracted to a new
  temporary folder on every load, where the cache would be lost; so the bundle is
  copied once (verified against its manifest) to
  ``$PANTOCAT_FMU_CACHE`` or ``~/.cache/pantocat/fmu-bundles/<id>`` and imported from
  there. ``PANTOCAT_FMU_CACHE=off`` imports it in place instead. numba keys its
  cache by its own version, the Python version and the processor, and rebuilds it
  where any of them differs.
- **pythonfmu itself, isolated** (:func:`pythonfmu_for`). pythonfmu's native side puts
  the FMU's ``resources`` folder first on ``sys.path`` (and leaves it there), where the
  builder's copy of pythonfmu (without its binaries) would then shadow the host's: a
  host that imports ``pythonfmu`` after loading the FMU builds FMUs without
  binaries. The slave drops that path again and, unless the host already imported
  pythonfmu, uses the FMU's copy under a unique name.

Only the standard library is imported here: the slave script's loader imports this
module from its FMU's bundle before anything else (``pantocat.fmubuild`` writes that
loader into the script).
"""
from __future__ import annotations

import hashlib
import importlib
import importlib.util
import json
import os
import shutil
import sys
import tempfile
import traceback
from pathlib import Path
from types import ModuleType
from typing import Any

from modelkit.errors import ModelError

BUNDLE_DIR = "python-bundle"
BUNDLE_INFO = "BUNDLE.json"
CACHE_ENV = "PANTOCAT_FMU_CACHE"
# The modification time every bundled source file carries (2000-01-01), set when the FMU is built
# and again wherever the bundle is unpacked: numba's cache records its source's time and size,
# so the kernels the build compiled and shipped load wherever the FMU is extracted.
SOURCE_MTIME_NS = 946_684_800 * 10**9


class BundleError(ModelError):
    """The FMU's bundled model code cannot be found, verified or imported."""


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _verified(root: Path, manifest: dict[str, str]) -> bool:
    try:
        return all(_sha256(root / rel) == digest for rel, digest in manifest.items())
    except OSError:
        return False


def _cache_root() -> Path | None:
    setting = os.environ.get(CACHE_ENV)
    if setting is not None and setting.strip().lower() in ("", "0", "off", "no", "none", "false"):
        return None
    if setting:
        return Path(setting).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "pantocat" / "fmu-bundles"


def stamp_sources(root: Path, info: dict) -> None:
    """Give the bundle's files in ``root`` the modification time the build gave them (where
    that is allowed: a folder the process may not change keeps its times, and numba compiles)."""
    for rel in info["manifest"]:
        path = root / rel
        try:
            if path.stat().st_mtime_ns != SOURCE_MTIME_NS:
                os.utime(path, ns=(SOURCE_MTIME_NS, SOURCE_MTIME_NS))
        except OSError:
            pass


def _persistent_copy(source: Path, info: dict) -> Path | None:
    """A verified copy of the bundle in the user's cache folder (made once), or None."""
    cache = _cache_root()
    if cache is None:
        return None
    target = cache / info["id"]
    try:
        if _verified(target, info["manifest"]):
            return target
        cache.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{info['id']}-", dir=cache))
        try:
            # (numba's cache files come along: the build compiled them; Python's own are rebuilt)
            shutil.copytree(source, staging, dirs_exist_ok=True, ignore=shutil.ignore_patterns("*.pyc"))
            stamp_sources(staging, info)
            try:
                os.rename(staging, target)
            except OSError:  # another process was faster, or a stale copy is in the way
                pass
        finally:
            shutil.rmtree(staging, ignore_errors=True)
        return target if _verified(target, info["manifest"]) else None
    except OSError:
        return None


class Bundle:
    """The model packages of one FMU build, imported as subpackages of one unique package.

    The bundle's folder is the search path of a package of its own, ``_pantocat_bundle_<id>``
    (``<id>`` a digest of the bundled files), so that ``catenary_fmu.dynamics`` of the bundle is
    the module ``_pantocat_bundle_<id>.catenary_fmu.dynamics`` -- its ``__name__`` too. Nothing
    of the host's ``sys.modules`` is touched, and every name a module records (numba's on-disk
    cache records the module of each compiled function and imports it again when it loads the
    cache) can be imported again in any later process that opens the same bundle. The bundled
    sources import each other relatively (``pantocat.fmubuild`` rewrites their absolute imports of
    the bundled packages when it stages them).

    One ``Bundle`` per bundle id and process: a second instance (or a second extraction) of the
    same FMU reuses the modules, and numba's compiled code.
    """

    _open: dict[str, "Bundle"] = {}

    def __init__(self, root: Path, info: dict, package: str):
        self.info, self.package = info, package
        self.id: str = info["id"]
        parent = sys.modules.get(package)
        if parent is None:
            parent = sys.modules[package] = ModuleType(package, f"FMU bundle {self.id}")
            parent.__path__ = [str(root)]
        # else the slave script's loader made it, at the folder the FMU was extracted to
        self.root = Path(parent.__path__[0])
        self.move_to(Path(root))

    @classmethod
    def open(cls, resources: str | os.PathLike, persistent: bool = True) -> "Bundle":
        """The bundle in ``resources``; imported once per process and bundle id."""
        source = Path(resources) / BUNDLE_DIR
        try:
            info = json.loads((source / BUNDLE_INFO).read_text(encoding="utf-8"))
        except (OSError, ValueError) as err:
            raise BundleError(f"no readable {BUNDLE_DIR}/{BUNDLE_INFO} in the FMU's resources {resources}: "
                              f"{err}") from None
        bundle = cls._open.get(info["id"])
        if bundle is None:
            root = (_persistent_copy(source, info) if persistent else None) or source
            if root == source:
                stamp_sources(source, info)
            bundle = cls._open[info["id"]] = cls(root, info, f"_pantocat_bundle_{info['id']}")
        elif not bundle.root.is_dir():
            # A folder imported in place (an extraction) was deleted: the modules in memory stay
            # valid, and the ones not imported yet come from the same files in the new folder.
            bundle.move_to((_persistent_copy(source, info) if persistent else None) or source)
        return bundle

    def move_to(self, root: Path) -> None:
        """Look for the bundle's modules and data files in ``root`` from now on (same bundle id):
        the modules imported already stay as they are."""
        old, self.root = str(self.root), Path(root)
        prefix = self.package + "."
        for name, module in list(sys.modules.items()):
            if (name == self.package or name.startswith(prefix)) and hasattr(module, "__path__"):
                module.__path__[:] = [str(self.root) + entry[len(old):] if entry.startswith(old) else entry
                                      for entry in module.__path__]

    def discard_damaged_compile_cache(self, err: BaseException) -> bool:
        """If ``err`` arose while numba loaded its on-disk cache, delete the bundle's cache files.

        numba writes its cache atomically, but a file damaged on disk (or by hand) makes every
        later load fail. Returns whether ``err`` was such a failure (and files were deleted):
        the caller repeats the call, and numba compiles and writes the cache anew.
        """
        frames = traceback.extract_tb(err.__traceback__)
        if not any(Path(f.filename).parts[-3:] == ("numba", "core", "caching.py") for f in frames):
            return False
        damaged = [path for pattern in ("*.nbi", "*.nbc") for path in self.root.rglob(f"__pycache__/{pattern}")]
        for path in damaged:
            path.unlink(missing_ok=True)
        return bool(damaged)

    def require(self) -> None:
        """Import the third-party packages the model needs, with a message that says what is missing."""
        for name in self.info.get("requires", ()):
            try:
                importlib.import_module(name)
            except ImportError as err:
                raise BundleError(f"the model needs the Python package '{name.partition('.')[0]}' in the host's "
                                  f"interpreter (see resources/requirements.txt of the FMU): {err}") from None

    def import_module(self, name: str) -> ModuleType:
        """``name`` (e.g. ``catenary_fmu.dynamics``) from this bundle, never from the host."""
        full = f"{self.package}.{name}"
        module = sys.modules.get(full)
        if module is not None:
            return module
        self.require()
        module = importlib.import_module(full)
        where = getattr(module, "__file__", None)
        if where is None or not Path(where).resolve().is_relative_to(self.root.resolve()):
            raise BundleError(f"bundle isolation failed: '{name}' was imported from {where}, not from {self.root}")
        return module


def import_injected(name: str, **names: Any) -> ModuleType:
    """Import the module ``name`` (once) with ``names`` in its namespace before its code runs."""
    module = sys.modules.get(name)
    if module is None:
        spec = importlib.util.find_spec(name)
        if spec is None:
            raise BundleError(f"module '{name}' not found")
        module = importlib.util.module_from_spec(spec)
        module.__dict__.update(names)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]
            raise
    return module


def forget_resources_path(resources: str | os.PathLike) -> None:
    """Take the FMU's ``resources`` folder off ``sys.path``, where the native side puts it at every
    instantiation (not only the first, which imports the slave script), so that the host's
    ``import pythonfmu`` is never answered by the FMU's copy."""
    resources = Path(resources).resolve()
    for entry in [e for e in sys.path if e and Path(e).resolve() == resources]:
        sys.path.remove(entry)


def pythonfmu_for(resources: str | os.PathLike, bundle_id: str) -> ModuleType:
    """The pythonfmu a slave script in ``resources`` builds on, leaving the host's ``sys.path`` as it was.

    In an FMU (``resources/slavemodule.txt`` exists) the native side has put ``resources`` first on
    ``sys.path``; it is removed again. The host's pythonfmu is used if the host imported one (pythonfmu's
    builder checks ``isinstance`` against its own classes); otherwise the FMU's own copy, imported as
    ``_pantocat_pythonfmu_<id>`` so that ``import pythonfmu`` in the host is not answered by it.
    """
    resources = Path(resources).resolve()
    in_fmu = (resources / "slavemodule.txt").is_file()
    if in_fmu:
        forget_resources_path(resources)
    if "pythonfmu" in sys.modules:
        return sys.modules["pythonfmu"]
    if not (in_fmu and (resources / "pythonfmu" / "__init__.py").is_file()):
        return importlib.import_module("pythonfmu")
    key = f"pythonfmu-{bundle_id}"
    bundle = Bundle._open.get(key)
    if bundle is None:
        bundle = Bundle._open[key] = Bundle(resources, {"id": key}, f"_pantocat_pythonfmu_{bundle_id}")
    bundle.import_module("pythonfmu.enums")
    return bundle.import_module("pythonfmu")

"""FMI 2.0 co-simulation slaves of the pantocat models on pythonfmu: the shared glue.

The physics stays plain numpy code in the model packages; a slave only maps FMI
variables onto it. This module gives every slave the same services (the FMU's linux64
binary, ``pantocat/native/fmi2_loader.c``, loads Python in a C host and makes the
process exit clean in every host):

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
- **Errors that reach the host as a status, not a crash** (:meth:`BundledSlave._guard`).
  Every entry point the native wrapper calls logs the reason of a failure
  (status error, category ``logStatusError``) and re-raises. pythonfmu 0.7.0 turns
  any Python exception into ``fmi2Fatal`` (there is no way to return ``fmi2Error``
  from Python) and its ``handle_py_exception`` releases the wrapper's references to
  the instance, its class and its log queue although the destructor releases them
  again: the host segfaults later in the garbage collector. A guarded failure first
  adds the one reference each that the wrapper will take too many.
- **FMU state** that is the *whole* internal state, as plain values and numpy
  arrays, with a byte (de)serialisation that never raises inside the wrapper's
  static calls.

- **pythonfmu itself, isolated** (:func:`pythonfmu_for`). pythonfmu's native side puts
  the FMU's ``resources`` folder first on ``sys.path`` (and leaves it there), where the
  builder's copy of pythonfmu (without its binaries) would then shadow the host's: a
  host that imports ``pythonfmu`` after loading the FMU builds FMUs without
  binaries. The slave drops that path again and, unless the host already imported
  pythonfmu, uses the FMU's copy under a unique name.

Only the standard library is imported at module level: the slave script loads this
file by path, then asks :func:`pythonfmu_for` and :func:`slave_base` for its base class.
"""
from __future__ import annotations

import ctypes
import dataclasses
import hashlib
import importlib
import importlib.machinery
import io
import json
import math
import os
import shutil
import sys
import tempfile
import traceback
from collections import OrderedDict
from pathlib import Path
from types import ModuleType
from typing import Any, Callable, Iterable


BUNDLE_DIR = "python-bundle"
BUNDLE_INFO = "BUNDLE.json"
CACHE_ENV = "PANTOCAT_FMU_CACHE"

# -- units ------------------------------------------------------------------------------------------
# Unit from the suffix of a name (the parameter files' convention); longest suffix first.
_UNIT_SUFFIXES = (
    ("_kg_per_m", "kg/m"), ("_Ns_per_m", "N.s/m"), ("_N_per_m", "N/m"), ("_m_per_s", "m/s"),
    ("_per_s", "1/s"), ("_Nm2", "N.m2"), ("_kmh", "km/h"), ("_rad", "rad"), ("_kg", "kg"),
    ("_N", "N"), ("_m", "m"), ("_s", "s"),
)
# FMI 2.0 UnitDefinitions: SI base-unit exponents (and factor) of every unit used.
UNIT_DEFINITIONS = {
    "N": {"kg": 1, "m": 1, "s": -2},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "km/h": {"m": 1, "s": -1, "factor": 1 / 3.6},
    "kg": {"kg": 1},
    "kg/m": {"kg": 1, "m": -1},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m2": {"kg": 1, "m": 3, "s": -2},
    "s": {"s": 1},
    "1/s": {"s": -1},
    "rad": {"rad": 1},
}


def strip_unit(name: str) -> str:
    """``name`` without its unit suffix (``tension_N`` → ``tension``)."""
    for suffix, _ in _UNIT_SUFFIXES:
        if name.endswith(suffix) and len(name) > len(suffix):
            return name[: -len(suffix)]
    return name


def unit_of(name: str) -> str | None:
    """The unit a variable name announces by its suffix (``contact_wire.tension_N`` → ``N``)."""
    base = name.split("[", 1)[0]
    for suffix, unit in _UNIT_SUFFIXES:
        if base.endswith(suffix):
            return unit
    return None


# -- the bundle ---------------------------------------------------------------------------------------
class StepSizeCache:
    """Time steppers by communication step size (an implicit stepper's effective matrix depends
    on it), the ``kept`` most recently used ones kept.

    Step sizes within ``SAME`` (relative) of a kept one are taken as that one: a master that
    adds up its steps lands on the stop time with a last step that differs from the others
    by round-off only, which is no reason to factorise the model again.

    >>> cache = StepSizeCache(kept=1)
    >>> cache.get(1e-3, lambda h: f"stepper {h}"), cache.get(5e-4, lambda h: f"stepper {h}")
    ('stepper 0.001', 'stepper 0.0005')
    >>> len(cache), cache.get(5e-4 * (1 + 1e-13), lambda h: "a new one")
    (1, 'stepper 0.0005')
    """

    SAME = 1e-9

    def __init__(self, kept: int, initial: dict | None = None):
        self.kept = kept
        self._steppers = OrderedDict(initial or {})

    def __len__(self) -> int:
        return len(self._steppers)

    def get(self, h: float, build: Callable[[float], Any]):
        stepper = self._steppers.get(h)
        if stepper is None:
            for kept, candidate in self._steppers.items():
                if abs(kept - h) <= self.SAME * kept:
                    h, stepper = kept, candidate
                    break
        if stepper is not None:
            self._steppers.move_to_end(h)
            return stepper
        stepper = self._steppers[h] = build(h)
        while len(self._steppers) > self.kept:
            self._steppers.popitem(last=False)
        return stepper


class BundleError(RuntimeError):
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
            shutil.copytree(source, staging, dirs_exist_ok=True,
                            ignore=shutil.ignore_patterns("__pycache__"))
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
        self.root, self.info, self.package = Path(root), info, package
        self.id: str = info["id"]
        parent = ModuleType(package, f"FMU bundle {self.id}")
        parent.__spec__ = importlib.machinery.ModuleSpec(package, None, is_package=True)
        parent.__path__ = parent.__spec__.submodule_search_locations = [str(self.root)]
        sys.modules[package] = parent
        self._parent = parent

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
            bundle = cls._open[info["id"]] = cls(root, info, f"_pantocat_bundle_{info['id']}")
        elif not bundle.root.is_dir():
            # A folder imported in place (an extraction) was deleted: the modules in memory stay
            # valid, and the ones not imported yet come from the same files in the new folder.
            bundle.move_to((_persistent_copy(source, info) if persistent else None) or source)
        return bundle

    def move_to(self, root: Path) -> None:
        """Look for the bundle's modules and data files in ``root`` from now on (same bundle id)."""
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


# -- FMU state (de)serialisation ---------------------------------------------------------------------
def _flatten(value: Any, prefix: str, arrays: dict, meta: dict) -> None:
    if isinstance(value, SavedState):
        value = value.as_dict()
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):  # a model's state, as a dict
        value = {f.name: getattr(value, f.name) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        meta[prefix] = {"dict": list(value)}
        for key, item in value.items():
            _flatten(item, f"{prefix}/{key}", arrays, meta)
    elif type(value).__module__ == "numpy" and hasattr(value, "shape") and hasattr(value, "dtype"):
        if value.shape == ():
            meta[prefix] = {"value": value.item()}
        else:
            arrays[prefix] = value
    elif value is None or isinstance(value, (bool, int, float, str)):
        meta[prefix] = {"value": value}
    elif isinstance(value, (list, tuple)) and all(v is None or isinstance(v, (bool, int, float, str))
                                                  for v in value):
        meta[prefix] = {"value": list(value)}
    elif isinstance(value, (list, tuple)):
        meta[prefix] = {"list": len(value)}
        for i, item in enumerate(value):
            _flatten(item, f"{prefix}/{i}", arrays, meta)
    else:
        raise TypeError(f"cannot serialise FMU state entry '{prefix}' of type {type(value).__name__}")


def state_to_bytes(state) -> bytes:
    """Plain values, numpy arrays, and lists, dicts and dataclasses of them → bytes (``.npz`` plus
    JSON, no pickle). Dataclasses come back as dicts of their fields (see :func:`state_from_bytes`)."""
    import numpy as np

    arrays, meta = {}, {}
    _flatten(state, "", arrays, meta)
    buffer = io.BytesIO()
    np.savez(buffer, __meta__=np.frombuffer(json.dumps(meta).encode("utf-8"), dtype=np.uint8),
             **{f"a{i}": a for i, a in enumerate(arrays.values())},
             __arrays__=np.frombuffer(json.dumps(list(arrays)).encode("utf-8"), dtype=np.uint8))
    return buffer.getvalue()


def state_from_bytes(data: bytes):
    """The value :func:`state_to_bytes` wrote, with dicts for dataclasses and lists for tuples."""
    import numpy as np

    with np.load(io.BytesIO(data), allow_pickle=False) as npz:
        meta = json.loads(npz["__meta__"].tobytes().decode("utf-8"))
        names = json.loads(npz["__arrays__"].tobytes().decode("utf-8"))
        arrays = {name: npz[f"a{i}"].copy() for i, name in enumerate(names)}

    def build(prefix):
        if prefix in arrays:
            return arrays[prefix]
        entry = meta[prefix]
        if "dict" in entry:
            return {key: build(f"{prefix}/{key}") for key in entry["dict"]}
        if "list" in entry:
            return [build(f"{prefix}/{i}") for i in range(entry["list"])]
        return entry["value"]

    return build("")


class SavedState:
    """An FMU state (what ``fmi2GetFMUstate`` hands out): the slave's values at that point.

    A master iterating at frozen time takes one at every communication step, so it holds
    references, not copies, wherever the slave never writes into an object (the shared
    parameter copy, the model's state values, see ``BundledSlave.capture``); only the
    table of Real inputs and outputs is copied (one list slice).
    """
    __slots__ = ("model", "bundle", "phase", "time", "start_time", "parameters", "table", "dirty",
                 "model_state")

    def __init__(self, model, bundle, phase, time, start_time, parameters, table, dirty, model_state):
        self.model, self.bundle, self.phase, self.time, self.start_time = model, bundle, phase, time, start_time
        self.parameters, self.table, self.dirty, self.model_state = parameters, table, dirty, model_state

    def as_dict(self) -> dict:
        return {name: getattr(self, name) for name in self.__slots__}

    @classmethod
    def from_dict(cls, values: dict) -> "SavedState":
        return cls(**{name: values[name] for name in cls.__slots__})


# -- the slave base class -----------------------------------------------------------------------------
class SlaveError(RuntimeError):
    """A request the slave refuses (bad input, wrong call order); the message says why."""


# Exceptions whose message is the whole story; others are reported with their type and origin.
_CLEAN_ERRORS = {"ParameterError", "ShapeFindingError", "ContactSolveError", "SlaveError", "BundleError"}

INSTANTIATED, INITIALIZATION, STEPPING, TERMINATED = "instantiated", "initialization", "stepping", "terminated"


class StepDiscarded(SlaveError):
    """A step that failed where a smaller one may succeed (an iteration that did not settle):
    ``doStep`` logs why and answers fmi2Discard, leaving the state at the step start, so
    that a master can roll back and retry it smaller."""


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


_BASES: dict[int, type] = {}


def slave_base(pythonfmu: ModuleType) -> type:
    """``BundledSlave`` on top of the given pythonfmu (one class per pythonfmu module)."""
    base = _BASES.get(id(pythonfmu))
    if base is None:
        base = _BASES[id(pythonfmu)] = _make_base(pythonfmu)
    return base


def _make_base(pythonfmu: ModuleType) -> type:
    Fmi2Slave, Real, Integer, Boolean, String = (pythonfmu.Fmi2Slave, pythonfmu.Real, pythonfmu.Integer,
                                                 pythonfmu.Boolean, pythonfmu.String)
    Fmi2Causality, Fmi2Initial, Fmi2Variability = (pythonfmu.Fmi2Causality, pythonfmu.Fmi2Initial,
                                                   pythonfmu.Fmi2Variability)
    Fmi2Status = pythonfmu.enums.Fmi2Status

    class BundledSlave(Fmi2Slave):
        """Base of the pantocat slaves: parameters from a parameter file, guarded entry points, FMU state.

        Subclasses set ``PARAMETER_FILE`` (relative to the bundle) and implement
        ``initial_outputs()`` (outputs from parameters and inputs in initialization
        mode), ``start()`` (exit initialization mode: build the model, set the initial
        state), ``advance(t, h)`` (one communication step) and ``capture()`` /
        ``restore(state)`` (the whole internal state as plain values and arrays).
        """

        PARAMETER_FILE: str = ""
        author = "pantocat contributors"

        def __init__(self, **kwargs):
            # The native wrapper passes the FMI logger; pythonfmu's builder instantiates without it.
            self._native = "logger" in kwargs
            super().__init__(**kwargs)
            if self._native:
                forget_resources_path(self.resources)
            self.bundle = Bundle.open(self.resources, persistent=self._native)
            parameters = self.bundle.import_module("modelkit.parameters")
            self.defaults = parameters.ParameterSet.from_file(Path(self.bundle.root) / self.PARAMETER_FILE)
            self.phase = INSTANTIATED
            self._fixed_parameters = None
            self.model = None        # what model_for last built
            self.p = None            # the parameter set it was built from
            self._model_key = None   # and that set's values
            self.start_time = 0.0
            self.time = 0.0
            self.values: dict[str, Any] = {}           # current value of every input and parameter, by FMI name
            self.fmi_meta: dict[str, dict] = {}        # unit, min, max of each variable (for pantocat.fmubuild)
            self.initial_dependencies: dict[str, list[str]] = {}  # InitialUnknowns (for pantocat.fmubuild)
            self.list_lengths: dict[str, int] = {}     # list parameters flattened to name[1..n]
            self._dirty = True
            self._warned: set[str] = set()
            # each Real input's and output's value at its value reference (None elsewhere): what
            # getReal reads while stepping; inputs are also in ``values``, by name
            self.real_values: list = []
            self._real_inputs: dict[int, str] = {}                 # value reference -> name
            self._input_vr: dict[str, int] = {}                    # name -> value reference
            self._parameters_saved: dict | None = None              # see _parameters_for_state

        # -- declaring variables -----------------------------------------------------------------------
        def _meta(self, name: str, unit: str | None, minimum=None, maximum=None) -> None:
            self.fmi_meta[name] = {"unit": unit, "min": minimum, "max": maximum}

        def add_input(self, name: str, start: float, description: str) -> None:
            self.values[name] = float(start)
            variable = Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                            description=description, getter=lambda: self.values[name],
                            setter=lambda v: self._set_input(name, v))
            self.register_variable(variable, nested=False)
            self._real_inputs[variable.value_reference] = name
            self._input_vr[name] = variable.value_reference
            self._table_slot(variable.value_reference, float(start))
            self._meta(name, unit_of(name))

        def add_real_output(self, name: str, description: str, depends_on: Iterable[str] = ()) -> int:
            """A Real output whose value the model writes to ``real_values[vr]``; returns vr.

            Read at every step, so ``get_real`` takes them straight from that list."""
            reference: list[int] = []
            variable = Real(name, causality=Fmi2Causality.output, initial=Fmi2Initial.calculated,
                            description=description,
                            getter=lambda: self._output(lambda: self.real_values[reference[0]]))
            self.register_variable(variable, nested=False)
            vr = variable.value_reference
            reference.append(vr)
            self._table_slot(vr, 0.0)
            self._meta(name, unit_of(name))
            self.initial_dependencies[name] = list(depends_on)
            return vr

        def _table_slot(self, vr: int, value: float) -> None:
            table = self.real_values
            table.extend([None] * (vr + 1 - len(table)))
            table[vr] = value

        def add_discrete_output(self, name: str, getter: Callable[[], Any], description: str, kind=Integer,
                                depends_on: Iterable[str] = ()) -> None:
            variable = kind(name, causality=Fmi2Causality.output, initial=Fmi2Initial.calculated,
                            variability=Fmi2Variability.discrete, description=description,
                            getter=lambda: self._output(getter))
            self.register_variable(variable, nested=False)
            self._meta(name, None)
            self.initial_dependencies[name] = list(depends_on)

        def add_calculated_parameter(self, name: str, getter: Callable[[], int], description: str,
                                     depends_on: Iterable[str] = ()) -> None:
            self.register_variable(Integer(name, causality=Fmi2Causality.calculatedParameter,
                                           variability=Fmi2Variability.fixed, initial=Fmi2Initial.calculated,
                                           description=description, getter=getter), nested=False)
            self._meta(name, None)
            self.initial_dependencies[name] = list(depends_on)

        def add_parameters(self, limits: dict | None = None) -> None:
            """One FMI parameter per entry of the parameter file; lists flattened to ``name[1..n]``."""
            limits = limits or {}
            for name, entry in self.defaults.entries.items():
                value = entry.value
                if isinstance(value, list):
                    self.list_lengths[name] = len(value)
                    for i, item in enumerate(value, start=1):
                        self._add_parameter(f"{name}[{i}]", item, entry, f", element {i} of {len(value)}")
                else:
                    self._add_parameter(name, value, entry, "", limits.get(name))

        def _add_parameter(self, fmi_name: str, value: Any, entry, element: str, limit=None) -> None:
            kind = {bool: Boolean, int: Integer, float: Real, str: String}[type(value)]
            self.values[fmi_name] = value
            words = entry.name.split(".", 1)
            bounds = []
            if entry.positive:
                bounds.append("> 0")
            if entry.minimum is not None:
                bounds.append(f">= {entry.minimum:g}")
            if entry.maximum is not None:
                bounds.append(f"<= {entry.maximum:g}")
            if limit is not None:
                bounds.append(f"<= {limit:g} in this FMU")
            if entry.choices:
                bounds.append("one of " + ", ".join(map(str, entry.choices)))
            description = (f"{words[0].replace('_', ' ')}: {strip_unit(words[-1]).replace('_', ' ')}{element}"
                           + (f" ({'; '.join(bounds)})" if bounds else "") + f". Source: {entry.source}")
            self.register_variable(kind(fmi_name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                        description=description, getter=lambda: self.values[fmi_name],
                                        setter=lambda v: self._set_parameter(fmi_name, v)), nested=False)
            numeric = kind in (Real, Integer)
            maximum = entry.maximum if limit is None else (limit if entry.maximum is None else min(limit, entry.maximum))
            self._meta(fmi_name, unit_of(fmi_name) if kind is Real else None,
                       entry.minimum if numeric else None, maximum if numeric else None)

        def parameters(self):
            """The parameter set with the FMI values applied, checked by ``ParameterSet.override``.

            Parameters are fixed once stepping starts, so from then on the set is built once
            (outputs and state restores ask for it at every step)."""
            if self._fixed_parameters is not None:
                return self._fixed_parameters
            p = self._build_parameters()
            if self.phase in (STEPPING, TERMINATED):
                self._fixed_parameters = p
            return p

        def model_for(self, build: Callable[[Any], Any]):
            """The model for the current parameter set: the last one built if the set is the same
            (the fixed set of a stepping instance) or has the same values, else ``build(p)``,
            recorded only once it succeeded."""
            p = self.parameters()
            if p is self.p and self.model is not None:
                return self.model
            key = repr(sorted(p.as_dict().items()))
            if key != self._model_key or self.model is None:
                self.model = None
                self.model = build(p)
                self._model_key = key
            self.p = p
            return self.model

        def _parameters_for_state(self) -> dict:
            """The parameters' entries of ``values``, one copy shared by every FMU state taken
            until a parameter changes (states are taken at every step; parameters are fixed)."""
            if self._parameters_saved is None:
                inputs = set(self._real_inputs.values())
                self._parameters_saved = {n: v for n, v in self.values.items() if n not in inputs}
            return self._parameters_saved

        def _build_parameters(self):
            p = self.defaults.copy()
            for name in self.defaults:
                if name in self.list_lengths:
                    p.override(name, [self.values[f"{name}[{i}]"] for i in range(1, self.list_lengths[name] + 1)])
                else:
                    p.override(name, self.values[name])
            return p

        # -- setting values ----------------------------------------------------------------------------
        def _set_input(self, name: str, value) -> None:
            self.values[name] = self.real_values[self._input_vr[name]] = float(value)
            self._dirty = True

        def _set_parameter(self, name: str, value) -> None:
            if self.phase in (STEPPING, TERMINATED):
                self.warn_once(f"set:{name}", f"parameter '{name}' is fixed after initialization; "
                                              f"the new value {value!r} is ignored")
                return
            self.values[name] = value
            self._parameters_saved = None
            self._dirty = True

        def _output(self, getter: Callable[[], Any]):
            if self.phase == INITIALIZATION and self._dirty:
                self.initial_outputs()
                self._dirty = False
            return getter()

        # -- logging -----------------------------------------------------------------------------------
        def info(self, message: str) -> None:
            self.log(message, Fmi2Status.ok, "logAll")

        def warn_once(self, key: str, message: str) -> None:
            if key not in self._warned:
                self._warned.add(key)
                self.log(message, Fmi2Status.warning, "logStatusWarning")

        # -- guarded entry points (called by the native wrapper) ------------------------------------------
        def _guard(self, what: str, function: Callable, *args):
            try:
                return self._with_sound_compile_cache(what, function, *args)
            except Exception as err:  # reported, then raised: pythonfmu answers fmi2Fatal
                self._report(what, err)
                raise

        def _with_sound_compile_cache(self, what: str, function: Callable, *args):
            """``function(*args)``, once more after deleting numba's cache if loading it failed."""
            try:
                return function(*args)
            except Exception as err:
                if not self.bundle.discard_damaged_compile_cache(err):
                    raise
                self.log(f"{self.instance_name}: {what}: numba's compile cache in {self.bundle.root} could not "
                         f"be loaded ({type(err).__name__}: {err}); it was deleted, and the call is repeated "
                         f"with the kernels compiled anew", Fmi2Status.warning, "logStatusWarning")
            return function(*args)

        def _report(self, what: str, err: Exception) -> None:
            if type(err).__name__ in _CLEAN_ERRORS:
                message = f"{self.instance_name}: {what}: {err}"
            else:
                frames = traceback.extract_tb(err.__traceback__)
                where = f" ({Path(frames[-1].filename).name}:{frames[-1].lineno})" if frames else ""
                message = f"{self.instance_name}: {what}: {type(err).__name__}: {err}{where}"
            self.log(message, Fmi2Status.error, "logStatusError")
            if self._native:
                # pythonfmu <= 0.7.0: handle_py_exception() releases these three references although the
                # wrapper's destructor releases them again; add the reference it will take too many.
                for obj in (self, type(self), self.log_queue):
                    ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))

        def setup_experiment(self, start_time, stop_time=None, tolerance=None):
            def run():
                self.start_time = self.time = float(start_time)
            return self._guard("setupExperiment", run)

        def enter_initialization_mode(self):
            def run():
                self.phase = INITIALIZATION
                self._dirty = True
            return self._guard("enterInitializationMode", run)

        def exit_initialization_mode(self):
            def run():
                self.start()
                self.time = self.start_time
                self.phase = STEPPING
                self._dirty = False
            return self._guard("exitInitializationMode", run)

        def do_step(self, current_time, step_size):
            try:
                if self.phase != STEPPING:
                    raise SlaveError(f"doStep called in the {self.phase} phase (call exitInitializationMode first)")
                t, h = float(current_time), float(step_size)
                if not (math.isfinite(h) and h > 0.0):
                    raise SlaveError(f"communication step size must be positive and finite (got {step_size!r})")
                if abs(t - self.time) > 1e-9 * max(1.0, abs(t)):
                    self.warn_once("time", f"doStep at t = {t!r} s, but the FMU is at t = {self.time!r} s "
                                           f"(continuing from its own state)")
                self._with_sound_compile_cache("doStep", self.advance, t, h)
                self.time = t + h
                return True
            except StepDiscarded as err:  # pythonfmu answers False with fmi2Discard
                self.log(f"{self.instance_name}: doStep discarded at t = {current_time!r} s, h = {step_size!r} s: "
                         f"{err}", Fmi2Status.discard, "logStatusDiscard")
                return False
            except Exception as err:  # reported, then raised: pythonfmu answers fmi2Fatal
                self._report("doStep", err)
                raise

        def terminate(self):
            def run():
                self.phase = TERMINATED
            return self._guard("terminate", run)

        def get_real(self, vrs):
            if self.phase == STEPPING:  # Real inputs and outputs, read at every step: straight from the table
                try:
                    values = list(map(self.real_values.__getitem__, vrs))
                except IndexError:
                    values = None
                if values is not None and None not in values:
                    return values
            return self._guard("getReal", super().get_real, vrs)  # (and its checks and messages)

        def get_integer(self, vrs):
            return self._guard("getInteger", super().get_integer, vrs)

        def get_boolean(self, vrs):
            return self._guard("getBoolean", super().get_boolean, vrs)

        def get_string(self, vrs):
            return self._guard("getString", super().get_string, vrs)

        def set_real(self, vrs, values):
            try:  # inputs, set at every step: straight to the values (_set_input, inlined)
                names = list(map(self._real_inputs.__getitem__, vrs))
            except KeyError:  # not only inputs: the general path says which
                return self._guard("setReal", super().set_real, vrs, values)
            by_name, table = self.values, self.real_values
            for vr, name, value in zip(vrs, names, values):
                by_name[name] = table[vr] = float(value)
            self._dirty = True
            return None

        def set_integer(self, vrs, values):
            return self._guard("setInteger", super().set_integer, vrs, values)

        def set_boolean(self, vrs, values):
            return self._guard("setBoolean", super().set_boolean, vrs, values)

        def set_string(self, vrs, values):
            return self._guard("setString", super().set_string, vrs, values)

        # -- FMU state ---------------------------------------------------------------------------------
        def _get_fmu_state(self):
            try:
                return SavedState(type(self).__name__, self.bundle.id, self.phase, self.time, self.start_time,
                                  self._parameters_for_state(), self.real_values[:], self._dirty,
                                  self.capture() if self.phase in (STEPPING, TERMINATED) else None)
            except Exception as err:  # reported, then raised: pythonfmu answers fmi2Fatal
                self._report("getFMUstate", err)
                raise

        def _set_fmu_state(self, state):
            def run():
                if not isinstance(state, SavedState):
                    reason = state.get("invalid") if isinstance(state, dict) else repr(state)
                    raise SlaveError(f"not a usable FMU state: {reason}")
                if state.model != type(self).__name__ or state.bundle != self.bundle.id:
                    raise SlaveError(f"the FMU state belongs to {state.model} (bundle {state.bundle}), "
                                     f"not to this {type(self).__name__} (bundle {self.bundle.id})")
                parameters = state.parameters
                if state.phase not in (STEPPING, TERMINATED) or (
                        parameters is not self._parameters_saved and parameters != self._parameters_for_state()):
                    self._fixed_parameters = None
                self.values.update(parameters)
                self._parameters_saved = parameters
                table = self.real_values
                table[:] = state.table
                for vr, name in self._real_inputs.items():
                    self.values[name] = table[vr]
                self.time, self.start_time, self.phase = state.time, state.start_time, state.phase
                self._dirty = state.dirty
                self.restore(state.model_state)
            return self._guard("setFMUstate", run)

        # The native wrapper calls these two on the class; they must not raise there (it would release
        # references it does not own), so failures travel inside the state and are reported by setFMUstate.
        @staticmethod
        def _fmu_state_to_bytes(state) -> bytes:
            try:
                return state_to_bytes(state)
            except Exception as err:
                return b"PANTOCAT-INVALID-STATE:" + f"{type(err).__name__}: {err}".encode("utf-8", "replace")

        @staticmethod
        def _fmu_state_from_bytes(data: bytes):
            if data.startswith(b"PANTOCAT-INVALID-STATE:"):
                return {"invalid": data.split(b":", 1)[1].decode("utf-8", "replace")}
            try:
                return SavedState.from_dict(state_from_bytes(data))
            except Exception as err:
                return {"invalid": f"cannot read the serialized FMU state ({type(err).__name__}: {err})"}

        # -- to implement ------------------------------------------------------------------------------
        def initial_outputs(self) -> None:
            raise NotImplementedError

        def start(self) -> None:
            raise NotImplementedError

        def advance(self, t: float, h: float) -> None:
            raise NotImplementedError

        def capture(self):
            """The model's whole internal state (after initialization) beyond the Real inputs and outputs
            (``real_values``, saved by the base): plain values, numpy arrays, and lists, dicts or
            dataclasses of them. Taken at every step of an iterating master, so it should be
            references to values that a later step replaces but never writes into; what a step
            could write into must be copied."""
            raise NotImplementedError

        def restore(self, state) -> None:
            """Continue from ``state``, what :meth:`capture` returned (None: a state taken before
            initialization ended), which stays valid for further restores (do not write into it).
            After a serialization round trip (``state_from_bytes``) its dataclasses are dicts of
            their fields and its tuples lists.

            ``self.values`` (parameters, inputs) and ``real_values`` are already restored: build
            the model for them if needed.
            """
            raise NotImplementedError

    return BundledSlave

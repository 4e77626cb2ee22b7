"""FMI 2.0 co-simulation: a thin wrapper around fmpy's ``FMU2Slave`` for one component.

Method names are the standard's (``instantiate``, ``setupExperiment``, ``doStep``,
``getFMUstate`` ...). What it adds:

- a failing call raises :class:`~master.errors.FMUError` naming the component, the
  function, the communication point and the FMU's last log message (fmpy's
  ``FMICallException`` only knows the status);
- the FMU's log messages go to the Python logger ``master.fmi2``, labelled with the
  instance that sent them (and are kept for its error messages);
- a SIGINT/SIGTERM during an FMI call is delivered when the call returns
  (:mod:`master.signals`);
- access by variable name, and :class:`Refs` (value references grouped by type)
  for the per-step exchange;
- the calls of every step (``fmi2DoStep``, ``fmi2GetReal``, ``fmi2SetReal`` and the FMU
  state's three) made on the library's functions directly, with the C arguments (the arrays
  of each :class:`Refs`) made once: fmpy's method layer and ctypes' argument conversions
  cost about 0.6 us a call (0.2 and 0.4 us, measured on a pythonfmu FMU whose call takes
  1.4 us), which a co-simulation step of six calls pays every time
  (``benchmarks/fmi_overhead.py`` counts them).
"""
from __future__ import annotations

import atexit
import hashlib
import itertools
import logging
import re
import shutil
import sys
import tempfile
import weakref
from collections import deque
from ctypes import byref, c_size_t, c_void_p
from pathlib import Path
from typing import Any, Iterable, Sequence

from fmpy import calloc, free
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2Boolean, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2FMUstate, fmi2Real, fmi2Status,
                       fmi2Terminated, fmi2ValueReference, fmi2Warning)

from .archive import extract
from .errors import FMUError, UnknownVariableError
from .signals import fmi_call

log = logging.getLogger("master.fmi2")

try:  # formats the printf-style messages of the FMU (as fmpy itself does)
    from fmpy.logging import addLoggerProxy
except Exception:  # pragma: no cover - fmpy without its logging library
    addLoggerProxy = None

# pythonfmu's C wrapper logs this after every exception a Python slave raises, after the slave's
# own message; it adds nothing to that message (kept when it is the only one).
_WRAPPER_ECHO = re.compile(r"Fatal py exception encountered: \[\w+\] PyObject_CallMethod unknown error")
# fmi2Discard/Error/Fatal messages also go into the FMUError the master raises (or the
# reason of a rejected step): logged at INFO, not to stderr by default
_LEVELS = {0: logging.DEBUG, 1: logging.WARNING, 2: logging.INFO, 3: logging.INFO,
           4: logging.INFO, 5: logging.DEBUG}


# The FMI 2.0 functions a step calls, from the library itself. They are called without ctypes
# argument types (whose conversions cost 0.4 us a call, measured), so every argument is the C type
# the standard declares (fmi2Functions.h): the instance a c_void_p, sizes c_size_t, reals c_double,
# booleans c_int, arrays of fmi2ValueReference and fmi2Real; each returns its fmi2Status.
_STEP_FUNCTIONS = ("fmi2GetReal", "fmi2SetReal", "fmi2DoStep", "fmi2GetFMUstate", "fmi2SetFMUstate",
                   "fmi2FreeFMUstate")
_FMI2_TRUE, _FMI2_FALSE = fmi2Boolean(1), fmi2Boolean(0)


def _step_functions(library) -> dict:
    """``_STEP_FUNCTIONS`` of ``library`` (a ctypes CDLL): name -> function returning the status."""
    functions = {}
    for name in _STEP_FUNCTIONS:
        function = library[name]
        function.restype = fmi2Status
        functions[name] = function
    return functions


def _dispatch_log(env, instance, status, category, message):
    """The one logger callback of the process: passes a message to the Slave that sent it.

    fmpy's logger proxy (it formats the printf-style message) keeps a single, process-wide
    callback: whatever each instance registers, the last one registered receives every
    message. So every instance registers this one, with its own componentEnvironment
    (an id) by which the message finds its Slave.
    """
    slave = _slaves_by_environment.get(env or 0)
    if slave is not None:
        slave._logger(status, category, message)
    else:  # pragma: no cover - an FMU that does not pass its componentEnvironment back
        text = message.decode("utf-8", "replace") if message else ""
        name = instance.decode("utf-8", "replace") if instance else "?"
        log.log(_LEVELS.get(status, logging.INFO), "[%s] %s", name, text)


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch_log)  # kept alive: the proxy may call it at any time
_slaves_by_environment: "weakref.WeakValueDictionary[int, Slave]" = weakref.WeakValueDictionary()
_environment_ids = itertools.count(1)


_cache: dict[tuple[str, int], Path] = {}
_cache_root: Path | None = None


def extract_cached(fmu_path: str | Path, copy: int = 0) -> Path:
    """The folder an FMU is extracted to (safely), once per process and content.

    Shared libraries are never unloaded (see :meth:`Slave.freeInstance`), so every run
    of the same FMU reuses the same extracted library. ``copy`` gives two components
    of one FMU in the same run their own copy (and their own library globals).
    The folders are removed when the process exits.
    """
    global _cache_root
    digest = hashlib.sha256(Path(fmu_path).read_bytes()).hexdigest()[:24]
    key = (digest, copy)
    folder = _cache.get(key)
    if folder is not None and folder.is_dir():
        return folder
    if _cache_root is None or not _cache_root.is_dir():
        _cache_root = Path(tempfile.mkdtemp(prefix="pantocat_fmus_"))
        atexit.register(shutil.rmtree, _cache_root, True)
    folder = _cache_root / f"{digest}_{copy}"
    if folder.exists():
        shutil.rmtree(folder)
    extract(fmu_path, folder)
    _cache[key] = folder
    return folder


def discard_cached(folder: str | Path) -> None:
    """Forget an extracted copy (after fmi2Fatal its library is not to be used again)."""
    for key, value in list(_cache.items()):
        if str(value) == str(folder):
            del _cache[key]


class Refs:
    """Named variables of one FMU, their value references grouped by FMI type."""

    _GET = {"Real": "getReal", "Integer": "getInteger", "Enumeration": "getInteger",
            "Boolean": "getBoolean", "String": "getString"}
    _SET = {"Real": "setReal", "Integer": "setInteger", "Enumeration": "setInteger",
            "Boolean": "setBoolean", "String": "setString"}

    def __init__(self, variables: dict[str, Any], names: Sequence[str], *, owner: str = ""):
        self.names = list(names)
        self.types = []
        groups: dict[str, tuple[list[int], list[int]]] = {}
        for pos, name in enumerate(self.names):
            var = variables.get(name)
            if var is None:
                raise UnknownVariableError(f"component '{owner}' has no variable '{name}'",
                                           name=f"{owner}.{name}")
            self.types.append(var.type)
            positions, vrs = groups.setdefault(var.type, ([], []))
            positions.append(pos)
            vrs.append(var.valueReference)
        self.groups = [(t, positions, vrs) for t, (positions, vrs) in groups.items()]
        # the common case, one type: values come back in order, no scattering
        self.single = self.groups[0] if len(self.groups) == 1 else None
        # Real values are exchanged at every step: their C arrays are made once
        self.real_vr = self.real_values = None
        self.real_count = 0
        for t, _positions, vrs in self.groups:
            if t == "Real":
                self.real_vr, self.real_count = (fmi2ValueReference * len(vrs))(*vrs), c_size_t(len(vrs))
                self.real_values = (fmi2Real * len(vrs))()
        # the commonest case of all: Real values only, in order
        self.only_real = self.single is not None and self.single[0] == "Real"

    def __len__(self):
        return len(self.names)


# calls after which the values read before are still the FMU's values
_KEEPS_VALUES = frozenset({"fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString",
                           "fmi2GetFMUstate", "fmi2FreeFMUstate"})


class Slave:
    """One FMI 2.0 co-simulation instance of a component."""

    def __init__(self, name: str, model_description, unzip_directory: str | Path):
        self.name = name
        self.model_description = model_description
        self.variables = {v.name: v for v in model_description.modelVariables}
        self.unzip_directory = str(unzip_directory)
        self.time: float | None = None
        self.messages: deque = deque(maxlen=50)  # (status, category, message)
        self._count = 0
        # (refs, values) of the last read, until a call that may change values
        self._last_read: tuple[Refs, list] | None = None
        self._instantiated = False
        self._callbacks = None
        try:
            self._fmu = FMU2Slave(guid=model_description.guid,
                                  unzipDirectory=self.unzip_directory,
                                  modelIdentifier=model_description.coSimulation.modelIdentifier,
                                  instanceName=name)
            self._functions = _step_functions(self._fmu.dll)
        except Exception as err:
            raise FMUError(name, "loading the shared library", 3, detail=str(err)) from None
        self._component = None  # the instance, once instantiated

    @classmethod
    def from_fmu(cls, name: str, fmu_path: str | Path, model_description,
                 copy: int = 0) -> "Slave":
        """Load ``fmu_path`` from its extracted copy number ``copy`` (see extract_cached)."""
        return cls(name, model_description, extract_cached(fmu_path, copy))

    @property
    def canGetAndSetFMUstate(self) -> bool:
        return bool(self.model_description.coSimulation.canGetAndSetFMUstate)

    # -- calls -----------------------------------------------------------------
    def _call(self, function: str, method, *args):
        """Call ``method``: fmpy's (it raises FMICallException) or the library's function (it returns
        the status). A status worse than fmi2Warning raises :class:`FMUError`; a call that may change
        values forgets the values read before it."""
        if function not in _KEEPS_VALUES:
            self._last_read = None
        mark = self._count
        try:
            result = fmi_call(method, *args)
        except FMICallException as err:
            raise self._failure(function, err.status, mark) from None
        if result.__class__ is int and result > fmi2Warning:
            raise self._failure(function, result, mark)
        return result

    def _failure(self, function: str, status: int, mark: int) -> FMUError:
        """The error of a failed call: its status and the messages the FMU logged since ``mark``
        (without a wrapper's echo of the same exception, when the FMU said what went wrong)."""
        new = min(self._count - mark, 3)
        news = [" ".join(m.split()) for _s, _c, m in (list(self.messages)[-new:] if new else [])]
        said = [m for m in news if not _WRAPPER_ECHO.match(m)]
        detail = "; ".join(said or news)
        error = FMUError(self.name, function, status, time=self.time, detail=detail)
        error.terminated = False
        if status == 2:  # fmi2Discard: does the slave also ask to terminate?
            try:
                error.terminated = bool(fmi_call(self._fmu.getBooleanStatus, fmi2Terminated))
            except FMICallException:
                pass
        return error

    def _logger(self, status, category, message):
        text = message.decode("utf-8", "replace") if message else ""
        cat = category.decode("utf-8", "replace") if category else ""
        self.messages.append((status, cat, text))
        self._count += 1
        log.log(_LEVELS.get(status, logging.INFO), "[%s] %s", self.name, text)

    def instantiate(self, visible: bool = False, loggingOn: bool = True) -> None:
        environment = next(_environment_ids)
        _slaves_by_environment[environment] = self
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = _LOGGER
        callbacks.componentEnvironment = c_void_p(environment)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        if addLoggerProxy is not None:
            addLoggerProxy(byref(callbacks))
        self._callbacks = callbacks  # keep alive while the FMU may call back
        try:
            fmi_call(self._fmu.instantiate, visible, callbacks, loggingOn)
        except Exception as err:
            raise FMUError(self.name, "fmi2Instantiate", 3, detail=str(err)) from None
        finally:
            _drop_repeated_sys_path_entries()
        self._instantiated = True
        self._component = c_void_p(self._fmu.component)  # as the library's functions take it

    def setupExperiment(self, startTime: float = 0.0, stopTime: float | None = None,
                        tolerance: float | None = None) -> None:
        self.time = startTime
        self._call("fmi2SetupExperiment", self._fmu.setupExperiment, tolerance, startTime,
                   stopTime)

    def enterInitializationMode(self) -> None:
        self._call("fmi2EnterInitializationMode", self._fmu.enterInitializationMode)

    def exitInitializationMode(self) -> None:
        self._call("fmi2ExitInitializationMode", self._fmu.exitInitializationMode)

    def doStep(self, currentCommunicationPoint: float, communicationStepSize: float,
               noSetFMUStatePriorToCurrentPoint: bool = False) -> None:
        """fmi2DoStep. Unlike fmpy, ``noSetFMUStatePriorToCurrentPoint`` defaults to False:
        the master may still roll back."""
        self.time = currentCommunicationPoint
        self._call("fmi2DoStep", self._functions["fmi2DoStep"], self._component, fmi2Real(currentCommunicationPoint),
                   fmi2Real(communicationStepSize), _FMI2_TRUE if noSetFMUStatePriorToCurrentPoint else _FMI2_FALSE)
        self.time = currentCommunicationPoint + communicationStepSize

    def getFMUstate(self):
        state = fmi2FMUstate()
        self._call("fmi2GetFMUstate", self._functions["fmi2GetFMUstate"], self._component, byref(state))
        return state

    def setFMUstate(self, state, time: float | None = None) -> None:
        self._call("fmi2SetFMUstate", self._functions["fmi2SetFMUstate"], self._component, state)
        if time is not None:
            self.time = time

    def freeFMUstate(self, state) -> None:
        self._call("fmi2FreeFMUstate", self._functions["fmi2FreeFMUstate"], self._component, byref(state))

    def terminate(self) -> None:
        self._call("fmi2Terminate", self._fmu.terminate)

    def freeInstance(self) -> None:
        """fmi2FreeInstance. The shared library stays loaded (fmpy's ``freeInstance``
        would unload it): a pythonfmu FMU leaves Python objects behind whose type data
        live in its library, and the garbage collector crashes on them once it is
        unloaded. Extracted FMUs are cached per content (``extract_cached``), so a
        library is loaded once per process however many runs use it."""
        if self._instantiated:
            self._instantiated = False
            fmi_call(self._fmu.fmi2FreeInstance, self._fmu.component)
            self._fmu.component = self._component = None

    # -- values ----------------------------------------------------------------
    def refs(self, names: Sequence[str]) -> Refs:
        return Refs(self.variables, names, owner=self.name)

    def getValues(self, refs: Refs) -> list:
        """The current values of ``refs`` (a list the caller must not change). Reading the same
        ``refs`` again before a call that can change values (``doStep``, ``set*``,
        ``setFMUstate``, mode changes) asks nothing of the FMU: the master reads an FMU's
        coupling outputs and its recorded variables with one ``refs``
        (``Coupling.refs_including``)."""
        last = self._last_read
        if last is not None and last[0] is refs:
            return last[1]
        if refs.only_real:
            out = self._get_reals(refs)
        elif refs.single is not None:
            type_, _positions, vrs = refs.single
            out = self._get_group(refs, type_, vrs)
        else:
            out = [None] * len(refs.names)
            for type_, positions, vrs in refs.groups:
                for pos, value in zip(positions, self._get_group(refs, type_, vrs)):
                    out[pos] = value
        self._last_read = (refs, out)
        return out

    def _get_reals(self, refs: Refs) -> list:
        values = refs.real_values
        self._call("fmi2GetReal", self._functions["fmi2GetReal"], self._component, refs.real_vr,
                   refs.real_count, values)
        return values[:]

    def _set_reals(self, refs: Refs, values: Sequence) -> None:
        refs.real_values[:] = values
        self._call("fmi2SetReal", self._functions["fmi2SetReal"], self._component, refs.real_vr,
                   refs.real_count, refs.real_values)

    def _get_group(self, refs: Refs, type_: str, vrs) -> list:
        if type_ == "Real":
            return self._get_reals(refs)
        return self._convert(type_, self._call(f"fmi2Get{_fmi_type(type_)}", getattr(self._fmu, Refs._GET[type_]),
                                               vrs))

    def setValues(self, refs: Refs, values: Sequence) -> None:
        if refs.only_real:
            self._set_reals(refs, values)
            return
        for type_, positions, vrs in refs.groups:
            chosen = [values[p] for p in positions] if refs.single is None else values
            if type_ == "Real":
                self._set_reals(refs, chosen)
                continue
            if type_ == "Boolean":
                chosen = [1 if v else 0 for v in chosen]
            self._call(f"fmi2Set{_fmi_type(type_)}", getattr(self._fmu, Refs._SET[type_]), vrs, list(chosen))

    @staticmethod
    def _convert(type_: str, values: list) -> list:
        if type_ == "Boolean":
            return [bool(v) for v in values]
        if type_ == "String":
            return [v.decode("utf-8") if isinstance(v, bytes) else v for v in values]
        return values

    def get(self, names: Iterable[str]) -> list:
        return list(self.getValues(self.refs(list(names))))

    def set(self, values: dict[str, Any]) -> None:
        if values:
            names = list(values)
            self.setValues(self.refs(names), [values[n] for n in names])


def _drop_repeated_sys_path_entries() -> None:
    """pythonfmu puts the FMU's resources/ on sys.path at every instantiation: a process that
    runs an FMU a thousand times would search a thousand copies of the folder at every import.
    The first occurrence of each entry is what imports find; the repetitions go."""
    if len(set(sys.path)) < len(sys.path):
        seen: set[str] = set()
        sys.path[:] = [entry for entry in sys.path if not (entry in seen or seen.add(entry))]


def _fmi_type(type_: str) -> str:
    return "Integer" if type_ == "Enumeration" else type_

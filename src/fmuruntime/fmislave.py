"""The base class of the pantocat FMI 2.0 co-simulation slaves on pythonfmu.

The physics stays plain numpy code in the model packages; a slave only maps FMI
variables onto it. :class:`ModelSlave` gives every slave the same services; the
bundle of model code each FMU carries is :mod:`fmuruntime.bundle`, its saved states
:mod:`fmuruntime.fmustate`, the units of its variables :mod:`fmuruntime.units` (and the
FMU's linux64 binary, ``pantocat/native/fmi2_loader.c``, loads Python in a C host and
makes the process exit clean in every host).

- **Parameters from the model's parameter file**, one FMI parameter per entry, checked
  as ``pantocat --set`` checks them, and the model rebuilt only when they change
  (:meth:`ModelSlave.model_for`).
- **Errors that reach the host as a status, not a crash** (:meth:`ModelSlave._guard`).
  Every entry point the native wrapper calls logs the reason of a failure
  (status error, category ``logStatusError``) and re-raises. pythonfmu 0.7.0 turns
  any Python exception into ``fmi2Fatal`` (there is no way to return ``fmi2Error``
  from Python) and its ``handle_py_exception`` releases the wrapper's references to
  the instance, its class and its log queue although the destructor releases them
  again: the host segfaults later in the garbage collector. A guarded failure first
  adds the one reference each that the wrapper will take too many.
  A :class:`~modelkit.errors.ModelError` is reported by its message alone, any other
  exception with its type and origin. A numba cache file that cannot be loaded is
  deleted and the call repeated (:meth:`~fmuruntime.bundle.Bundle.discard_damaged_compile_cache`).
- **FMU state** that is the *whole* internal state, as plain values and numpy
  arrays, with a byte (de)serialisation that never raises inside the wrapper's
  static calls.

The slave script's loader (written into it by ``pantocat.fmubuild``) imports this
module from the FMU's bundle with ``pythonfmu`` already in its namespace: the pythonfmu
the FMU runs on (:func:`fmuruntime.bundle.pythonfmu_for`).
"""
from __future__ import annotations

import ctypes
import math
import traceback
from dataclasses import dataclass
from operator import itemgetter
from pathlib import Path
from typing import Any, Callable, Iterable

from .bundle import Bundle, forget_resources_path
from modelkit.errors import ModelError
from modelkit.model import StepMayShrink

from .fmustate import SavedState, SerializedFields, state_from_bytes, state_to_bytes
from .units import strip_unit, unit_of

# The pythonfmu this FMU runs on: put here by the slave script's loader before this module runs
# (``fmuruntime.bundle.pythonfmu_for``: the host's, or the FMU's own copy); else the installed one.
if "pythonfmu" not in globals():
    import pythonfmu
Fmi2Slave, Real, Integer, Boolean, String = (pythonfmu.Fmi2Slave, pythonfmu.Real, pythonfmu.Integer,
                                             pythonfmu.Boolean, pythonfmu.String)
Fmi2Causality, Fmi2Initial, Fmi2Variability = (pythonfmu.Fmi2Causality, pythonfmu.Fmi2Initial,
                                               pythonfmu.Fmi2Variability)
Fmi2Status = pythonfmu.enums.Fmi2Status


class SlaveError(ModelError, RuntimeError):
    """A request the slave refuses (bad input, wrong call order); the message says why."""


INSTANTIATED, INITIALIZATION, STEPPING, TERMINATED = "instantiated", "initialization", "stepping", "terminated"

# In an output's ``depends_on``: every parameter of the file but the slave's DYNAMIC_PARAMETERS.
PARAMETERS = "<parameters>"


# -- the variable table ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Input:
    """A Real input; ``start`` may be a function of the parameter file's defaults."""
    name: str
    start: float | Callable[[Any], float]
    description: str


@dataclass(frozen=True)
class Output:
    """An output of the model (``model.outputs(state)[name]``): Real, or an Integer with ``kind="Integer"``.

    With ``size``, the Real outputs ``name[1]`` … ``name[size]`` (``description`` a function of k),
    filled from the model's list in order (entries past its length stay 0). ``depends_on``: the
    inputs and parameters its initial value depends on (``PARAMETERS``: all but DYNAMIC_PARAMETERS).
    ``feedthrough``: the inputs its value depends on *directly* (FMI 2.0 direct feedthrough,
    ``ModelStructure/Outputs`` dependencies; they are initial dependencies too): after an input
    is set, reading the output gives its value for the new inputs at the current time, with no
    doStep (the model's ``with_inputs``, see ``modelkit.model``). Without it the output changes
    in doStep only."""
    name: str
    description: str | Callable[[int], str]
    depends_on: tuple[str, ...] = ()
    size: int | None = None
    kind: str = "Real"
    feedthrough: tuple[str, ...] = ()


@dataclass(frozen=True)
class CalculatedParameter:
    """An Integer calculated parameter, ``value(values)`` of the current inputs and parameters."""
    name: str
    value: Callable[[dict], int]
    description: str
    depends_on: tuple[str, ...] = ()


def _consecutive_runs(outputs: list[tuple[str, int]]) -> list[tuple[int, int, Callable[[dict], tuple]]]:
    """(name, value reference) pairs as runs of consecutive references: (first, past the last, a
    function of the outputs' dict giving their values in order), one slice of the table each.

    >>> [(a, b, pick({"x": 1.0, "y": 2.0, "z": 3.0})) for a, b, pick in _consecutive_runs([("x", 4), ("y", 5), ("z", 9)])]
    [(4, 6, (1.0, 2.0)), (9, 10, (3.0,))]
    """
    runs: list[list] = []
    for name, vr in outputs:
        if runs and runs[-1][1] == vr:
            runs[-1][1] += 1
            runs[-1][2].append(name)
        else:
            runs.append([vr, vr + 1, [name]])
    return [(first, stop, itemgetter(*names) if len(names) > 1 else (lambda values, name=names[0]: (values[name],)))
            for first, stop, names in runs]


class ModelSlave(Fmi2Slave):
    """Base of the pantocat slaves: a model of the ``modelkit.model`` protocol behind a variable table.

    A slave script sets, and does nothing else:

    - ``PARAMETER_FILE`` (relative to the bundle): every entry becomes an FMI parameter;
    - ``MODEL``: ``"package.module:Class"`` in the bundle, the model;
    - ``MODEL_FILES`` (optional): ``{keyword: file in the bundle}``, passed to the model's
      ``from_parameters`` as paths (a force table built with the FMU, see ``ModelSpec.generated``
      in ``pantocat.fmubuild``);
    - ``VARIABLES``: the :class:`Input`, :class:`Output` and :class:`CalculatedParameter`
      declarations, in value-reference order (the parameters follow them);
    - ``LIMITS`` (``{parameter: (largest value, why)}``) for what the interface bounds, and
      ``DYNAMIC_PARAMETERS``, the parameters the initial outputs do not depend on;
    - ``description``, ``version``, ``default_experiment`` for the model description.

    In initialization mode the outputs are the initial state's for the current parameters and
    inputs; ``exitInitializationMode`` sets that state; ``doStep`` steps it; an FMU state holds
    it by reference (a model's state is a value). With outputs of direct feedthrough, an input
    set while stepping makes the next read of an output take the model's ``with_inputs`` state
    for the current inputs at the current time (computed once, at that read).
    """

    PARAMETER_FILE: str = ""
    MODEL: str = ""
    MODEL_FILES: dict[str, str] = {}
    VARIABLES: tuple = ()
    LIMITS: dict[str, tuple[float, str]] = {}
    DYNAMIC_PARAMETERS: frozenset[str] = frozenset()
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
        self._parameter_set = None  # parameters() for the current values, until a parameter is set
        self.model = None        # what model_for last built
        self.p = None            # the parameter set it was built from
        self._model_key = None   # and that set's values
        self.start_time = 0.0
        self.time = 0.0
        self.values: dict[str, Any] = {}           # current value of every input and parameter, by FMI name
        self.fmi_meta: dict[str, dict] = {}        # unit, min, max of each variable (for pantocat.fmubuild)
        self.initial_dependencies: dict[str, list[str]] = {}  # InitialUnknowns (for pantocat.fmubuild)
        self.direct_dependencies: dict[str, list[str]] = {}   # Outputs' feedthrough (for pantocat.fmubuild)
        self.list_lengths: dict[str, int] = {}     # list parameters flattened to name[1..n]
        # outputs not yet computed for the current inputs and parameters: in initialization mode all
        # of them; while stepping the direct feedthrough ones (an input was set since the last doStep)
        self._dirty = True
        self._warned: set[str] = set()
        # each Real input's and output's value at its value reference (None elsewhere): what
        # getReal reads while stepping; inputs are also in ``values``, by name
        self.real_values: list = []
        self._real_inputs: dict[int, str] = {}                 # value reference -> name
        self._input_vr: dict[str, int] = {}                    # name -> value reference
        self._parameters_saved: dict | None = None              # see _parameters_for_state
        self.state = None                                       # the model's state once initialized
        self.discrete_values: dict[str, int] = {}              # Integer outputs, by name
        self._scalar_outputs: list[tuple[str, int]] = []       # Real outputs: (name, vr)
        self._vector_outputs: list[tuple[str, int]] = []       # sized Real outputs: (name, vr of [1])
        self._declare(self.VARIABLES)
        self._scalar_runs = _consecutive_runs(self._scalar_outputs)
        self._input_refs = frozenset(self._real_inputs)
        self._feedthrough = any(self.direct_dependencies.values())
        self.add_parameters(limits={name: limit for name, (limit, _) in self.LIMITS.items()})

    # -- declaring variables -----------------------------------------------------------------------
    def _declare(self, table) -> None:
        inputs = {item.name for item in table if isinstance(item, Input)}
        for item in table:
            if not isinstance(item, Output):
                continue
            unknown = [name for name in item.feedthrough if name not in inputs]
            if unknown:
                raise SlaveError(f"{type(self).__name__}: output '{item.name}' declares direct feedthrough "
                                 f"from {', '.join(unknown)}, which is not an input of its table")
            if item.feedthrough and item.kind != "Real":
                raise SlaveError(f"{type(self).__name__}: output '{item.name}': direct feedthrough is "
                                 f"supported for Real outputs only")
        for item in table:
            if isinstance(item, Input):
                self.add_input(item.name, item.start(self.defaults) if callable(item.start) else item.start,
                               item.description)
            elif isinstance(item, CalculatedParameter):
                self.add_calculated_parameter(item.name, (lambda value: lambda: value(self.values))(item.value),
                                              item.description, depends_on=item.depends_on)
            elif item.kind == "Integer":
                self.discrete_values[item.name] = 0
                self.add_discrete_output(item.name, (lambda name: lambda: self.discrete_values[name])(item.name),
                                         item.description, depends_on=self._dependencies(item.depends_on))
            elif item.size is None:
                vr = self.add_real_output(item.name, item.description, self._dependencies(item.depends_on),
                                          item.feedthrough)
                self._scalar_outputs.append((item.name, vr))
            else:
                refs = [self.add_real_output(f"{item.name}[{k}]", item.description(k),
                                             self._dependencies(item.depends_on), item.feedthrough)
                        for k in range(1, item.size + 1)]
                assert refs == list(range(refs[0], refs[0] + item.size))  # one slice of the table
                self._vector_outputs.append((item.name, refs[0]))

    def _dependencies(self, names: Iterable[str]) -> list[str]:
        out = []
        for name in names:
            if name != PARAMETERS:
                out.append(name)
                continue
            for parameter, entry in self.defaults.entries.items():
                if parameter in self.DYNAMIC_PARAMETERS:
                    continue
                if isinstance(entry.value, list):
                    out += [f"{parameter}[{i}]" for i in range(1, len(entry.value) + 1)]
                else:
                    out.append(parameter)
        return out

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

    def add_real_output(self, name: str, description: str, depends_on: Iterable[str] = (),
                        feedthrough: Iterable[str] = ()) -> int:
        """A Real output whose value the model writes to ``real_values[vr]``; returns vr.

        Read at every step, so ``get_real`` takes them straight from that list. ``feedthrough``:
        the inputs it depends on directly (also initial dependencies)."""
        reference: list[int] = []
        variable = Real(name, causality=Fmi2Causality.output, initial=Fmi2Initial.calculated,
                        description=description,
                        getter=lambda: self._output(lambda: self.real_values[reference[0]]))
        self.register_variable(variable, nested=False)
        vr = variable.value_reference
        reference.append(vr)
        self._table_slot(vr, 0.0)
        self._meta(name, unit_of(name))
        self.direct_dependencies[name] = list(feedthrough)
        self.initial_dependencies[name] = list(dict.fromkeys([*depends_on, *feedthrough]))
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

        Built once for the values at hand and again only after a parameter is set (or a state
        with other parameters restored): the outputs in initialization mode ask for it at every
        read (a master's initialization loop reads them a hundred times), state restores at
        every step, and parameters are fixed once stepping starts."""
        if self._parameter_set is None:
            self._parameter_set = self._build_parameters()
        return self._parameter_set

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
        self._parameters_saved = self._parameter_set = None
        self._dirty = True

    def _output(self, getter: Callable[[], Any]):
        if self._dirty:
            if self.phase == INITIALIZATION:
                self.initial_outputs()
                self._dirty = False
            elif self.phase == STEPPING and self._feedthrough:
                self._guard("get", self.follow_inputs)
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
        if isinstance(err, ModelError):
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
            if not 0.0 < h < math.inf:  # (NaN too)
                raise SlaveError(f"communication step size must be positive and finite (got {step_size!r})")
            if abs(t - self.time) > 1e-9 * max(1.0, abs(t)):
                self.warn_once("time", f"doStep at t = {t!r} s, but the FMU is at t = {self.time!r} s "
                                       f"(continuing from its own state)")
            self._with_sound_compile_cache("doStep", self.advance, t, h)
            self.time = t + h
            self._dirty = False  # the new state is for the current inputs
            return True
        except StepMayShrink as err:  # pythonfmu answers False with fmi2Discard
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
            if self._dirty and self._feedthrough:
                self._guard("getReal", self.follow_inputs)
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
        if not self._input_refs.issuperset(vrs):  # not only inputs: the general path says which
            return self._guard("setReal", super().set_real, vrs, values)
        # inputs, set at every step: straight to the values (_set_input, inlined)
        by_name, table, names = self.values, self.real_values, self._real_inputs
        for vr, value in zip(vrs, values):
            by_name[names[vr]] = table[vr] = float(value)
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
            if parameters is not self._parameters_saved and parameters != self._parameters_for_state():
                self._parameter_set = None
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

    # -- the model ---------------------------------------------------------------------------------
    def prepare(self):
        """The model for the current parameters (built again only when they change)."""
        return self.model_for(self._build_model)

    def _build_model(self, p):
        for name, (limit, why) in self.LIMITS.items():
            if p[name] > limit:
                raise SlaveError(f"parameter '{name}' must be <= {limit} in this FMU (got {p[name]}): {why}")
        module, _, cls = self.MODEL.partition(":")
        model_class = getattr(self.bundle.import_module(module), cls)
        if self._feedthrough and not callable(getattr(model_class, "with_inputs", None)):
            direct = [name for name, inputs in self.direct_dependencies.items() if inputs]
            raise SlaveError(f"{self.MODEL}: the outputs {', '.join(direct)} are declared with direct feedthrough, "
                             f"but the model has no with_inputs(state, inputs, t) (see modelkit.model)")
        files = {keyword: Path(self.bundle.root) / rel for keyword, rel in self.MODEL_FILES.items()}
        model = model_class.from_parameters(p, self, **files)
        self.info(f"{type(self).__name__}: model built from bundle {self.bundle.id} at {self.bundle.root}")
        return model

    def _publish(self, outputs: dict) -> None:
        table = self.real_values
        for start, stop, pick in self._scalar_runs:
            table[start:stop] = pick(outputs)
        for name, first in self._vector_outputs:
            values = outputs[name]
            table[first:first + len(values)] = values
        for name in self.discrete_values:
            self.discrete_values[name] = int(outputs[name])

    def initial_outputs(self) -> None:
        model = self.prepare()
        self._publish(model.outputs(model.initial_state(self.values, self.start_time)))

    def start(self) -> None:
        model = self.prepare()
        self.state = model.initial_state(self.values, self.start_time)
        self._publish(model.outputs(self.state))
        self.info(f"initial state: {model.describe(self.state)}")

    def follow_inputs(self) -> None:
        """The outputs of direct feedthrough for the inputs set since the last doStep, at the current time."""
        self.state = self.model.with_inputs(self.state, self.values, self.time)
        self._publish(self.model.outputs(self.state))
        self._dirty = False

    def advance(self, t: float, h: float) -> None:
        self.state = self.model.step(self.state, self.values, t, h)
        self._publish(self.model.outputs(self.state))

    def capture(self):
        # A model's state is a value (a step makes a new one and never writes into the old one),
        # so the saved state is the live one: no copies on a master's get/set in every iteration.
        return self.state

    def restore(self, state) -> None:
        """Continue from ``state``, what :meth:`capture` returned (None: a state taken before
        initialization ended), or its deserialised fields."""
        if state is None:
            self.state = None
            return
        model = self.prepare()
        self.state = model.state_from_fields(state.fields) if isinstance(state, SerializedFields) else state

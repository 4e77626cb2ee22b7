"""The protocol every FMU model follows, so that its slave is a variable table and nothing else.

A model package (``catenary_fmu``, ``pantograph_fmu``, …) offers a class with

- ``from_parameters(p, log)``: the model for a parameter set (``modelkit.parameters``);
  ``log`` has ``info(message)`` and ``warn_once(key, message)``;
- ``initial_state(inputs, t)``: the state at the start time ``t``, from the inputs at
  the end of initialization (a mapping that holds at least the inputs, by name);
- ``step(state, inputs, t, h)``: the state one communication step ``h`` after ``t``,
  the inputs being their values at the end of the step. A step makes a new state and
  never writes into the one it was given, so a state is a *value*: a saved state is a
  reference, and stepping on from it again gives the same numbers bit for bit;
- ``outputs(state)``: the outputs' values in the state, by name (a list for an output
  declared with a size);
- ``state_from_fields(fields)``: the state back from its serialised form (dataclasses
  come back as dicts of their fields, tuples as lists);
- ``describe(state)``: a line for the log about the initial state.

A model with outputs of *direct feedthrough* (they depend on the inputs of the same instant,
as a force table's force on the height it is read at; its slave declares them with
``Output(..., feedthrough=(input names))``) also offers

- ``with_inputs(state, inputs, t)``: the state at the same time ``t`` for inputs that changed
  since ``state`` was made. The slave calls it when an input was set after the last step and
  an output is read (FMI 2.0: ``fmi2GetReal`` after ``fmi2SetReal`` gives the outputs for the
  new inputs, with no ``fmi2DoStep``). Like ``step`` it makes a new state and never writes into
  the old one (a saved state stays valid); the outputs that do not feed through come out as
  they were, and ``step`` from it continues as from ``state`` with the same inputs.

A failure the message explains (a bad input, a step that may succeed smaller) raises a
:class:`~modelkit.errors.ModelError`; :class:`StepMayShrink` says that a smaller step may
succeed. The physics stays plain numpy code, and the model runs without FMI:

>>> from types import SimpleNamespace
>>> class Decay:  # dx/dt = -x/tau with an input u added, explicit Euler
...     def __init__(self, tau): self.tau = tau
...     @classmethod
...     def from_parameters(cls, p, log): return cls(p["tau_s"])
...     def initial_state(self, inputs, t): return (inputs["u"],)
...     def step(self, state, inputs, t, h): return (state[0] + h * (inputs["u"] - state[0] / self.tau),)
...     def outputs(self, state): return {"x": state[0]}
...     def state_from_fields(self, fields): return tuple(fields)
...     def describe(self, state): return f"x = {state[0]}"
>>> model = Decay.from_parameters({"tau_s": 1.0}, log=None)
>>> state = model.initial_state({"u": 1.0}, t=0.0)
>>> model.outputs(model.step(state, {"u": 0.0}, t=0.0, h=0.5))
{'x': 0.5}

A gain y = k·u feeds its input through; its state is the input it was last given:

>>> class Gain:
...     def __init__(self, k): self.k = k
...     def initial_state(self, inputs, t): return finite_input(inputs, "u")
...     def step(self, state, inputs, t, h): return finite_input(inputs, "u")
...     def with_inputs(self, state, inputs, t): return finite_input(inputs, "u")
...     def outputs(self, state): return {"y": self.k * state}
>>> gain = Gain(3.0)
>>> state = gain.initial_state({"u": 1.0}, t=0.0)
>>> gain.outputs(gain.with_inputs(state, {"u": 2.0}, t=0.0)), gain.outputs(state)
({'y': 6.0}, {'y': 3.0})
"""
from __future__ import annotations

import math
from collections import OrderedDict
from typing import Any, Callable, Mapping, Protocol

from .errors import ModelError


class StepMayShrink(ModelError):
    """A step that failed where a smaller one may succeed (an iteration that did not settle)."""


def finite_input(inputs: Mapping[str, float], name: str) -> float:
    """The input ``name``, refused with its name unless it is a finite number.

    >>> finite_input({"force_N": float("nan")}, "force_N")
    Traceback (most recent call last):
    ...
    modelkit.errors.ModelError: force_N = nan is not a finite number
    """
    value = inputs[name]
    if not math.isfinite(value):
        raise ModelError(f"{name} = {value!r} is not a finite number")
    return value


class Log(Protocol):
    def info(self, message: str) -> None: ...

    def warn_once(self, key: str, message: str) -> None: ...


class Model(Protocol):
    @classmethod
    def from_parameters(cls, p, log: Log) -> "Model": ...

    def initial_state(self, inputs: Mapping[str, float], t: float) -> Any: ...

    def step(self, state: Any, inputs: Mapping[str, float], t: float, h: float) -> Any: ...

    def outputs(self, state: Any) -> Mapping[str, Any]: ...

    def state_from_fields(self, fields: Any) -> Any: ...

    def describe(self, state: Any) -> str: ...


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

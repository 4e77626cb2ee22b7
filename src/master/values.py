"""Values of FMI variables: parsed from SSP text, checked and converted for a variable, and who may be set.

One set of rules for the values of an SSD's parameter bindings, of the master's own
annotation and of ``parameter_overrides`` (``pantocat run --set``).

>>> parse_value("1e-3", "Real"), parse_value("true", "Boolean"), coerce("3", "Integer", what="n")
(0.001, True, 3)
"""
from __future__ import annotations

from typing import Any

from .errors import InvalidScenarioError, TypeMismatchError, UnknownParameterError

TYPES = ("Real", "Integer", "Boolean", "String")


def parse_value(text: str | None, type_: str, *, file=None, element=None, name=None):
    """Convert an attribute value to the Python value of the FMI type."""
    try:
        if text is None:
            raise ValueError
        if type_ == "Real":
            return float(text)
        if type_ in ("Integer", "Enumeration"):
            return int(text.strip())
        if type_ == "Boolean":
            t = text.strip().lower()
            if t in ("true", "1"):
                return True
            if t in ("false", "0"):
                return False
            raise ValueError
        if type_ == "String":
            return text
    except (TypeError, ValueError):
        pass
    of = f" for '{name}'" if name else ""
    raise InvalidScenarioError(f"value {text!r}{of} is not a valid {type_}", file=file,
                               element=element, name=name)


def coerce(value: Any, type_: str, *, what: str, file=None, element=None):
    """Check/convert a Python value for a variable of FMI type ``type_``."""
    if isinstance(value, str) and type_ != "String":
        return parse_value(value, type_, file=file, element=element, name=what)
    ok = {
        "Real": isinstance(value, (int, float)) and not isinstance(value, bool),
        "Integer": isinstance(value, int) and not isinstance(value, bool),
        "Enumeration": isinstance(value, int) and not isinstance(value, bool),
        "Boolean": isinstance(value, bool),
        "String": isinstance(value, str),
    }.get(type_, False)
    if not ok:
        raise TypeMismatchError(
            f"'{what}' is a {type_} variable; got {type(value).__name__} {value!r}",
            file=file, element=element, name=what)
    return float(value) if type_ == "Real" else value


def settable(variable) -> bool:
    """May be set before initialization (FMI 2.0: variability != constant and
    initial exact/approx; inputs and parameters always)."""
    if variable.variability == "constant":
        return False
    if variable.causality in ("parameter", "input"):
        return True
    return variable.initial in ("exact", "approx")


def settable_variable(component, name: str, *, qualified: str, file=None, element=None):
    """The variable ``name`` of ``component`` if a value may be bound to it, else the error naming it."""
    variable = component.variables.get(name)
    if variable is None:
        raise UnknownParameterError(
            f"component '{component.name}' (FMU '{component.source}') has no variable '{name}'",
            file=file, element=element, name=qualified)
    if not settable(variable):
        raise InvalidScenarioError(
            f"'{qualified}' cannot be set before initialization (causality {variable.causality}, "
            f"variability {variable.variability}, initial {variable.initial})",
            file=file, element=element, name=qualified)
    return variable

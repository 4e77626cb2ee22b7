"""Parameter files: TOML, one per model, with unit, source and bounds beside each value.

A parameter file holds tables of entries of the form::

    [contact_wire]
    tension_N = { value = 20000.0, positive = true, source = "EN 50318:2002 [lit]" }

The key carries the unit (``_N``, ``_m``, ``_kg_per_m``); ``source`` says where the
value comes from; ``positive``, ``min``, ``max`` and ``choices`` bound what a user may
set. Parameters are addressed by their dotted name (``contact_wire.tension_N``).

>>> import tomllib
>>> p = ParameterSet.from_toml_text('[a]\\nx_m = { value = 1.5, positive = true, source = "s" }')
>>> p.override("a.x_m", "2.5")
>>> p["a.x_m"]
2.5
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

from .errors import ModelError


class ParameterError(ModelError, ValueError):
    """A parameter file or an override that cannot be used; the message names the key."""


@dataclass
class Parameter:
    name: str
    value: Any
    source: str
    positive: bool = False
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple | None = None

    def check(self, value: Any) -> Any:
        """Return ``value`` converted to this parameter's type, or raise ParameterError."""
        value = _coerce(self.name, self.value, value)
        numbers = value if isinstance(value, list) else [value]
        for v in numbers:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                continue
            if not math.isfinite(v):
                raise ParameterError(f"parameter '{self.name}': {v} is not a finite number")
            if self.positive and v <= 0:
                raise ParameterError(f"parameter '{self.name}' must be positive (got {v})")
            if self.minimum is not None and v < self.minimum:
                raise ParameterError(f"parameter '{self.name}' must be >= {self.minimum} (got {v})")
            if self.maximum is not None and v > self.maximum:
                raise ParameterError(f"parameter '{self.name}' must be <= {self.maximum} (got {v})")
        if self.choices is not None and value not in self.choices:
            raise ParameterError(
                f"parameter '{self.name}' must be one of {', '.join(map(str, self.choices))} (got {value!r})")
        return value


def _type_name(value: Any) -> str:
    """The type of ``value`` with its article, for messages."""
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string", list: "a list"}.get(
        type(value), f"a {type(value).__name__}")


def _coerce(name: str, default: Any, value: Any) -> Any:
    """Convert ``value`` (possibly command-line text) to the type of ``default``."""
    if isinstance(value, str) and not isinstance(default, str):
        text = value.strip()
        try:
            if isinstance(default, bool):
                lowered = text.lower()
                if lowered not in ("true", "false", "1", "0", "yes", "no"):
                    raise ValueError
                return lowered in ("true", "1", "yes")
            if isinstance(default, int):
                return int(text)
            if isinstance(default, float):
                return float(text)
            if isinstance(default, list):
                value = tomllib.loads(f"v = {text}")["v"]
        except (ValueError, tomllib.TOMLDecodeError):
            raise ParameterError(
                f"parameter '{name}' expects {_type_name(default)}, got {value!r}") from None
    if isinstance(default, bool) != isinstance(value, bool):
        raise ParameterError(f"parameter '{name}' expects {_type_name(default)}, got {value!r}")
    if isinstance(default, float) and isinstance(value, int):
        return float(value)
    if isinstance(default, int) and not isinstance(default, bool) and isinstance(value, float) and value.is_integer():
        return int(value)
    if isinstance(default, list):
        if not isinstance(value, list):
            raise ParameterError(f"parameter '{name}' expects a list, got {value!r}")
        if default and isinstance(default[0], float):
            return [_coerce(f"{name}[{i}]", 0.0, v) for i, v in enumerate(value)]
        return value
    if type(value) is not type(default):
        raise ParameterError(f"parameter '{name}' expects {_type_name(default)}, got {value!r}")
    return value


@dataclass
class ParameterSet(Mapping[str, Any]):
    """The parameters of one model, by dotted name, with their current values."""

    entries: dict[str, Parameter] = field(default_factory=dict)
    origin: str = "<text>"

    @classmethod
    def from_file(cls, path: str | Path) -> "ParameterSet":
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as err:
            raise ParameterError(f"{path}: cannot read parameter file ({err.strerror})") from None
        return cls.from_toml_text(text, origin=str(path))

    @classmethod
    def from_toml_text(cls, text: str, origin: str = "<text>") -> "ParameterSet":
        try:
            tree = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise ParameterError(f"{origin}: not a valid TOML file ({err})") from None
        entries: dict[str, Parameter] = {}
        _collect(tree, "", entries, origin)
        return cls(entries, origin)

    def __getitem__(self, name: str) -> Any:
        return self.entry(name).value

    def __iter__(self):
        return iter(self.entries)

    def __len__(self) -> int:
        return len(self.entries)

    def entry(self, name: str) -> Parameter:
        try:
            return self.entries[name]
        except KeyError:
            close = [k for k in self.entries if k.split(".")[-1] == name.split(".")[-1]]
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            raise ParameterError(f"unknown parameter '{name}' in {self.origin}{hint}") from None

    def override(self, name: str, value: Any) -> None:
        """Set ``name`` to ``value`` (text from the command line or a Python value), checked."""
        entry = self.entry(name)
        entry.value = entry.check(value)

    def copy(self) -> "ParameterSet":
        return ParameterSet({k: Parameter(**vars(v)) for k, v in self.entries.items()}, self.origin)

    def with_overrides(self, overrides: Mapping[str, Any]) -> "ParameterSet":
        new = self.copy()
        for name, value in overrides.items():
            new.override(name, value)
        return new

    def as_dict(self) -> dict[str, Any]:
        return {k: v.value for k, v in self.entries.items()}

    def sources(self) -> Iterable[tuple[str, Any, str]]:
        return ((k, v.value, v.source) for k, v in self.entries.items())


def _collect(tree: Mapping[str, Any], prefix: str, out: dict[str, Parameter], origin: str) -> None:
    for key, item in tree.items():
        name = f"{prefix}{key}"
        if not isinstance(item, dict):
            raise ParameterError(f"{origin}: '{name}' must be a table with 'value' and 'source'")
        if "value" not in item:
            _collect(item, f"{name}.", out, origin)
            continue
        unknown = set(item) - {"value", "source", "positive", "min", "max", "choices"}
        if unknown:
            raise ParameterError(f"{origin}: '{name}' has unknown field(s) {', '.join(sorted(unknown))}")
        if "source" not in item:
            raise ParameterError(f"{origin}: '{name}' has no 'source'")
        entry = Parameter(name=name, value=item["value"], source=item["source"],
                          positive=item.get("positive", False), minimum=item.get("min"),
                          maximum=item.get("max"),
                          choices=tuple(item["choices"]) if "choices" in item else None)
        entry.value = entry.check(entry.value)
        out[name] = entry


def parse_assignment(text: str) -> tuple[str, str]:
    """Split a ``name=value`` command-line override."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise ParameterError(f"override '{text}' is not of the form name=value")
    return name.strip(), value.strip()

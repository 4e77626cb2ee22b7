"""An FMU's saved state (what ``fmi2GetFMUstate`` hands out) and its byte form for serialisation.

The byte form is an ``.npz`` with a JSON header (no pickle): plain values, numpy arrays,
and lists, dicts or dataclasses of them.

>>> import numpy as np
>>> back = state_from_bytes(state_to_bytes({"x": np.arange(3.0), "n": 2, "parts": (1.5, "a")}))
>>> back["x"].tolist(), back["n"], back["parts"]
([0.0, 1.0, 2.0], 2, [1.5, 'a'])
"""
from __future__ import annotations

import dataclasses
import io
import json
from typing import Any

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
    parameter copy, the model's state values, see ``ModelSlave.capture``); only the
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
        """The state :meth:`as_dict` gave, back from ``state_from_bytes``: the model's state as its fields."""
        state = cls(**{name: values[name] for name in cls.__slots__})
        if state.model_state is not None:
            state.model_state = SerializedFields(state.model_state)
        return state


class SerializedFields:
    """A model's state read back from bytes: its fields, for the model's ``state_from_fields``
    (dataclasses come back as dicts of their fields, tuples as lists)."""
    __slots__ = ("fields",)

    def __init__(self, fields):
        self.fields = fields

"""Many arrays in one buffer, so that a compiled kernel takes one argument for all of them.

numba's dispatcher checks the type of every argument of every call and unboxes it, some 50 ns
an array: ``kernels.step`` took 61 arguments, 3.0 µs a call for an empty compiled function
with the same arguments against 0.24 µs for two (``make bench`` section 2b measures the
step's Python). :class:`Packed` lays arrays of one dtype end to end in one buffer and notes in
``layout`` where each field is; compiled code takes views of the fields (:func:`vector`,
:func:`matrix`, :func:`cube`, :func:`blocks`, by the field's number), Python code the same views
as ``views[field]``. Each field starts at a multiple of 8 items (64 bytes for float64), as a
vectorised loop over it prefers.

>>> from enum import IntEnum
>>> Field = IntEnum("Field", [("A", 0), ("B", 1)])
>>> packed = Packed(np.float64, {Field.A: np.arange(3.0), Field.B: (2, 2)})
>>> packed.views[Field.B][:] = 7.0
>>> matrix(packed.buffer, packed.layout, Field.B).tolist(), vector(packed.buffer, packed.layout, Field.A).tolist()
([[7.0, 7.0], [7.0, 7.0]], [0.0, 1.0, 2.0])
"""
from __future__ import annotations

from enum import IntEnum

import numpy as np
from numba import njit

ALIGNMENT = 8   # items: a field starts at a multiple of this
MAX_DIMENSIONS = 4


class Packed:
    """Arrays of one dtype in one buffer: ``fields`` maps each member of an IntEnum (all of them,
    numbered 0, 1, …) to an array, copied in, or a shape, work space left uninitialised."""

    def __init__(self, dtype, fields: dict[IntEnum, np.ndarray | tuple[int, ...]]):
        members = sorted(fields)
        if [int(m) for m in members] != list(range(len(members))) or set(members) != set(type(members[0])):
            raise ValueError(f"a packed buffer needs every field of {type(members[0]).__name__}, numbered "
                             f"0, 1, …: got {[m.name for m in members]}")
        shapes = {m: tuple(np.shape(v)) if isinstance(v, np.ndarray) else tuple(v) for m, v in fields.items()}
        self.layout = np.ones((len(members), 1 + MAX_DIMENSIONS), np.int64)
        start = 0
        for m in members:
            shape = shapes[m]
            if len(shape) > MAX_DIMENSIONS:
                raise ValueError(f"packed field {m.name} has {len(shape)} dimensions (at most {MAX_DIMENSIONS})")
            self.layout[m, 0] = start
            self.layout[m, 1:1 + len(shape)] = shape
            start += -(-int(np.prod(shape, dtype=np.int64)) // ALIGNMENT) * ALIGNMENT
        self.buffer = np.zeros(start, dtype)
        self.views = {}
        for m in members:
            shape, first = shapes[m], self.layout[m, 0]
            view = self.buffer[first:first + int(np.prod(shape, dtype=np.int64))].reshape(shape)
            if isinstance(fields[m], np.ndarray):
                view[...] = fields[m]
            self.views[m] = view


@njit(cache=True, inline="always")
def vector(buffer, layout, field):  # pragma: no cover - compiled
    """Field ``field`` of a :class:`Packed` buffer as a 1-d array."""
    start = layout[field, 0]
    return buffer[start:start + layout[field, 1]]


@njit(cache=True, inline="always")
def matrix(buffer, layout, field):  # pragma: no cover - compiled
    """Field ``field`` of a :class:`Packed` buffer as a 2-d array."""
    start, rows, cols = layout[field, 0], layout[field, 1], layout[field, 2]
    return buffer[start:start + rows * cols].reshape((rows, cols))


@njit(cache=True, inline="always")
def cube(buffer, layout, field):  # pragma: no cover - compiled
    """Field ``field`` of a :class:`Packed` buffer as a 3-d array."""
    start, n0, n1, n2 = layout[field, 0], layout[field, 1], layout[field, 2], layout[field, 3]
    return buffer[start:start + n0 * n1 * n2].reshape((n0, n1, n2))


@njit(cache=True, inline="always")
def blocks(buffer, layout, field):  # pragma: no cover - compiled
    """Field ``field`` of a :class:`Packed` buffer as a 4-d array (the solver's factors)."""
    start, n0, n1, n2, n3 = layout[field, 0], layout[field, 1], layout[field, 2], layout[field, 3], layout[field, 4]
    return buffer[start:start + n0 * n1 * n2 * n3].reshape((n0, n1, n2, n3))

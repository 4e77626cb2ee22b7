"""catenary_fmu.packing: arrays packed in one buffer, read back in compiled code."""
from __future__ import annotations

from enum import IntEnum

import numpy as np
import pytest
from numba import njit

from catenary_fmu.packing import ALIGNMENT, Packed, blocks, cube, matrix, vector

Field = IntEnum("Field", [("ONE", 0), ("TWO", 1), ("THREE", 2), ("FOUR", 3), ("WORK", 4)])


@njit
def read_back(buffer, layout):
    return (vector(buffer, layout, Field.ONE), matrix(buffer, layout, Field.TWO), cube(buffer, layout, Field.THREE),
            blocks(buffer, layout, Field.FOUR), matrix(buffer, layout, Field.WORK))


def test_fields_read_back_in_compiled_code_are_views_of_the_arrays_packed():
    rng = np.random.default_rng(0)
    arrays = {Field.ONE: rng.standard_normal(5), Field.TWO: rng.standard_normal((3, 7)),
              Field.THREE: rng.standard_normal((2, 3, 5)), Field.FOUR: rng.standard_normal((0, 2, 4, 4))}
    packed = Packed(np.float64, {**arrays, Field.WORK: (2, 3)})
    back = read_back(packed.buffer, packed.layout)
    for field, array in arrays.items():
        assert np.array_equal(back[field], array) and back[field].shape == array.shape
        assert np.array_equal(packed.views[field], array)
    assert back[Field.WORK].shape == (2, 3)
    back[Field.WORK][1, 2] = 5.0                  # the compiled views and the Python ones share the buffer
    assert packed.views[Field.WORK][1, 2] == 5.0
    assert all(start % ALIGNMENT == 0 for start in packed.layout[:, 0])


def test_a_pack_without_every_field_is_refused_by_name():
    with pytest.raises(ValueError, match=r"every field of Field.*\['ONE', 'THREE'\]"):
        Packed(np.float64, {Field.ONE: np.zeros(2), Field.THREE: (2, 2)})
    with pytest.raises(ValueError, match="packed field ONE has 5 dimensions"):
        Packed(np.float64, {**{f: (1,) for f in Field}, Field.ONE: (1, 1, 1, 1, 1)})

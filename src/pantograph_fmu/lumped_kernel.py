"""The EN 50318 pantograph's tabulated step (``lumped.PantographDynamics``) compiled.

The step of the linear two-mass model is affine in its state s = (q, v, a) and its loads:

    s₁ = T s + f₀ p₀ + c + E₀ e₀ + E₁ e₁ + f₁ p₁

(T the transition matrix, f₀, f₁ the contact force at the step's start and end, e₀, e₁ the
external load there, ``LumpedPantograph.external_load``). The part without f₁ is the free step,
whose head position and the head's compliance -p₁[0] the catenary's contact solve takes. In numpy
this was a 6 x 6 matrix-vector product and a few small arrays, about a microsecond each; compiled,
it is a call. The table holds T, p₀, c, p₁, E₀ and E₁ side by side (``TABLE_COLUMNS``).

The sums run in the order in which OpenBLAS's ``dgemv`` kernel for this project's machine (SkylakeX,
what numpy's ``T @ s`` called there) sums them, its fused multiply-add included, so the numbers are
those of the numpy code before this module, bit for bit, on that machine (checked there: 15 000 random
steps of the three integrators with loads on and off, and whole standalone runs at 250 and 300 km/h).
``tests/test_pantograph_kernel.py`` compares them to round-off only: on another processor numpy's own
order may differ in the last bit.

>>> import numpy as np
>>> table = np.zeros((STATE, TABLE_COLUMNS)); table[:, TRANSITION:TRANSITION + STATE] = np.eye(STATE)
>>> table[:, NEW_FORCE] = -1.0                 # every unknown moved down by the new contact force
>>> new = np.empty(STATE)
>>> step(table, np.arange(6.0), 0.0, 2.0, NO_EXTERNAL, NO_EXTERNAL, new)
>>> new.tolist()
[-2.0, -1.0, 0.0, 1.0, 2.0, 3.0]
"""
from __future__ import annotations

import numpy as np
from numba import njit, types
from numba.extending import intrinsic

STATE = 6             # head and frame position, velocity, acceleration
EXTERNAL = 2          # the external load on the head and on the frame
# the table's columns: T, then the responses to f₀, the constant, to f₁, to e₀ (2), to e₁ (2)
TRANSITION, OLD_FORCE, CONSTANT, NEW_FORCE, OLD_EXTERNAL, NEW_EXTERNAL, TABLE_COLUMNS = 0, 6, 7, 8, 9, 11, 13
NO_EXTERNAL = np.zeros(0)  # an external load that is not there (none connected: the EN 50318 case)


@intrinsic
def _fused_multiply_add(typingctx, a, b, c):
    """a b + c rounded once (LLVM's fma: the processor's instruction, or exact in software)."""
    signature = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, sig, args):
        return builder.fma(*args)

    return signature, codegen


@njit(cache=True)
def _transition_row(table, i, state):
    """(T s)_i, summed as OpenBLAS's dgemv kernel sums a row of six (see the module's docstring)."""
    t = table[i]
    return (((t[0] * state[0] + t[2] * state[2]) + (t[1] * state[1] + t[3] * state[3]))
            + _fused_multiply_add(t[4], state[4], t[5] * state[5]))


@njit(cache=True)
def _external_row(table, i, column, external):
    """(E e)_i for the two columns of E from ``column``, summed as OpenBLAS's dgemv kernel sums a row of two."""
    return _fused_multiply_add(table[i, column], external[0], table[i, column + 1] * external[1])


@njit(cache=True)
def free_step(table, state, old_force, old_external, new_external, free):
    """The step without the contact force at its end into ``free``: T s + f₀ p₀ + c (+ E₀ e₀, + E₁ e₁
    where the external loads have EXTERNAL entries; NO_EXTERNAL: none)."""
    for i in range(STATE):
        value = (_transition_row(table, i, state) + table[i, OLD_FORCE] * old_force) + table[i, CONSTANT]
        if old_external.size:
            value += _external_row(table, i, OLD_EXTERNAL, old_external)
        if new_external.size:
            value += _external_row(table, i, NEW_EXTERNAL, new_external)
        free[i] = value


@njit(cache=True)
def finish(table, free, new_force, new):
    """The step's end from its free step and the contact force at its end: free + f₁ p₁."""
    for i in range(STATE):
        new[i] = free[i] + table[i, NEW_FORCE] * new_force


@njit(cache=True)
def step(table, state, old_force, new_force, old_external, new_external, new):
    """One whole step into ``new`` (``free_step``, then ``finish``)."""
    free_step(table, state, old_force, old_external, new_external, new)
    finish(table, new, new_force, new)


@njit(cache=True)
def finish_record_and_predict(table, motion, free, contact_force, record, row, time, position, wire_height, uplift,
                              lateral_position, iterations, displacement, arm_dofs, static_arms):
    """The standalone run's work after the catenary's step (``pantocat.standalone``): the pantograph's
    step finished with ``contact_force`` into ``motion``; the record's ``row``: time, position, contact
    force, wire height, uplift, lateral position, head height, frame height, iterations, then the arm
    uplifts (``displacement`` at ``arm_dofs`` less ``static_arms``); and the next step's free step
    into ``free`` (no external load). Returns the head's free position."""
    finish(table, free, contact_force, motion)
    r = record[row]
    r[0], r[1], r[2], r[3], r[4], r[5] = time, position, contact_force, wire_height, uplift, lateral_position
    r[6], r[7], r[8] = motion[0], motion[1], iterations
    for k in range(arm_dofs.size):
        r[9 + k] = displacement[arm_dofs[k]] - static_arms[k]
    free_step(table, motion, contact_force, NO_EXTERNAL, NO_EXTERNAL, free)
    return free[0]

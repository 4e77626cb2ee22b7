"""Compact storage of the catenary's matrices: the wires as chains of 2×2 blocks, and point couplings.

Each wire in each plane (messenger and contact wire, vertical and lateral) is a chain of
Hermite beam elements: its unknowns at a node position are a displacement and its slope, a
pair (2p, 2p + 1) of the position's eight (:mod:`catenary_fmu.geometry`), and an element
joins the pairs of two neighbouring positions. Row j = 8i + r of such a matrix holds its own
pair and the same pair of the positions before and after: six numbers (columns 8(i−1) + 2p,
8(i−1) + 2p + 1, 8i + 2p, …, 8(i+1) + 2p + 1 with 2p = r & 6). The matrices are symmetric, so
four are stored, as four streams over the rows: ``pairs[0:2, PAD + j]`` its own pair's,
``pairs[2:4, PAD + j]`` the next position's (zero at the end); the previous position's are
those of the rows before, A[j, 8(i−1) + 2p + s] = pairs[2 + (r & 1), PAD + 8(i−1) + 2p + s],
and also kept laid out by row j (``previous``), so that a product reads index j of every
stream for row j and vectorises over the rows.
Whatever else a position couples, the droppers (messenger to contact wire) and the steady arms
(vertical to lateral), is a short list of point entries by position. A product then reads six numbers a row in one
pass (a matrix stored by its 11 or 13 diagonals reads that many, half of them zeros, in as
many passes), and adds each row's terms in ascending column order, as a product by diagonals
and scipy's CSR product do.

>>> import numpy as np, scipy.sparse as sp
>>> pair = sp.csr_matrix(np.array([[2.0, 1.0], [1.0, 3.0]]))
>>> a = sp.kron(sp.diags([1.0, 4.0, 1.0], [-1, 0, 1], shape=(3, 3)), sp.kron(sp.eye(4), pair)).tolil()
>>> a[0, 2] = a[2, 0] = -1.0  # a point coupling of two pairs of the first position
>>> a = a.tocsr()
>>> chains, x = by_chains(a), np.arange(24.0)
>>> out, work = np.empty(24), np.empty((2, 24 + 16))
>>> multiply_into(chains, x, work, out)
>>> bool(np.array_equal(out, a @ x))
True
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from numba import njit

from .geometry import DOFS_PER_NODE

PAD = DOFS_PER_NODE  # a product's operand holds a position of zeros before the first and after the last


class Chains(NamedTuple):
    """A matrix as :func:`by_chains` stores it."""
    pairs: np.ndarray         # (4, PAD + n): row j's entries in its pair's columns at positions i and i+1
    previous: np.ndarray      # (2, n): row j's entries in its pair's columns at position i−1 (pairs' rows
                              # 2 and 3 of the row before, laid out by row j: zero at the first position)
    point_start: np.ndarray   # (n_positions + 1,): position i's point entries are [point_start[i], point_start[i+1])
    point_rows: np.ndarray    # point entries by row, then column
    point_cols: np.ndarray
    point_values: np.ndarray


def by_chains(matrix: sp.spmatrix) -> Chains:
    """``matrix`` (n × n, n a multiple of 8, symmetric) in chain storage; a ``ValueError`` names
    an entry that couples different pairs of two different positions, which the storage cannot
    hold, or says that the matrix is not exactly symmetric."""
    asymmetry = sp.csr_matrix(matrix) - sp.csr_matrix(matrix).T
    asymmetry.eliminate_zeros()
    if asymmetry.nnz:
        raise ValueError("chain storage holds symmetric matrices only (A differs from its transpose)")
    coo = sp.coo_matrix(matrix)
    coo.sum_duplicates()
    n = coo.shape[0]
    if n % DOFS_PER_NODE or coo.shape[1] != n:
        raise ValueError(f"a chain matrix is square with a multiple of {DOFS_PER_NODE} rows (got {coo.shape})")
    keep = coo.data != 0
    rows, cols, values = coo.row[keep].astype(np.int64), coo.col[keep].astype(np.int64), coo.data[keep]
    step = cols // DOFS_PER_NODE - rows // DOFS_PER_NODE
    same_pair = (cols % DOFS_PER_NODE) // 2 == (rows % DOFS_PER_NODE) // 2
    in_pairs = same_pair & (np.abs(step) <= 1)
    point = ~same_pair & (step == 0)
    stray = ~(in_pairs | point)
    if np.any(stray):
        k = int(np.argmax(stray))
        raise ValueError(f"entry ({rows[k]}, {cols[k]}) couples different pairs of two node positions: "
                         f"not a chain matrix")
    kept = in_pairs & (step >= 0)
    pairs = np.zeros((4, PAD + n))
    pairs[2 * step[kept] + cols[kept] % 2, PAD + rows[kept]] = values[kept]
    order = np.lexsort((cols[point], rows[point]))
    point_rows, point_cols, point_values = rows[point][order], cols[point][order], values[point][order]
    point_start = np.searchsorted(point_rows // DOFS_PER_NODE, np.arange(n // DOFS_PER_NODE + 1)).astype(np.int64)
    return Chains(pairs, previous_position(pairs), point_start, point_rows, point_cols, point_values)


def previous_position(pairs: np.ndarray) -> np.ndarray:
    """Row j's entries in its pair's columns at the position before, (2, n), from ``pairs``: by
    symmetry those of the previous position's row of the same pair, A[j, 8(i−1) + 2p + s] =
    pairs[2 + (j & 1), PAD + 8(i−1) + 2p + s], each row's two beside it so that a product reads
    one index of every stream for a row."""
    n = pairs.shape[1] - PAD
    rows = np.arange(n)
    first = PAD + (rows & ~1) - DOFS_PER_NODE  # the previous position's first column of row j's pair
    return np.ascontiguousarray(np.stack([pairs[2 + (rows & 1), first], pairs[2 + (rows & 1), first + 1]]))


@njit(cache=True, inline="always")
def spread_pair(work, q, u_low, u_high):  # pragma: no cover - compiled
    """The operand's values at the pair (q, q + 1) into ``work`` (2, n + 2 PAD) as
    :func:`accumulate` reads them: work[s, PAD + j] = u_(j & ~1) + s, each row facing its pair."""
    work[0, PAD + q] = work[0, PAD + q + 1] = u_low
    work[1, PAD + q] = work[1, PAD + q + 1] = u_high


@njit(cache=True, inline="always")
def clear_ends(work):  # pragma: no cover - compiled
    """The zero positions before the first and after the last of an operand in ``work``."""
    end = work.shape[1] - PAD
    for s in range(2):
        for r in range(PAD):
            work[s, r] = 0.0
            work[s, end + r] = 0.0


@njit(cache=True, boundscheck=False)
def _add_plain_rows(out, previous, pairs, work, start, stop):  # pragma: no cover - compiled
    """out[j] += A[j] u for the rows ``start`` ≤ j < ``stop`` without their point entries.

    Row j's terms are at index j of each stream: the previous position's coefficients
    (``previous``) with the operand stored at j, its own at PAD + j with the operand at PAD + j,
    the next position's at PAD + j with the operand at j + 2 PAD. Each stream is sliced from the
    run's start so that the loop's index counts from zero: numba then needs no test for a
    negative index, and the loop vectorises (rows side by side, each row's sum in the same order).
    """
    rows = out[start:stop]
    previous_low, previous_high = previous[0, start:stop], previous[1, start:stop]
    own_low, own_high = pairs[0, start + PAD:stop + PAD], pairs[1, start + PAD:stop + PAD]
    next_low, next_high = pairs[2, start + PAD:stop + PAD], pairs[3, start + PAD:stop + PAD]
    before_low, before_high = work[0, start:stop], work[1, start:stop]
    own_u_low, own_u_high = work[0, start + PAD:stop + PAD], work[1, start + PAD:stop + PAD]
    after_low, after_high = work[0, start + 2 * PAD:stop + 2 * PAD], work[1, start + 2 * PAD:stop + 2 * PAD]
    for j in range(stop - start):
        rows[j] = (rows[j] + previous_low[j] * before_low[j] + previous_high[j] * before_high[j]
                   + own_low[j] * own_u_low[j] + own_high[j] * own_u_high[j]
                   + next_low[j] * after_low[j] + next_high[j] * after_high[j])


@njit(cache=True, boundscheck=False)
def accumulate(out, matrix, work):  # pragma: no cover - compiled
    """out += A u for A = ``matrix`` (:class:`Chains`), each row's terms in ascending column order,
    the operand u spread in ``work`` (:func:`spread_pair`).

    The rows of the few positions with point entries are summed first, row by row with their
    point entries merged in column order, and put aside; then every row as a plain one in one
    vectorised loop (:func:`_add_plain_rows`), and the rows put aside over theirs (one loop
    over all rows costs less than one for each run between those positions). The rows of
    arrays are taken once, outside the loops: inside them, each would cost two atomic reference
    counts.
    """
    pairs, previous, point_start, point_rows, point_cols, point_values = matrix
    own_low, own_high, next_low, next_high, e0, e1 = pairs[0], pairs[1], pairs[2], pairs[3], work[0], work[1]
    previous_low, previous_high = previous[0], previous[1]
    n_points = point_rows.size
    n_positions = 0  # with point entries
    k = 0
    while k < n_points:
        n_positions += 1
        k = point_start[point_rows[k] // DOFS_PER_NODE + 1]
    put_aside = np.empty(DOFS_PER_NODE * n_positions)
    k, row = 0, 0
    while k < n_points:
        i = point_rows[k] // DOFS_PER_NODE
        end = point_start[i + 1]
        for j in range(DOFS_PER_NODE * i, DOFS_PER_NODE * (i + 1)):
            first_column = j & ~1  # the first column of row j's pair
            acc = out[j] + previous_low[j] * e0[j] + previous_high[j] * e1[j]
            while k < end and point_rows[k] == j and point_cols[k] < first_column:
                c = point_cols[k]
                acc = acc + point_values[k] * (e1[PAD + c - 1] if c & 1 else e0[PAD + c])
                k += 1
            acc = acc + own_low[j + PAD] * e0[j + PAD] + own_high[j + PAD] * e1[j + PAD]
            while k < end and point_rows[k] == j:
                c = point_cols[k]
                acc = acc + point_values[k] * (e1[PAD + c - 1] if c & 1 else e0[PAD + c])
                k += 1
            put_aside[row] = acc + next_low[j + PAD] * e0[j + 2 * PAD] + next_high[j + PAD] * e1[j + 2 * PAD]
            row += 1
    _add_plain_rows(out, previous, pairs, work, 0, out.size)
    k, row = 0, 0
    while k < n_points:
        i = point_rows[k] // DOFS_PER_NODE
        for j in range(DOFS_PER_NODE * i, DOFS_PER_NODE * (i + 1)):
            out[j] = put_aside[row]
            row += 1
        k = point_start[i + 1]


@njit(cache=True, boundscheck=False)
def multiply_into(matrix, x, work, out):  # pragma: no cover - compiled
    """out = A x for A = ``matrix`` (:class:`Chains`); ``work`` (2, n + 16) is work space."""
    clear_ends(work)
    for q in range(0, x.size, 2):
        spread_pair(work, q, x[q], x[q + 1])
    out[:] = 0.0
    accumulate(out, matrix, work)

"""Block-tridiagonal solver for the catenary's matrices (blocks of 8 unknowns).

The unknowns of one node position form a block of 8 and the beam elements
couple only neighbouring positions, so the catenary's matrices are block
tridiagonal. LAPACK's banded solve (``dpbtrs``) runs a chain of short scalar
dot products; here each block row is an 8×8 matrix–vector product with
independent rows (``make bench`` compares both: 2–5 times faster here).
Away from the steady arms the blocks do not couple the vertical and lateral
planes: only their two diagonal 4×4 quarters are stored and multiplied (the
cross quarters only for the blocks that have them), each transposed so that
its four rows are computed side by side in vector registers.
Block elimination without pivoting is stable since the matrices are symmetric
positive definite (every Schur complement is too).

The vertical–lateral coupling at the steady arms decays geometrically through
the elimination and leaves subnormal numbers in the factors, which cost x86
processors some hundred cycles per operation; entries below 1e-30 of the
matrix's scale are set to zero, far below the rounding of the solve itself.

>>> import numpy as np, scipy.sparse as sp
>>> band = np.abs(np.subtract.outer(range(32), range(32))) < 8
>>> a = sp.csr_matrix(np.where(band, 1.0, 0.0) + 32 * np.eye(32))
>>> b = np.arange(32.0)
>>> bool(np.allclose(a @ BlockTridiagonal(a).solve(b), b))
True
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit

BLOCK = 8
NEGLIGIBLE = 1e-30


@njit(cache=True, inline="always")
def _quarter(m, y0, y1, y2, y3):  # pragma: no cover - compiled
    """The four rows of a 4×4 quarter times (y0, y1, y2, y3), ``m`` its transpose: row r is
    ((q_r0 y0 + q_r1 y1) + q_r2 y2) + q_r3 y3, the four rows independent (they vectorise)."""
    return (m[0, 0] * y0 + m[1, 0] * y1 + m[2, 0] * y2 + m[3, 0] * y3,
            m[0, 1] * y0 + m[1, 1] * y1 + m[2, 1] * y2 + m[3, 1] * y3,
            m[0, 2] * y0 + m[1, 2] * y1 + m[2, 2] * y2 + m[3, 2] * y3,
            m[0, 3] * y0 + m[1, 3] * y1 + m[2, 3] * y2 + m[3, 3] * y3)


@njit(cache=True, inline="always")
def _block_max(x, p):  # pragma: no cover - compiled
    """max |x[p:p+8]|."""
    return max(max(max(abs(x[p]), abs(x[p + 1])), max(abs(x[p + 2]), abs(x[p + 3]))),
               max(max(abs(x[p + 4]), abs(x[p + 5])), max(abs(x[p + 6]), abs(x[p + 7]))))


@njit(cache=True, inline="always")
def _solve_blocks(lower, diag_inv, upper, lower_cross, diag_inv_cross, upper_cross, cross, b, y, x, first, last,
                  local, forward, backward):  # pragma: no cover - compiled
    """The sweeps of :func:`solve_into` (``local`` False: every block, ``first`` = 0) or of
    :func:`solve_local_into`: if ``forward``, y from b (``y`` may be ``b``), if ``backward``, x
    from y (``x`` may be ``y``); returns the blocks written, (start, end)."""
    nb = diag_inv.shape[0]
    end = nb
    peak = 0.0
    if forward:
        q = first * 8
        for r in range(8):
            y[q + r] = b[q + r]
        if local:
            peak = _block_max(y, q)
    for i in range(first + 1, nb if forward else 0):
        p = (i - 1) * 8
        y0, y1, y2, y3, y4, y5, y6, y7 = y[p], y[p + 1], y[p + 2], y[p + 3], y[p + 4], y[p + 5], y[p + 6], y[p + 7]
        s0, s1, s2, s3 = _quarter(lower[i, 0], y0, y1, y2, y3)
        l0, l1, l2, l3 = _quarter(lower[i, 1], y4, y5, y6, y7)
        k = cross[i]
        if k >= 0:
            t0, t1, t2, t3 = _quarter(lower_cross[k, 0], y4, y5, y6, y7)
            s0, s1, s2, s3 = s0 + t0, s1 + t1, s2 + t2, s3 + t3
            t0, t1, t2, t3 = _quarter(lower_cross[k, 1], y0, y1, y2, y3)
            l0, l1, l2, l3 = l0 + t0, l1 + t1, l2 + t2, l3 + t3
        q = p + 8
        y[q], y[q + 1], y[q + 2], y[q + 3] = b[q] - s0, b[q + 1] - s1, b[q + 2] - s2, b[q + 3] - s3
        y[q + 4], y[q + 5], y[q + 6], y[q + 7] = b[q + 4] - l0, b[q + 5] - l1, b[q + 6] - l2, b[q + 7] - l3
        if local:
            size = _block_max(y, q)
            peak = max(peak, size)
            if i > last and size <= NEGLIGIBLE * peak:
                end = i + 1  # y beyond block i taken as zero
                break
    z0 = z1 = z2 = z3 = z4 = z5 = z6 = z7 = 0.0  # x_{i+1}, zero beyond the last block
    peak = 0.0
    start = 0
    for i in range(end - 1 if backward else -1, -1, -1):
        p = i * 8
        if i >= first:
            y0, y1, y2, y3, y4, y5, y6, y7 = y[p], y[p + 1], y[p + 2], y[p + 3], y[p + 4], y[p + 5], y[p + 6], y[p + 7]
        else:  # the forward sweep's y is zero before the load
            y0 = y1 = y2 = y3 = y4 = y5 = y6 = y7 = 0.0
        a0, a1, a2, a3 = _quarter(diag_inv[i, 0], y0, y1, y2, y3)
        c0, c1, c2, c3 = _quarter(upper[i, 0], z0, z1, z2, z3)
        s0, s1, s2, s3 = a0 - c0, a1 - c1, a2 - c2, a3 - c3
        a0, a1, a2, a3 = _quarter(diag_inv[i, 1], y4, y5, y6, y7)
        c0, c1, c2, c3 = _quarter(upper[i, 1], z4, z5, z6, z7)
        l0, l1, l2, l3 = a0 - c0, a1 - c1, a2 - c2, a3 - c3
        k = cross[i]
        if k >= 0:
            a0, a1, a2, a3 = _quarter(diag_inv_cross[k, 0], y4, y5, y6, y7)
            c0, c1, c2, c3 = _quarter(upper_cross[k, 0], z4, z5, z6, z7)
            s0, s1, s2, s3 = s0 + (a0 - c0), s1 + (a1 - c1), s2 + (a2 - c2), s3 + (a3 - c3)
            a0, a1, a2, a3 = _quarter(diag_inv_cross[k, 1], y0, y1, y2, y3)
            c0, c1, c2, c3 = _quarter(upper_cross[k, 1], z0, z1, z2, z3)
            l0, l1, l2, l3 = l0 + (a0 - c0), l1 + (a1 - c1), l2 + (a2 - c2), l3 + (a3 - c3)
        z0, z1, z2, z3, z4, z5, z6, z7 = s0, s1, s2, s3, l0, l1, l2, l3
        x[p], x[p + 1], x[p + 2], x[p + 3], x[p + 4], x[p + 5], x[p + 6], x[p + 7] = z0, z1, z2, z3, z4, z5, z6, z7
        if local and i < first:
            size = _block_max(x, p)
            peak = max(peak, size)
            if size <= NEGLIGIBLE * peak:
                start = i
                break
    return start, end


@njit(cache=True, boundscheck=False)
def solve_into(lower, diag_inv, upper, lower_cross, diag_inv_cross, upper_cross, cross, b,
               x):  # pragma: no cover - compiled
    """x = A⁻¹ b with A = L D U: forward y_i = b_i − L_i y_{i−1}, backward x_i = D_i⁻¹ y_i − U_i x_{i+1}.

    The factors as :meth:`BlockTridiagonal.factors` packs them: each block's two diagonal
    quarters (vertical, lateral), transposed, (nb, 2, 4, 4); the two cross quarters (vertical
    rows × lateral columns, then lateral × vertical) only of the blocks that have them, at
    ``cross[i]`` (−1 for none). A quarter's product is added after the diagonal quarter's.
    """
    _solve_blocks(lower, diag_inv, upper, lower_cross, diag_inv_cross, upper_cross, cross, b, x, x, 0, 0, False, True,
                  True)


@njit(cache=True, boundscheck=False)
def forward_into(lower, diag_inv, upper, lower_cross, diag_inv_cross, upper_cross, cross, b,
                 y):  # pragma: no cover - compiled
    """The forward sweep of :func:`solve_into` alone, into ``y`` (which may be ``b``)."""
    _solve_blocks(lower, diag_inv, upper, lower_cross, diag_inv_cross, upper_cross, cross, b, y, y, 0, 0, False, True,
                  False)


@njit(cache=True, boundscheck=False)
def backward_into(lower, diag_inv, upper, lower_cross, diag_inv_cross, upper_cross, cross, y,
                  x):  # pragma: no cover - compiled
    """The backward sweep of :func:`solve_into` alone, from the forward sweep's ``y`` into ``x``:
    a stepper keeps y of its last prediction, and a step repeated from the same state (a new head
    position at frozen time) costs this sweep only."""
    _solve_blocks(lower, diag_inv, upper, lower_cross, diag_inv_cross, upper_cross, cross, y, y, x, 0, 0, False, False,
                  True)


@njit(cache=True, boundscheck=False)
def solve_local_into(lower, diag_inv, upper, lower_cross, diag_inv_cross, upper_cross, cross, b, first, last,
                     x, window):  # pragma: no cover - compiled
    """x = A⁻¹ b for a load b that is zero outside blocks ``first``..``last``, where x matters.

    The catenary's effective matrices (mass-dominated at the time steps used) spread a local
    load over a few dozen blocks: its response decays by about a decade per block, and a whole
    solve of a unit load spends most of its time on subnormal numbers (some hundred cycles
    each on x86). Here both sweeps start at the load and stop at the first block whose
    values are all below NEGLIGIBLE times the largest so far; the blocks beyond are zero,
    as they are in the whole solve but for that negligible part (the rounding of the solve
    itself is 1e-16). Writes entries ``window[0]``..``window[1] − 1`` of ``x`` (whole blocks)
    and leaves the rest of ``x`` as it was.
    """
    start, end = _solve_blocks(lower, diag_inv, upper, lower_cross, diag_inv_cross, upper_cross, cross, b, x, x, first,
                               last, True, True, True)
    window[0], window[1] = start * 8, end * 8


def _diagonal_quarters(factor: np.ndarray) -> np.ndarray:
    """(nb, 2, 4, 4): each block's vertical and lateral diagonal quarter, transposed."""
    half = BLOCK // 2
    return np.ascontiguousarray(np.stack([factor[:, :half, :half], factor[:, half:, half:]], axis=1)
                                .transpose(0, 1, 3, 2))


def _cross_quarters(factor: np.ndarray) -> np.ndarray:
    """(k, 2, 4, 4) for k blocks: vertical × lateral and lateral × vertical quarter, transposed."""
    half = BLOCK // 2
    return np.ascontiguousarray(np.stack([factor[:, :half, half:], factor[:, half:, :half]], axis=1)
                                .transpose(0, 1, 3, 2))


class BlockTridiagonal:
    """Factorisation A = L D U of a symmetric positive-definite block-tridiagonal matrix."""

    def __init__(self, matrix: sp.spmatrix):
        n = matrix.shape[0]
        if n % BLOCK:
            raise ValueError(f"matrix size {n} is not a multiple of the block size {BLOCK}")
        nb = n // BLOCK
        sub, diag, sup = _blocks(sp.csr_matrix(matrix), nb)
        lower = np.zeros((nb, BLOCK, BLOCK))
        diag_inv = np.empty((nb, BLOCK, BLOCK))
        upper = np.zeros((nb, BLOCK, BLOCK))
        diag_inv[0] = np.linalg.inv(diag[0])
        for i in range(1, nb):
            lower[i] = sub[i] @ diag_inv[i - 1]
            diag_inv[i] = np.linalg.inv(diag[i] - lower[i] @ sup[i - 1])
            upper[i - 1] = diag_inv[i - 1] @ sup[i - 1]
        scale = abs(matrix).max()
        for factor in (lower, diag_inv, upper):
            factor[np.abs(factor) * scale < NEGLIGIBLE * np.abs(factor).max() * scale] = 0.0
        half = BLOCK // 2
        coupled = np.zeros(nb, dtype=np.bool_)
        for factor in (lower, diag_inv, upper):
            coupled |= np.any(factor[:, :half, half:] != 0, axis=(1, 2)) | np.any(factor[:, half:, :half] != 0, axis=(1, 2))
        cross = np.full(nb, -1, dtype=np.int64)
        cross[coupled] = np.arange(np.count_nonzero(coupled))
        self._factors = (*(_diagonal_quarters(f) for f in (lower, diag_inv, upper)),
                         *(_cross_quarters(f[coupled]) for f in (lower, diag_inv, upper)), cross)
        self.n = n

    @property
    def factors(self) -> tuple[np.ndarray, ...]:
        """The factors packed as :func:`solve_into` takes them."""
        return self._factors

    def solve_columns(self, columns: sp.spmatrix, rows: np.ndarray | None = None) -> np.ndarray:
        """A⁻¹ c for each column c of the sparse ``columns`` (n, k), as rows: (k, n), or only the
        entries ``rows`` of each: (k, len(rows)).

        One column at a time (the same numbers as :meth:`solve` of each), so that only the result is
        held and never an n×k dense right-hand side (a long line has n×k in the gigabytes).

        >>> a = sp.csr_matrix(4 * np.eye(16) + np.eye(16, k=1) + np.eye(16, k=-1))
        >>> factor, loads = BlockTridiagonal(a), sp.random(16, 3, density=0.3, random_state=0)
        >>> bool(np.array_equal(factor.solve_columns(loads), factor.solve(loads.toarray()).T))
        True
        >>> bool(np.array_equal(factor.solve_columns(loads, [2, 5]), factor.solve(loads.toarray())[[2, 5]].T))
        True
        """
        columns = sp.csc_matrix(columns)
        columns.sum_duplicates()
        out = np.empty((columns.shape[1], self.n if rows is None else len(rows)))
        unit, x = np.zeros(self.n), np.empty(self.n)
        for j in range(columns.shape[1]):
            entries = slice(columns.indptr[j], columns.indptr[j + 1])
            unit[columns.indices[entries]] = columns.data[entries]
            solve_into(*self.factors, unit, x)
            unit[columns.indices[entries]] = 0.0
            out[j] = x if rows is None else x[rows]
        return out

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """Solve for one right-hand side (n,) or several (n, k)."""
        rhs = np.asarray(rhs, dtype=float)
        if rhs.ndim == 2:
            return np.column_stack([self.solve(rhs[:, j]) for j in range(rhs.shape[1])])
        out = np.empty(self.n)
        solve_into(*self.factors, np.ascontiguousarray(rhs), out)
        return out


def _blocks(a: sp.csr_matrix, nb: int):
    """Sub-diagonal, diagonal and super-diagonal blocks, each (nb, 8, 8)."""
    coo = a.tocoo()
    bi, bj = coo.row // BLOCK, coo.col // BLOCK
    if np.any(np.abs(bi - bj) > 1):
        raise ValueError("matrix is not block tridiagonal in blocks of 8 unknowns")
    out = np.zeros((3, nb, BLOCK, BLOCK))
    np.add.at(out, (bj - bi + 1, bi, coo.row % BLOCK, coo.col % BLOCK), coo.data)
    return out[0], out[1], out[2]

"""Block-tridiagonal solver for the catenary's matrices (blocks of 8 unknowns).

The unknowns of one node position form a block of 8 and the beam elements
couple only neighbouring positions, so the catenary's matrices are block
tridiagonal. LAPACK's banded solve (``dpbtrs``) runs a chain of short scalar
dot products; here each block row is an 8×8 matrix–vector product with
independent rows (``make bench`` compares both: 2–5 times faster here).
Away from the steady arms the blocks do not couple the vertical and lateral
planes, and only their two diagonal quarters are multiplied.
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
def _dot4(m, r, c, y0, y1, y2, y3):  # pragma: no cover - compiled
    return m[r, c] * y0 + m[r, c + 1] * y1 + m[r, c + 2] * y2 + m[r, c + 3] * y3


@njit(cache=True, boundscheck=False)
def solve_into(lower, diag_inv, upper, coupled, b, x):  # pragma: no cover - compiled
    """x = A⁻¹ b with A = L D U: forward y_i = b_i − L_i y_{i−1}, backward x_i = D_i⁻¹ y_i − U_i x_{i+1}.

    In a block whose factors do not couple unknowns 0–3 (vertical) with 4–7 (lateral),
    only the two diagonal quarters are multiplied.
    """
    nb = lower.shape[0]
    for r in range(8):
        x[r] = b[r]
    for i in range(1, nb):
        p = (i - 1) * 8
        y0, y1, y2, y3, y4, y5, y6, y7 = x[p], x[p + 1], x[p + 2], x[p + 3], x[p + 4], x[p + 5], x[p + 6], x[p + 7]
        m = lower[i]
        full = coupled[i]
        for r in range(4):
            s = _dot4(m, r, 0, y0, y1, y2, y3)
            if full:
                s += _dot4(m, r, 4, y4, y5, y6, y7)
            x[p + 8 + r] = b[p + 8 + r] - s
        for r in range(4, 8):
            s = _dot4(m, r, 4, y4, y5, y6, y7)
            if full:
                s += _dot4(m, r, 0, y0, y1, y2, y3)
            x[p + 8 + r] = b[p + 8 + r] - s
    z = np.zeros(8)  # x_{i+1}, zero beyond the last block
    for i in range(nb - 1, -1, -1):
        p = i * 8
        y0, y1, y2, y3, y4, y5, y6, y7 = x[p], x[p + 1], x[p + 2], x[p + 3], x[p + 4], x[p + 5], x[p + 6], x[p + 7]
        z0, z1, z2, z3, z4, z5, z6, z7 = z[0], z[1], z[2], z[3], z[4], z[5], z[6], z[7]
        d, u = diag_inv[i], upper[i]
        full = coupled[i]
        for r in range(4):
            s = _dot4(d, r, 0, y0, y1, y2, y3) - _dot4(u, r, 0, z0, z1, z2, z3)
            if full:
                s += _dot4(d, r, 4, y4, y5, y6, y7) - _dot4(u, r, 4, z4, z5, z6, z7)
            z[r] = s
        for r in range(4, 8):
            s = _dot4(d, r, 4, y4, y5, y6, y7) - _dot4(u, r, 4, z4, z5, z6, z7)
            if full:
                s += _dot4(d, r, 0, y0, y1, y2, y3) - _dot4(u, r, 0, z0, z1, z2, z3)
            z[r] = s
        for r in range(8):
            x[p + r] = z[r]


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
        self._lower, self._diag_inv, self._upper = lower, diag_inv, upper
        half = BLOCK // 2
        self._coupled = np.zeros(nb, dtype=np.bool_)
        for factor in (lower, diag_inv, upper):
            self._coupled |= np.any(factor[:, :half, half:] != 0, axis=(1, 2)) | np.any(factor[:, half:, :half] != 0, axis=(1, 2))
        self.n = n

    @property
    def factors(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(L, D⁻¹, U, coupled) as :func:`solve_into` takes them."""
        return self._lower, self._diag_inv, self._upper, self._coupled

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

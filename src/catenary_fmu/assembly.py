"""Vectorised finite-element assembly: tensioned Euler–Bernoulli beams and point elements.

Element functions take arrays over elements and return stacked element matrices;
:func:`assemble` scatters them into one sparse matrix. Rotational unknowns are
slopes (dw/dx, dv/dx) in both planes, so the same element matrices serve both.

>>> k = beam_stiffness(np.array([0.5]), bending_stiffness=0.0, tension=100.0)
>>> float(k[0, 0, 0]) == 100.0 * 36 / (30 * 0.5)
True
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def beam_stiffness(h: np.ndarray, bending_stiffness: float, tension: float) -> np.ndarray:
    """Bending plus geometric (tension) stiffness of Hermite beam elements, shape (ne, 4, 4)."""
    h = np.asarray(h, dtype=float)[:, None, None]
    one = np.ones_like(h)
    bend = np.block([[12 * one, 6 * h, -12 * one, 6 * h],
                     [6 * h, 4 * h**2, -6 * h, 2 * h**2],
                     [-12 * one, -6 * h, 12 * one, -6 * h],
                     [6 * h, 2 * h**2, -6 * h, 4 * h**2]])
    geo = np.block([[36 * one, 3 * h, -36 * one, 3 * h],
                    [3 * h, 4 * h**2, -3 * h, -h**2],
                    [-36 * one, -3 * h, 36 * one, -3 * h],
                    [3 * h, -h**2, -3 * h, 4 * h**2]])
    return bending_stiffness / h**3 * bend + tension / (30 * h) * geo


def beam_mass(h: np.ndarray, linear_mass: float, lumped: bool) -> np.ndarray:
    """Consistent, or HRZ-lumped (diagonal), mass of Hermite beam elements, shape (ne, 4, 4)."""
    h = np.asarray(h, dtype=float)[:, None, None]
    m = linear_mass * h
    if lumped:
        diag = np.concatenate([0.5 * m, m * h**2 / 78, 0.5 * m, m * h**2 / 78], axis=2)[:, 0, :]
        return np.einsum("ei,ij->eij", diag, np.eye(4))
    one = np.ones_like(h)
    return m / 420 * np.block([[156 * one, 22 * h, 54 * one, -13 * h],
                               [22 * h, 4 * h**2, 13 * h, -3 * h**2],
                               [54 * one, 13 * h, 156 * one, -22 * h],
                               [-13 * h, -3 * h**2, -22 * h, 4 * h**2]])


def beam_uniform_load(h: np.ndarray, q: float) -> np.ndarray:
    """Consistent nodal loads of a uniform transverse load q [N/m], shape (ne, 4)."""
    h = np.asarray(h, dtype=float)[:, None]
    return q * np.hstack([h / 2, h**2 / 12, h / 2, -h**2 / 12])


def element_dofs(first_node_dof: np.ndarray, displacement: int, slope: int, dofs_per_node: int) -> np.ndarray:
    """Global unknowns (w₀, w₀', w₁, w₁') of each element, shape (ne, 4)."""
    a = np.asarray(first_node_dof)[:, None]
    return a + np.array([displacement, slope, dofs_per_node + displacement, dofs_per_node + slope])


def assemble(n: int, dofs: np.ndarray, matrices: np.ndarray) -> sp.csr_matrix:
    """Sum element matrices (ne, k, k) on unknowns ``dofs`` (ne, k) into an n×n sparse matrix."""
    rows = np.repeat(dofs[:, :, None], dofs.shape[1], axis=2)
    cols = np.repeat(dofs[:, None, :], dofs.shape[1], axis=1)
    return sp.coo_matrix((matrices.ravel(), (rows.ravel(), cols.ravel())), shape=(n, n)).tocsr()


def assemble_vector(n: int, dofs: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    out = np.zeros(n)
    np.add.at(out, dofs.ravel(), vectors.ravel())
    return out

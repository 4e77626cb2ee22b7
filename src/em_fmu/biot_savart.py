"""Magnetic flux density of straight current segments (closed form per segment) and the
Lorentz force on segments discretised along their length.

Segments are arrays: ``starts_m`` and ``ends_m`` of shape (S, 3), ``currents_A`` of shape
(S,), the current flowing from start to end. The field of a finite straight filament at a
point p (the standard finite-segment formula) is

    B = μ0 I / (4π ρ) · (cos θ1 − cos θ2) · φ̂,

with u the unit vector from start a to end b, ρ = |u × (p − a)| the distance from the
line, cos θ1 = u·(p − a)/|p − a|, cos θ2 = u·(p − b)/|p − b| and φ̂ = u × (p − a)/ρ.
A conductor of finite radius has a bounded field; ``core_radius_m`` replaces ρ² by
ρ² + r² (a smoothed filament: exact for ρ ≫ r, bounded on the axis), which keeps the force
on a conductor that touches another one (a corner of the current path) finite.

>>> starts, ends = np.array([[0.0, 0.0, -500.0]]), np.array([[0.0, 0.0, 500.0]])
>>> b = flux_density_T(starts, ends, np.array([100.0]), np.array([[0.1, 0.0, 0.0]]))
>>> round(float(b[0, 1] / (MU0_H_PER_M * 100.0 / (2 * np.pi * 0.1))), 10)  # a long wire: μ0 I / (2π r)
0.99999998
"""
from __future__ import annotations

import numpy as np
from scipy.constants import mu_0

MU0_H_PER_M = mu_0  # vacuum permeability (CODATA 2018); air and copper are non-magnetic


def flux_density_T(starts_m, ends_m, currents_A, points_m, core_radius_m: float = 0.0) -> np.ndarray:
    """Flux density [T] at each point (P, 3) of all segments together, shape (P, 3).

    On the line of a segment (ρ = 0) its field is 0 (the limit outside the segment; on a
    filament itself the field is not defined, and a straight conductor exerts no force on itself).

    >>> one = flux_density_T([[0, 0, 0]], [[1.0, 0, 0]], [1.0], [[0.5, 1.0, 0.0], [2.0, 0.0, 0.0]])
    >>> np.round(one / (MU0_H_PER_M / (4 * np.pi)), 6)  # cos θ1 − cos θ2 = 2 · 0.5/√1.25, along +z
    array([[0.      , 0.      , 0.894427],
           [0.      , 0.      , 0.      ]])
    """
    a = np.asarray(starts_m, dtype=float)[np.newaxis, :, :]          # (1, S, 3)
    b = np.asarray(ends_m, dtype=float)[np.newaxis, :, :]
    current = np.asarray(currents_A, dtype=float)[np.newaxis, :]     # (1, S)
    p = np.asarray(points_m, dtype=float)[:, np.newaxis, :]          # (P, 1, 3)
    length = np.linalg.norm(b - a, axis=-1)
    u = (b - a) / length[..., np.newaxis]
    r1, r2 = p - a, p - b
    perpendicular = np.cross(u, r1)                                  # ρ φ̂, (P, S, 3)
    rho2 = np.einsum("psk,psk->ps", perpendicular, perpendicular) + core_radius_m ** 2
    # a point on an end point (|r| = 0, where u·r = 0 too) adds nothing rather than 0/0
    cos_difference = (np.einsum("psk,psk->ps", u, r1) / np.maximum(np.linalg.norm(r1, axis=-1), 1e-300)
                      - np.einsum("psk,psk->ps", u, r2) / np.maximum(np.linalg.norm(r2, axis=-1), 1e-300))
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(rho2 > 0.0, MU0_H_PER_M * current / (4 * np.pi) * cos_difference / rho2, 0.0)
    return np.einsum("ps,psk->pk", scale, perpendicular)


def segment_pieces(starts_m, ends_m, pieces: int) -> tuple[np.ndarray, np.ndarray]:
    """The midpoints (S·n, 3) and length vectors dl (S·n, 3) of each segment cut into ``pieces``
    equal pieces, segment by segment.

    >>> mid, dl = segment_pieces([[0, 0, 0]], [[1.0, 0, 0]], 4)
    >>> mid[:, 0].tolist(), dl[0].tolist()
    ([0.125, 0.375, 0.625, 0.875], [0.25, 0.0, 0.0])
    """
    a, b = np.asarray(starts_m, dtype=float), np.asarray(ends_m, dtype=float)
    fractions = (np.arange(pieces) + 0.5) / pieces
    midpoints = a[:, np.newaxis, :] + fractions[np.newaxis, :, np.newaxis] * (b - a)[:, np.newaxis, :]
    dl = np.repeat((b - a)[:, np.newaxis, :] / pieces, pieces, axis=1)
    return midpoints.reshape(-1, 3), dl.reshape(-1, 3)


def piece_forces_N(starts_m, ends_m, currents_A, pieces: int, field_T) -> tuple[np.ndarray, np.ndarray]:
    """The Lorentz force dF = I dl × B [N] on each piece of each segment (midpoint rule, second
    order in 1/pieces for a smooth field), with the pieces' midpoints: both (S·n, 3).

    ``field_T(points)`` is the flux density (P, 3) at the points (P, 3).

    >>> uniform = lambda points: np.tile([0.0, 0.0, 2.0], (len(points), 1))  # 2 T along z
    >>> mid, force = piece_forces_N([[0, 0, 0]], [[1.0, 0, 0]], [3.0], 2, uniform)
    >>> force.sum(axis=0).tolist()  # I L × B = 3 · 1 · 2 along x × z = −y
    [0.0, -6.0, 0.0]
    """
    midpoints, dl = segment_pieces(starts_m, ends_m, pieces)
    current = np.repeat(np.asarray(currents_A, dtype=float), pieces)
    return midpoints, current[:, np.newaxis] * np.cross(dl, field_T(midpoints))


def segment_forces_N(starts_m, ends_m, currents_A, pieces: int, field_T) -> np.ndarray:
    """The total Lorentz force [N] on each segment (S, 3), from :func:`piece_forces_N`.

    Two parallel 1 km wires 0.1 m apart, 1 kA each way: repulsion μ0 I² (√(ℓ² + d²) − d) / (2π d) = 1999.8 N (2000 N for ℓ ≫ d).

    >>> source = lambda p: flux_density_T([[-500, 0, 0]], [[500.0, 0, 0]], [-1000.0], p)
    >>> force = segment_forces_N([[-500, 0.1, 0]], [[500.0, 0.1, 0]], [1000.0], 20000, source)
    >>> round(float(force[0, 1]), 1)
    1999.8
    """
    _, forces = piece_forces_N(starts_m, ends_m, currents_A, pieces, field_T)
    return forces.reshape(len(np.atleast_2d(starts_m)), pieces, 3).sum(axis=1)

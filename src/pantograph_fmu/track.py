"""Vertical track irregularity of the two rails: harmonics with random phases from a spatial PSD.

The one-sided PSD in the angular wavenumber Ω [rad/m] (as the published multi-domain model uses it),

    S(Ω) = 2π A Ω_c² / ((Ω² + Ω_r²)(Ω² + Ω_c²))      [m² per rad/m],

is sampled at N wavenumbers Ω_k at the centres of N equal bands ΔΩ between
2π/λ_max and 2π/λ_min. Each rail gets z(x) = Σ_k √(2 S(Ω_k) ΔΩ) cos(Ω_k x + φ_k),
whose variance Σ S(Ω_k) ΔΩ is the PSD's integral over the band. The phases φ_k
are drawn per rail from one seeded generator, so the same seed gives the same
profiles bit for bit. A profile is a function of the position x only (not of any
time step); a wheelset at distance d behind the first sees z(x − d).

>>> from pantograph_fmu.multibody.pantograph import default_parameters
>>> track = TrackProfile.from_parameters(default_parameters())
>>> z = track.heights_m(np.array([0.0, 10.0]))
>>> z.shape, bool(np.all(np.abs(z) < 0.05))
((2, 2), True)
>>> np.array_equal(z, TrackProfile.from_parameters(default_parameters()).heights_m(np.array([0.0, 10.0])))
True

A run asks for the heights under four wheelsets every step: ``TabulatedTrack`` sums the harmonics
once per node of a fixed grid (``track.table_spacing_m``, nodes at integer multiples of it, the table
extended along the run as it goes) and interpolates between nodes with the cubic Hermite polynomial
of the nodes' heights and exact slopes. Each height still depends on its own position only (the
two nodes around it), bit for bit, whatever was asked before. The interpolation error is at most
Δx⁴/384 · max|z⁗| ≤ Δx⁴/384 · Σ a_k Ω_k⁴ (``interpolation_bound_m``: 1.3 nm at 0.05 m for the
defaults, against a 7 mm RMS profile).

>>> table = TabulatedTrack(track, 0.05)
>>> bool(np.abs(table.heights_m(np.array([0.0, 10.0, 10.02])) - track.heights_m(np.array([0.0, 10.0, 10.02]))
...             ).max() <= table.interpolation_bound_m)
True
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

RAILS = ("left", "right")


def irregularity_psd(wavenumber_rad_per_m, a_m_rad: float, cutoff_rad_per_m: float, corner_rad_per_m: float):
    """S(Ω) [m²/(rad/m)], one-sided in the angular wavenumber.

    >>> round(float(irregularity_psd(0.0, 4.1e-7, 0.82, 0.02)) / (2 * np.pi * 4.1e-7 / 0.02 ** 2), 12)
    1.0
    """
    omega = np.asarray(wavenumber_rad_per_m, float)
    return (2 * np.pi * a_m_rad * cutoff_rad_per_m ** 2
            / ((omega ** 2 + corner_rad_per_m ** 2) * (omega ** 2 + cutoff_rad_per_m ** 2)))


@dataclass(frozen=True)
class TrackProfile:
    """Harmonic synthesis of both rails: wavenumbers (N,), amplitudes (N,), phases (2, N)."""

    wavenumbers_rad_per_m: np.ndarray
    amplitudes_m: np.ndarray
    phases_rad: np.ndarray

    @classmethod
    def from_parameters(cls, p) -> "TrackProfile":
        shortest, longest = p["track.shortest_wavelength_m"], p["track.longest_wavelength_m"]
        if not shortest < longest:
            raise ValueError(f"track.shortest_wavelength_m ({shortest}) must be below "
                             f"track.longest_wavelength_m ({longest})")
        count = p["track.harmonics"]
        low, high = 2 * np.pi / longest, 2 * np.pi / shortest
        band = (high - low) / count
        omega = low + band * (np.arange(count) + 0.5)
        psd = irregularity_psd(omega, p["track.psd_A_m_rad"], p["track.psd_cutoff_rad_per_m"],
                               p["track.psd_corner_rad_per_m"])
        amplitudes = np.sqrt(2 * psd * band)
        if p["track.smooth"]:
            amplitudes = np.zeros_like(amplitudes)
        phases = np.random.default_rng(p["track.seed"]).uniform(0.0, 2 * np.pi, size=(len(RAILS), count))
        return cls(omega, amplitudes, phases)

    def heights_m(self, positions_m: np.ndarray) -> np.ndarray:
        """Irregularity [m] of (left, right) rail at each position along the track: (2, len(positions)).

        Each height is summed harmonic by harmonic in a fixed order, so it depends on
        its own position only, bit for bit, whatever other positions are asked with it.
        """
        x = np.ascontiguousarray(np.asarray(positions_m, float).reshape(-1))
        return _harmonic_sum(self.wavenumbers_rad_per_m, self.amplitudes_m, self.phases_rad, x)


@njit(cache=True, boundscheck=False)
def _harmonic_sum(wavenumbers, amplitudes, phases, positions):
    out = np.zeros((phases.shape[0], positions.shape[0]))
    for rail in range(phases.shape[0]):
        for i in range(positions.shape[0]):
            total = 0.0
            for k in range(wavenumbers.shape[0]):
                total += amplitudes[k] * np.cos(wavenumbers[k] * positions[i] + phases[rail, k])
            out[rail, i] = total
    return out


class TabulatedTrack:
    """``TrackProfile.heights_m`` from a grid of nodes (heights and slopes) by cubic Hermite interpolation.

    The grid's nodes sit at j Δx for integers j; the table covers the nodes from ``first_node`` on and is
    extended by ``extension_nodes`` beyond any position asked outside it (a run moves one way). Nodes
    are computed from their own positions only, so the table's extent never changes a value.
    """

    def __init__(self, profile: TrackProfile, spacing_m: float, extension_nodes: int = 4096):
        if not spacing_m > 0:
            raise ValueError(f"track.table_spacing_m must be positive (got {spacing_m})")
        self.profile, self.spacing_m, self.extension_nodes = profile, float(spacing_m), int(extension_nodes)
        self.first_node = 0
        self.heights = np.zeros((len(RAILS), 0))
        self.slopes = np.zeros((len(RAILS), 0))

    @property
    def interpolation_bound_m(self) -> float:
        """Δx⁴/384 · Σ a_k Ω_k⁴: the Hermite cubic's error bound with max|z⁗| bounded term by term."""
        p = self.profile
        return self.spacing_m ** 4 / 384 * float(np.sum(p.amplitudes_m * p.wavenumbers_rad_per_m ** 4))

    def _cover(self, low_m: float, high_m: float) -> None:
        low, high = int(np.floor(low_m / self.spacing_m)) - 1, int(np.floor(high_m / self.spacing_m)) + 2
        count = self.heights.shape[1]
        first = self.first_node if count else low
        new_first = min(first, low - (self.extension_nodes if low < first else 0))
        new_end = max(first + count, high + (self.extension_nodes if high > first + count else 0))
        before, after = np.arange(new_first, first), np.arange(first + count, new_end)
        parts = [_nodes(self.profile, before * self.spacing_m), (self.heights, self.slopes),
                 _nodes(self.profile, after * self.spacing_m)]
        self.heights = np.concatenate([z for z, _ in parts], axis=1)
        self.slopes = np.concatenate([dz for _, dz in parts], axis=1)
        self.first_node = new_first

    def heights_m(self, positions_m: np.ndarray) -> np.ndarray:
        """As :meth:`TrackProfile.heights_m`: (2, len(positions))."""
        x = np.ascontiguousarray(np.asarray(positions_m, float).reshape(-1))
        out, covered = _hermite(self.heights, self.slopes, self.first_node, self.spacing_m, x)
        if not covered:
            self._cover(float(x.min()), float(x.max()))
            out, covered = _hermite(self.heights, self.slopes, self.first_node, self.spacing_m, x)
        return out


def _nodes(profile: TrackProfile, positions_m: np.ndarray):
    x = np.ascontiguousarray(positions_m, dtype=float)
    return _harmonic_sum_and_slope(profile.wavenumbers_rad_per_m, profile.amplitudes_m, profile.phases_rad, x)


@njit(cache=True, boundscheck=False)
def _harmonic_sum_and_slope(wavenumbers, amplitudes, phases, positions):
    heights = np.zeros((phases.shape[0], positions.shape[0]))
    slopes = np.zeros((phases.shape[0], positions.shape[0]))
    for rail in range(phases.shape[0]):
        for i in range(positions.shape[0]):
            total, slope = 0.0, 0.0
            for k in range(wavenumbers.shape[0]):
                angle = wavenumbers[k] * positions[i] + phases[rail, k]
                total += amplitudes[k] * np.cos(angle)
                slope -= amplitudes[k] * wavenumbers[k] * np.sin(angle)
            heights[rail, i] = total
            slopes[rail, i] = slope
    return heights, slopes


@njit(cache=True, boundscheck=False)
def _hermite(heights, slopes, first_node, spacing, positions):
    """The interpolated heights, and False (the heights unset) if a position lies outside the table."""
    out = np.empty((heights.shape[0], positions.shape[0]))
    for i in range(positions.shape[0]):
        t = positions[i] / spacing
        node = np.floor(t)
        u = t - node
        j = int(node) - first_node
        if j < 0 or j + 1 >= heights.shape[1]:
            return out, False
        h00, h10 = (1 + 2 * u) * (1 - u) ** 2, u * (1 - u) ** 2 * spacing
        h01, h11 = u * u * (3 - 2 * u), u * u * (u - 1) * spacing
        for rail in range(heights.shape[0]):
            out[rail, i] = (h00 * heights[rail, j] + h10 * slopes[rail, j] + h01 * heights[rail, j + 1]
                            + h11 * slopes[rail, j + 1])
    return out, True
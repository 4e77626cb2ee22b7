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

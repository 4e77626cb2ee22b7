"""The catenary's parameter file, the physical checks beyond simple bounds, and what follows from it alone."""
from __future__ import annotations

import math
from pathlib import Path

from modelkit.parameters import ParameterError, ParameterSet

PARAMETER_FILE = Path(__file__).with_name("parameters.toml")


def default_parameters() -> ParameterSet:
    return ParameterSet.from_file(PARAMETER_FILE)


def check_consistency(p) -> None:
    """Checks that involve several parameters; raise ParameterError naming them."""
    positions = p["geometry.dropper_positions_m"]
    if not positions:
        raise ParameterError("parameter 'geometry.dropper_positions_m' needs at least one dropper position")
    if any(b <= a for a, b in zip(positions, positions[1:])) or positions[-1] >= p["geometry.span_length_m"]:
        raise ParameterError("parameter 'geometry.dropper_positions_m' must increase strictly and lie "
                             f"inside the span of {p['geometry.span_length_m']} m")
    if abs(p["geometry.presag_m"]) >= p["geometry.system_height_m"]:
        raise ParameterError("parameter 'geometry.presag_m' must be smaller than 'geometry.system_height_m'")


def wave_speed_m_per_s(tension_N: float, linear_mass_kg_per_m: float) -> float:
    """The transverse wave speed of a wire under tension, sqrt(T / rho) (bending neglected).

    >>> round(wave_speed_m_per_s(20000.0, 1.35), 1)   # the EN 50318 contact wire: 438 km/h
    121.7
    """
    return math.sqrt(tension_N / linear_mass_kg_per_m)

"""The catenary's parameter file and the physical checks beyond simple bounds."""
from __future__ import annotations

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

"""The aerodynamic model's parameter file, and the multibody pantograph's (for the geometry)."""
from __future__ import annotations

from pathlib import Path

from modelkit.parameters import ParameterSet

PARAMETER_FILE = Path(__file__).with_name("parameters.toml")
# what the FMU applies to the table at run time; every other entry is part of the table's fingerprint
OPERATION = "operation."


def default_parameters() -> ParameterSet:
    return ParameterSet.from_file(PARAMETER_FILE)

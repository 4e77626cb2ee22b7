"""The electromagnetic model's parameter file."""
from __future__ import annotations

from pathlib import Path

from modelkit.parameters import ParameterSet

PARAMETER_FILE = Path(__file__).with_name("parameters.toml")


def default_parameters() -> ParameterSet:
    return ParameterSet.from_file(PARAMETER_FILE)

"""Generic FMI 2.0 co-simulation master for SSP 1.0 scenarios, on fmpy.

    from master import read_scenario, simulate, CSVWriter
    scenario = read_scenario("scenario.ssd")            # or a packed .ssp
    summary = simulate(scenario, stop_time=1.0, sink=CSVWriter("out.csv"))

Modules mirror the standards: :mod:`master.ssp` (SSP 1.0 reading),
:mod:`master.settings` (the master's annotation), :mod:`master.values` (FMI values
from SSP text, the rules for binding them), :mod:`master.fmi2` (one FMI 2.0
co-simulation instance), :mod:`master.algorithms` (Jacobi, Gauss–Seidel, iterated
coupling), :mod:`master.simulation` (the run), :mod:`master.results` (summary,
sinks), :mod:`master.archive` (ZIP archives), :mod:`master.derive` (variants of a
scenario), :mod:`master.errors`. See README.md.
"""
from .errors import (FMUError, InvalidScenarioError, MasterError, MissingFileError,
                     NotXMLError, ScenarioError, SettingsError, SimulationError, StepSizeError,
                     TypeMismatchError, UnknownComponentError, UnknownConnectorError,
                     UnknownParameterError, UnknownVariableError, UnsafeArchiveError)
from .derive import derive_scenario
from .results import CallbackSink, CSVWriter, MemorySink, Summary
from .simulation import simulate
from .settings import MasterSettings
from .ssp import Scenario, read_scenario
from .values import coerce, parse_value

__all__ = [
    "read_scenario", "derive_scenario", "simulate", "Scenario", "MasterSettings", "Summary", "coerce", "parse_value",
    "CSVWriter", "MemorySink", "CallbackSink",
    "MasterError", "ScenarioError", "NotXMLError", "InvalidScenarioError", "MissingFileError",
    "UnsafeArchiveError", "UnknownComponentError", "UnknownConnectorError",
    "UnknownVariableError", "UnknownParameterError", "TypeMismatchError", "SettingsError",
    "SimulationError", "FMUError", "StepSizeError",
]

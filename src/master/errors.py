"""The master's exceptions: one hierarchy, every message names what it is about.

``MasterError``
  ``ScenarioError``            the scenario (SSD, SSV, FMU files, settings, overrides) is unusable
    ``NotXMLError``             a file that should be XML is not (or is not the expected document)
    ``InvalidScenarioError``    a structural problem: missing attribute, unsupported construct
    ``MissingFileError``        a referenced file (FMU, SSV) does not exist
    ``UnsafeArchiveError``      an archive entry would unpack outside its folder (zip-slip)
    ``UnknownComponentError``   a name that is no component of the system
    ``UnknownConnectorError``   a name that is no connector of the element
    ``UnknownVariableError``    a name that is no variable of the FMU
      ``UnknownParameterError`` ... in a parameter binding or override
    ``TypeMismatchError``       connected or bound types differ
    ``SettingsError``           the master annotation (or a settings override) is invalid
  ``SimulationError``          the run failed; carries ``component``, ``time`` and ``summary``
    ``FMUError``                an FMI call failed (``function``, ``status``)
    ``StepSizeError``           a step could not be taken even at the minimum step size
    ``NonFiniteValueError``     an FMU gave NaN or ±Inf for a coupling variable (``variable``)

Every ``ScenarioError`` keeps ``file``, ``element`` and ``name`` as attributes; the
message starts with the file and the element, e.g.
``scenario.ssd: ssd:Connection 'A.x -> C.u': unknown component 'C' (components: A, B)``.
"""
from __future__ import annotations

from pathlib import Path


class MasterError(Exception):
    """Base of every error the master raises."""


class ScenarioError(MasterError):
    """The scenario cannot be used as it is."""

    def __init__(self, message: str, *, file: str | Path | None = None,
                 element: str | None = None, name: str | None = None):
        self.file = str(file) if file is not None else None
        self.element = element
        self.name = name
        self.reason = message
        prefix = ""
        if self.file:
            prefix += f"{self.file}: "
        if element:
            prefix += f"{element}: "
        super().__init__(prefix + message)


class NotXMLError(ScenarioError):
    """A file is not well-formed XML, or not the expected kind of document."""


class InvalidScenarioError(ScenarioError):
    """A structural problem, or a construct the master does not support."""


class MissingFileError(ScenarioError):
    """A referenced file does not exist."""


class UnsafeArchiveError(ScenarioError):
    """An archive entry would be written outside the extraction folder."""


class UnknownComponentError(ScenarioError):
    """A name that is not a component of the system."""


class UnknownConnectorError(ScenarioError):
    """A name that is not a connector of the element (or a variable of its FMU)."""


class UnknownVariableError(ScenarioError):
    """A name that is not a variable of the component's FMU."""


class UnknownParameterError(UnknownVariableError):
    """A parameter binding or override names no variable of the FMU."""


class TypeMismatchError(ScenarioError):
    """Two ends of a connection, or a value and its variable, have different types."""


class SettingsError(ScenarioError):
    """The master settings (annotation or override) are invalid."""


class SimulationError(MasterError):
    """The run failed. ``summary`` (set by :func:`master.simulate`) holds what was done."""

    def __init__(self, message: str, *, component: str | None = None,
                 time: float | None = None):
        self.component = component
        self.time = time
        self.summary = None
        super().__init__(message)


class FMUError(SimulationError):
    """An FMI function returned a status worse than fmi2Warning."""

    STATUS_NAMES = {0: "fmi2OK", 1: "fmi2Warning", 2: "fmi2Discard", 3: "fmi2Error",
                    4: "fmi2Fatal", 5: "fmi2Pending"}

    def __init__(self, component: str, function: str, status: int, *,
                 time: float | None = None, detail: str = ""):
        self.function = function
        self.status = status
        label = self.STATUS_NAMES.get(status, f"status {status}")
        where = f" at t={time:.9g}" if time is not None else ""
        message = f"component '{component}': {function}{where} returned {label}"
        if detail:
            message += f": {detail}"
        super().__init__(message, component=component, time=time)

    @property
    def recoverable(self) -> bool:
        """fmi2Discard and fmi2Error may be undone with fmi2SetFMUstate; fmi2Fatal not."""
        return self.status in (2, 3)


class StepSizeError(SimulationError):
    """A communication step failed at the minimum step size."""


class NonFiniteValueError(SimulationError):
    """An FMU's coupling output is NaN or ±Inf: the step that gave it is rejected."""

    def __init__(self, component: str, variable: str, value: float, time: float | None):
        self.variable = variable
        where = f" at t={time:.9g}" if time is not None else ""
        super().__init__(f"component '{component}': coupling output '{variable}' is {value!r}{where}",
                         component=component, time=time)

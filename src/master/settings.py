"""The master's settings: the ``ssc:Annotation type="org.pantocat.master"`` of a scenario.

The attributes, their kinds and defaults (``MasterSettings``), their parsing and checks,
and the check of the names they refer to against a scenario (``check_settings``). The
algorithms' names are those of ``master.algorithms``.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, replace
from fnmatch import fnmatchcase
from typing import Any

from .algorithms import ALGORITHMS as _ALGORITHM_CLASSES
from .errors import SettingsError, UnknownComponentError, UnknownConnectorError, UnknownVariableError

ANNOTATION_TYPE = "org.pantocat.master"
ALGORITHMS = tuple(_ALGORITHM_CLASSES)
RELAXATIONS = ("constant", "aitken")
SWEEPS = ("gauss-seidel", "jacobi")
EXTRAPOLATION_DEGREES = (0, 1, 2, 3)
CHOICES = {"algorithm": ALGORITHMS, "relaxation": RELAXATIONS, "sweep": SWEEPS}


# SSD attribute name -> (field name, kind)
SETTINGS_ATTRIBUTES = {
    "stepSize": ("step_size", "positive"),
    "algorithm": ("algorithm", "choice"),
    "order": ("order", "names"),
    "sweep": ("sweep", "choice"),
    "absoluteTolerance": ("absolute_tolerance", "nonnegative"),
    "relativeTolerance": ("relative_tolerance", "nonnegative"),
    "maxIterations": ("max_iterations", "count"),
    "relaxation": ("relaxation", "choice"),
    "relaxationFactor": ("relaxation_factor", "positive"),
    "extrapolation": ("extrapolation", "degree"),
    "checkpointInterval": ("checkpoint_interval", "count"),
    "convergenceVariables": ("convergence_variables", "names"),
    "minStepSize": ("min_step_size", "positive"),
    "maxStepSize": ("max_step_size", "positive"),
    "stepGrowth": ("step_growth", "growth"),
    "outputs": ("outputs", "names"),
}


@dataclass(frozen=True)
class MasterSettings:
    """The master's settings (``ssc:Annotation type="org.pantocat.master"``).

    ``None`` means "the default", resolved against the run in :meth:`resolved`:
    ``step_size`` (stop − start)/100, ``min_step_size`` step_size/1024,
    ``max_step_size`` step_size, ``order`` document order, ``convergence_variables``
    every connected component input, ``outputs`` every output of every component.
    """
    step_size: float | None = None
    algorithm: str = "jacobi"
    order: tuple[str, ...] | None = None
    sweep: str = "gauss-seidel"
    absolute_tolerance: float = 1e-8
    relative_tolerance: float = 1e-6
    max_iterations: int = 20
    relaxation: str = "aitken"
    relaxation_factor: float = 1.0
    extrapolation: int = 0
    checkpoint_interval: int = 1
    convergence_variables: tuple[str, ...] | None = None
    min_step_size: float | None = None
    max_step_size: float | None = None
    step_growth: float = 2.0
    outputs: tuple[str, ...] | None = None

    def updated(self, changes: dict[str, Any] | None, *, origin: str = "settings") -> "MasterSettings":
        """A copy with ``changes`` (field names or SSD attribute names) applied and checked."""
        if not changes:
            return self
        by_field = {f: (attr, kind) for attr, (f, kind) in SETTINGS_ATTRIBUTES.items()}
        clean = {}
        for key, value in changes.items():
            if key in SETTINGS_ATTRIBUTES:
                key = SETTINGS_ATTRIBUTES[key][0]
            if key not in by_field:
                raise SettingsError(
                    f"unknown setting '{key}' (known: {', '.join(sorted(by_field))})",
                    element=origin, name=key)
            attr, kind = by_field[key]
            clean[key] = _setting_value(attr, kind, value, origin=origin)
        return replace(self, **clean)

    def resolved(self, start_time: float, stop_time: float) -> "MasterSettings":
        """Fill in the defaults that depend on the run and check the step-size limits."""
        step = self.step_size if self.step_size is not None else (stop_time - start_time) / 100
        if not step > 0:
            raise SettingsError(f"stepSize must be > 0 (got {step})", element="master settings",
                                name="stepSize")
        hmin = self.min_step_size if self.min_step_size is not None else step / 1024
        hmax = self.max_step_size if self.max_step_size is not None else step
        if hmin > step:
            raise SettingsError(f"minStepSize {hmin:g} is larger than stepSize {step:g}",
                                element="master settings", name="minStepSize")
        if hmax < step:
            raise SettingsError(f"maxStepSize {hmax:g} is smaller than stepSize {step:g}",
                                element="master settings", name="maxStepSize")
        return replace(self, step_size=step, min_step_size=hmin, max_step_size=hmax)

    def to_annotation_attributes(self) -> dict[str, str]:
        """The SSD attributes that reproduce these settings (values not ``None``)."""
        out = {}
        for attr, (name, kind) in SETTINGS_ATTRIBUTES.items():
            value = getattr(self, name)
            if value is None:
                continue
            out[attr] = " ".join(value) if kind == "names" else str(value)
        return out


def _setting_value(attr: str, kind: str, value: Any, *, origin: str, file=None):
    def fail(why: str):
        raise SettingsError(f"{attr}={value!r}: {why}", file=file, element=origin, name=attr)

    if value is None:
        return None
    if kind == "names":
        if isinstance(value, str):
            items = tuple(v for v in re.split(r"[\s,]+", value.strip()) if v)
        else:
            items = tuple(str(v) for v in value)
        return items or None
    if kind == "choice":
        choices = CHOICES[attr]
        text = str(value).strip().lower()
        if text not in choices:
            fail(f"expected one of {', '.join(choices)}")
        return text
    if kind in ("count", "degree"):
        try:
            number = int(str(value).strip()) if isinstance(value, str) else int(value)
        except (TypeError, ValueError):
            number = None
        if number is None or (isinstance(value, float) and value != number):
            fail("expected an integer")
        if kind == "count" and number < 1:
            fail("must be at least 1")
        if kind == "degree" and number not in EXTRAPOLATION_DEGREES:
            fail(f"expected one of {', '.join(map(str, EXTRAPOLATION_DEGREES))}")
        return number
    try:
        number = float(value)
    except (TypeError, ValueError):
        fail("expected a number")
    if number != number or number in (float("inf"), float("-inf")):
        fail("expected a finite number")
    if kind == "positive" and not number > 0:
        fail("must be > 0")
    if kind == "nonnegative" and number < 0:
        fail("must be >= 0")
    if kind == "growth" and number < 1:
        fail("must be >= 1")
    return number


def check_settings(scenario, settings: MasterSettings, *, file=None) -> None:
    """Check the names the settings refer to against the scenario."""
    where = f"ssc:Annotation type='{ANNOTATION_TYPE}'" if file else "master settings"
    if settings.order is not None:
        seen = set()
        for name in settings.order:
            if name not in scenario.components:
                raise UnknownComponentError(
                    f"order: unknown component '{name}' (components: "
                    f"{', '.join(scenario.components)})", file=file, element=where, name=name)
            if name in seen:
                raise SettingsError(f"order: component '{name}' listed twice", file=file,
                                    element=where, name=name)
            seen.add(name)
        missing = [n for n in scenario.components if n not in seen]
        if missing:
            raise SettingsError(f"order: must list every component; missing {', '.join(missing)}",
                                file=file, element=where, name=missing[0])
    if settings.convergence_variables is not None:
        inputs = set(scenario.connected_inputs())
        for name in settings.convergence_variables:
            if name not in inputs:
                split = scenario.split_name(name)
                if split is None:
                    raise UnknownComponentError(
                        f"convergenceVariables: '{name}' is not 'component.variable' of a "
                        f"known component ({', '.join(scenario.components)})", file=file,
                        element=where, name=name)
                raise UnknownConnectorError(
                    f"convergenceVariables: '{name}' is not a connected component input "
                    f"(connected inputs: {', '.join(sorted(inputs)) or 'none'})", file=file,
                    element=where, name=name)
    if settings.outputs is not None:
        names = scenario.variable_names() + [
            n for n, c in scenario.connectors.items() if c.kind == "output"]
        for pattern in settings.outputs:
            if not any(fnmatchcase(n, pattern) for n in names):
                raise UnknownVariableError(
                    f"outputs: '{pattern}' matches no variable ('component.variable' or a "
                    "system output connector)", file=file, element=where, name=pattern)

"""The electromagnetic load on the head as a co-simulation component sees it (``modelkit.model``).

Inputs: the working height [m] (contact strip above the base frame's mounting plane), the lateral
contact position [m] (+y to the left of the direction of travel, from the catenary) and, when
``current.use_current_input`` is true, the train current [A] (else ``current.rated_current_A``).
Outputs: the vertical force on the head [N] (up positive), its rolling moment [N·m] and the load
on the frame (shunts, head support, arms) as a vertical force at the head support [N]. The
outputs depend on this step's inputs (direct feedthrough); the state only holds them, so that
it is a value like every other model's state.

>>> from em_fmu.parameters import default_parameters
>>> p = default_parameters().with_overrides({"table.working_height_step_m": 0.35, "table.lateral_position_step_m": 0.15})
>>> model = ElectromagneticModel.from_parameters(p, log=None)
>>> state = model.initial_state({"working_height_m": 1.7, "lateral_position_m": 0.0, "train_current_A": 0.0}, t=0.0)
>>> round(model.outputs(state)["head_force_N"], 3)        # 1 kA rated current
0.135
"""
from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

from modelkit.errors import ModelError
from modelkit.model import finite_input

from .table import ForceTable, build_table, read_table

INPUTS = ("working_height_m", "lateral_position_m", "train_current_A")
OUTPUTS = ("head_force_N", "head_rolling_moment_Nm", "frame_force_N")


class ElectromagneticLoad(NamedTuple):
    """The load at a time: a value (a named tuple), made anew at every step."""
    head_force_N: float
    head_rolling_moment_Nm: float
    frame_force_N: float
    current_A: float
    time_s: float


class ElectromagneticModel:
    """The force table's interpolation times the train current squared."""

    def __init__(self, table: ForceTable, p, log):
        self.table, self.p, self.log = table, p, log
        self.interpolate = table.interpolator()
        self._rated_current_A = None if p["current.use_current_input"] else p["current.rated_current_A"]
        # the last point interpolated and its loads per A²: a feedthrough FMU is asked for the same
        # inputs' loads when they are set (read before the step) and again by the step itself
        self._last_point = None

    @classmethod
    def from_parameters(cls, p, log, table_file: str | Path | None = None) -> "ElectromagneticModel":
        """The model on the table in ``table_file`` (an FMU's resource), which must have been built from
        these parameters; without a file the table is built now (a few seconds)."""
        if table_file is None:
            return cls(build_table(p), p, log)
        table = read_table(table_file)
        table.check_built_from(p, table_file)
        return cls(table, p, log)

    def current_A(self, inputs) -> float:
        if self._rated_current_A is not None:
            return self._rated_current_A
        return finite_input(inputs, "train_current_A")

    def load(self, inputs, t: float, warn: bool = False) -> ElectromagneticLoad:
        """The load for ``inputs`` at ``t``; ``warn``: log once when they are outside the table (a step's
        inputs are; an initialization loop's trial values, far off on their way, are not)."""
        height, lateral = finite_input(inputs, "working_height_m"), finite_input(inputs, "lateral_position_m")
        if warn and self.log is not None and self.interpolate.clamped(height, lateral)[2]:
            h, y = self.table.working_heights_m, self.table.lateral_positions_m
            self.log.warn_once("em_table_range", (
                f"at t = {t} s the working height {height} m or lateral position {lateral} m is outside the force "
                f"table ({h[0]}-{h[-1]} m, {y[0]}-{y[-1]} m): the nearest edge value is used"))
        if self._last_point is None or self._last_point[0] != (height, lateral):
            self._last_point = ((height, lateral), self.interpolate(height, lateral))
        force, moment, frame = self._last_point[1]
        current = self.current_A(inputs)
        squared = current ** 2
        return ElectromagneticLoad(force * squared, moment * squared, frame * squared, current, t)

    # -- the protocol ---------------------------------------------------------------------------------
    def initial_state(self, inputs, t: float) -> ElectromagneticLoad:
        return self.load(inputs, t)

    def step(self, state: ElectromagneticLoad, inputs, t: float, h: float) -> ElectromagneticLoad:
        """The load at the end of the step, from the inputs there (no memory: direct feedthrough)."""
        return self.load(inputs, t + h, warn=True)

    def with_inputs(self, state: ElectromagneticLoad, inputs, t: float) -> ElectromagneticLoad:
        """The load at ``t`` for inputs set since ``state`` (direct feedthrough)."""
        return self.load(inputs, t)

    def outputs(self, state: ElectromagneticLoad) -> dict:
        return dict(zip(OUTPUTS, state))      # the state's first fields are the outputs (in the order of OUTPUTS)

    def describe(self, state: ElectromagneticLoad) -> str:
        return (f"electromagnetic load at {state.current_A:.1f} A: {state.head_force_N:.4f} N up on the head, "
                f"rolling moment {state.head_rolling_moment_Nm:.4f} N m; {state.frame_force_N:.4f} N up on the frame")

    def state_from_fields(self, fields) -> ElectromagneticLoad:
        if len(fields) != len(ElectromagneticLoad._fields):
            raise ModelError(f"an electromagnetic state has {len(ElectromagneticLoad._fields)} fields, got {len(fields)}")
        return ElectromagneticLoad(*(float(f) for f in fields))

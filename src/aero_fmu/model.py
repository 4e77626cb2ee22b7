"""The air loads on the pantograph as a co-simulation component sees it (``modelkit.model``).

Inputs: the train speed [m/s] (the pantograph-vehicle FMU's ``speed_m_per_s``), the head-wind speed
[m/s] (added to it: the air speed relative to the pantograph; 0 when not connected) and the working
height [m] (its ``working_height_m``, which sets the arms' angles). Outputs: the nine loads named as
the pantograph-vehicle FMU's external-load inputs (``aero_fmu.parts.LOADS``), from the force table
scaled by ``operation.*`` (air density over the table's, and the lift, drag and moment factors).
The outputs depend on this step's inputs (direct feedthrough); the state holds the loads, so that it
is a value like every other model's state.

>>> from aero_fmu.parameters import default_parameters
>>> model = AerodynamicModel.from_parameters(default_parameters(), log=None)
>>> state = model.initial_state({"speed_m_per_s": 160 / 3.6, "head_wind_speed_m_per_s": 0.0,
...                              "working_height_m": 1.7}, t=0.0)
>>> round(model.outputs(state)["head_force_z_N"], 1)                # the calibrated head lift at 160 km/h
32.1
"""
from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from modelkit.errors import ModelError
from modelkit.model import finite_input

from .parts import LOADS
from .table import ForceTable, TableError, build_table, parameter_fingerprint, read_table

INPUTS = ("speed_m_per_s", "head_wind_speed_m_per_s", "working_height_m")


class AerodynamicLoad(NamedTuple):
    """The loads at a time, in the order of ``LOADS``, with the air speed they are for: a value, made anew at every step."""
    head_force_x_N: float
    head_force_z_N: float
    head_moment_Nm: float
    upper_arm_force_x_N: float
    upper_arm_force_z_N: float
    upper_arm_moment_Nm: float
    lower_arm_force_x_N: float
    lower_arm_force_z_N: float
    lower_arm_moment_Nm: float
    air_speed_m_per_s: float
    time_s: float


class AerodynamicModel:
    """The force table's interpolation at the air speed and working height, scaled by ``operation.*``."""

    def __init__(self, table: ForceTable, p, log):
        self.table, self.p, self.log = table, p, log
        self.interpolate = table.interpolator()
        self.knee_leading = bool(p["operation.knee_leading"])
        # the last point interpolated and its loads: a feedthrough FMU is asked for the same inputs'
        # loads when they are set (read before the step) and again by the step itself
        self._last_point = None
        density = p["operation.air_density_kg_per_m3"] / p["air.reference_density_kg_per_m3"]
        factor = {"x": p["operation.drag_factor"], "z": p["operation.lift_factor"], "m": p["operation.moment_factor"]}
        # each load's factor, in the order of LOADS
        self.scale = np.array([density * factor["m" if name.endswith("moment_Nm") else name[-3]] for name in LOADS])

    @classmethod
    def from_parameters(cls, p, log, table_file: str | Path | None = None) -> "AerodynamicModel":
        """The model on the table in ``table_file`` (the FMU's, ``aero_fmu/aerodynamics_table.csv`` in its
        bundle), which must have been built from these parameters; without a file the table is built now
        (about a second, on the multibody pantograph's default parameters)."""
        if table_file is None:
            from pantograph_fmu.multibody.pantograph import default_parameters as multibody_parameters
            return cls(build_table(p, multibody_parameters()), p, log)
        table = read_table(table_file)
        if table.fingerprint != parameter_fingerprint(p):
            raise TableError(f"{table_file}: the force table was built from other parameters (fingerprint "
                             f"{table.fingerprint or 'missing'}, these parameters give {parameter_fingerprint(p)}): "
                             f"keep the table's parameters (all but operation.*) or rebuild it (pantocat aero table; inside an FMU: make fmus)")
        return cls(table, p, log)

    def load(self, inputs, t: float, warn: bool = False) -> AerodynamicLoad:
        """The load for ``inputs`` at ``t``; ``warn``: log once when they are outside the table (a step's
        inputs are; an initialization loop's trial values, far off on their way, are not)."""
        air_speed = finite_input(inputs, "speed_m_per_s") + finite_input(inputs, "head_wind_speed_m_per_s")
        height = finite_input(inputs, "working_height_m")
        beyond_speed, outside_height = self.interpolate.outside(air_speed, height)
        if warn and self.log is not None and beyond_speed:
            self.log.warn_once("aero_table_speed", (
                f"at t = {t} s the air speed {air_speed} m/s is beyond the force table (up to "
                f"{self.interpolate.highest_speed_m_per_s} m/s): the loads follow the v^2 law from its edge"))
        if warn and self.log is not None and outside_height:
            h = self.table.working_heights_m
            self.log.warn_once("aero_table_height", (
                f"at t = {t} s the working height {height} m is outside the force table ({h[0]}-{h[-1]} m): "
                f"the nearest edge value is used"))
        point = (air_speed, height)
        if self._last_point is None or self._last_point[0] != point:
            self._last_point = (point, self.interpolate.loads(self.knee_leading, air_speed, height, self.scale))
        return AerodynamicLoad(*self._last_point[1], air_speed, t)

    # -- the protocol ---------------------------------------------------------------------------------
    def initial_state(self, inputs, t: float) -> AerodynamicLoad:
        return self.load(inputs, t)

    def step(self, state: AerodynamicLoad, inputs, t: float, h: float) -> AerodynamicLoad:
        """The loads at the end of the step, from the inputs there (no memory: direct feedthrough)."""
        return self.load(inputs, t + h, warn=True)

    def with_inputs(self, state: AerodynamicLoad, inputs, t: float) -> AerodynamicLoad:
        """The loads at ``t`` for inputs set since ``state`` was made."""
        return self.load(inputs, t)

    def outputs(self, state: AerodynamicLoad) -> dict:
        return dict(zip(LOADS, state))      # the state's first fields are the loads (in the order of LOADS)

    def describe(self, state: AerodynamicLoad) -> str:
        return (f"air loads at {state.air_speed_m_per_s:.3f} m/s: head {state.head_force_z_N:.3f} N up, "
                f"{state.head_force_x_N:.3f} N along x; upper arm {state.upper_arm_force_z_N:.3f} N up; "
                f"lower arm {state.lower_arm_force_z_N:.3f} N up")

    def state_from_fields(self, fields) -> AerodynamicLoad:
        if len(fields) != len(AerodynamicLoad._fields):
            raise ModelError(f"an aerodynamic state has {len(AerodynamicLoad._fields)} fields, got {len(fields)}")
        return AerodynamicLoad(*(float(f) for f in fields))

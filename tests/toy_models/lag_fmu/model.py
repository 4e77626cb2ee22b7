"""The lag as a co-simulation component: input ``target_m`` (u), output ``value_m`` (x).

>>> from modelkit.parameters import ParameterSet
>>> from pathlib import Path
>>> p = ParameterSet.from_file(Path(__file__).with_name("parameters.toml"))
>>> lag = Lag.from_parameters(p, log=None)
>>> x = lag.initial_state({"target_m": 0.0}, t=0.0)
>>> round(lag.outputs(lag.step(x, {"target_m": 0.0}, t=0.0, h=0.5))["value_m"], 12)  # e^-1
0.367879441171
"""
from __future__ import annotations

import math

from modelkit.model import finite_input


class Lag:
    def __init__(self, time_constant_s: float, initial_m: float):
        self.time_constant_s, self.initial_m = time_constant_s, initial_m

    @classmethod
    def from_parameters(cls, p, log) -> "Lag":
        return cls(p["lag.time_constant_s"], p["initial.value_m"])

    def initial_state(self, inputs, t: float) -> float:
        return self.initial_m

    def step(self, state: float, inputs, t: float, h: float) -> float:
        target = finite_input(inputs, "target_m")
        return target + (state - target) * math.exp(-h / self.time_constant_s)

    def outputs(self, state: float) -> dict:
        return {"value_m": state}

    def state_from_fields(self, fields) -> float:
        return float(fields)

    def describe(self, state: float) -> str:
        return f"x = {state:g} m"

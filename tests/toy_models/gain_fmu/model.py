"""The gain as a co-simulation component: input ``input_m`` (u), output ``output_m`` = k·u + b.

Its state is the input it was last given, so that a saved state holds the output it gives.

>>> from modelkit.parameters import ParameterSet
>>> from pathlib import Path
>>> p = ParameterSet.from_file(Path(__file__).with_name("parameters.toml"))
>>> gain = Gain.from_parameters(p, log=None)
>>> state = gain.initial_state({"input_m": 2.0}, t=0.0)
>>> gain.outputs(state), gain.outputs(gain.with_inputs(state, {"input_m": 4.0}, t=0.0))
({'output_m': 1.0}, {'output_m': 2.0})
"""
from __future__ import annotations

from modelkit.model import finite_input


class Gain:
    def __init__(self, factor: float, offset_m: float):
        self.factor, self.offset_m = factor, offset_m

    @classmethod
    def from_parameters(cls, p, log) -> "Gain":
        return cls(p["gain.factor"], p["gain.offset_m"])

    def initial_state(self, inputs, t: float) -> float:
        return finite_input(inputs, "input_m")

    def step(self, state: float, inputs, t: float, h: float) -> float:
        return finite_input(inputs, "input_m")

    def with_inputs(self, state: float, inputs, t: float) -> float:
        return finite_input(inputs, "input_m")

    def outputs(self, state: float) -> dict:
        return {"output_m": self.factor * state + self.offset_m}

    def state_from_fields(self, fields) -> float:
        return float(fields)

    def describe(self, state: float) -> str:
        return f"u = {state:g} m"

"""Two stubs with the interface of the EN 50318 catenary and pantograph and next to no arithmetic.

The pantograph stub runs at ``run.speed_kmh`` and moves its head along a fixed, smooth curve in
time; the catenary stub answers a head height with the force of a linear spring and reports the
head height as the wire's. So the co-simulation converges in one iteration, as the real pair does,
and every step costs the FMI calls and the master's own work only.

>>> from modelkit.parameters import ParameterSet
>>> from pathlib import Path
>>> here = Path(__file__).parent
>>> panto = StubPantograph.from_parameters(ParameterSet.from_file(here / "pantograph.toml"), log=None)
>>> out = panto.outputs(panto.step(panto.initial_state({"contact_force_N": 0.0}, t=0.0), {"contact_force_N": 0.0}, 0.0, 0.36))
>>> round(out["pantograph_position_m"], 12), round(out["speed_m_per_s"], 12)
(25.0, 69.444444444444)
>>> cat = StubCatenary.from_parameters(ParameterSet.from_file(here / "catenary.toml"), log=None)
>>> cat.outputs(cat.step(None, {"head_height_m": 0.002, "pantograph_position_m": 1.0}, 0.0, 0.001))["contact_force_N"]
100.0
"""
from __future__ import annotations

import math

from modelkit.model import finite_input


class StubPantograph:
    """State: the time reached. Head height h0 + a sin(2π f t), position v t."""

    def __init__(self, speed_m_per_s: float, mean_height_m: float, amplitude_m: float, frequency_Hz: float):
        self.speed_m_per_s, self.mean_height_m = speed_m_per_s, mean_height_m
        self.amplitude_m, self.omega = amplitude_m, 2.0 * math.pi * frequency_Hz

    @classmethod
    def from_parameters(cls, p, log) -> "StubPantograph":
        return cls(p["run.speed_kmh"] / 3.6, p["head.mean_height_m"], p["head.amplitude_m"], p["head.frequency_Hz"])

    def initial_state(self, inputs, t: float) -> float:
        return t

    def step(self, state: float, inputs, t: float, h: float) -> float:
        finite_input(inputs, "contact_force_N")
        return t + h

    def outputs(self, t: float) -> dict:
        phase = self.omega * t
        return {"head_height_m": self.mean_height_m + self.amplitude_m * math.sin(phase),
                "head_velocity_m_per_s": self.amplitude_m * self.omega * math.cos(phase),
                "frame_height_m": self.mean_height_m, "frame_velocity_m_per_s": 0.0,
                "pantograph_position_m": self.speed_m_per_s * t, "speed_m_per_s": self.speed_m_per_s}

    def state_from_fields(self, fields) -> float:
        return float(fields)

    def describe(self, t: float) -> str:
        return f"t = {t:g} s"


class StubCatenary:
    """State: the head height and position it was last stepped with. Force k·(head height)."""

    def __init__(self, stiffness_N_per_m: float, supports: int):
        self.stiffness_N_per_m, self.supports = stiffness_N_per_m, supports

    @classmethod
    def from_parameters(cls, p, log) -> "StubCatenary":
        return cls(p["contact.stiffness_N_per_m"], p["geometry.n_spans"] + 1)

    def initial_state(self, inputs, t: float) -> tuple:
        return self.step(None, inputs, t, 0.0)

    def step(self, state, inputs, t: float, h: float) -> tuple:
        return (finite_input(inputs, "head_height_m"), finite_input(inputs, "pantograph_position_m"))

    def outputs(self, state: tuple) -> dict:
        height, _position = state
        return {"contact_force_N": self.stiffness_N_per_m * height, "wire_height_m": height, "uplift_m": height,
                "lateral_position_m": 0.0, "active_set_iterations": 0, "uplift_support_m": [0.0] * self.supports}

    def state_from_fields(self, fields) -> tuple:
        return tuple(float(value) for value in fields)

    def describe(self, state: tuple) -> str:
        return f"head at {state[0]:g} m"

"""The EN 50318 pantograph as a co-simulation component sees it (the ``modelkit.model`` protocol).

Inputs: the contact force on the head at the end of each step, and the external load
(forces on head and frame, the base's motion; all 0 when not connected). Outputs: head
and frame height and velocity, the position along the track and the running speed. The
Pantograph FMU's slave only maps FMI variables onto this class.

>>> from pantograph_fmu.parameters import default_parameters
>>> model = PantographModel.from_parameters(default_parameters(), log=None)
>>> inputs = {"contact_force_N": 118.0, **dict.fromkeys(EXTERNAL_INPUTS, 0.0)}
>>> state = model.initial_state(inputs, t=0.0)          # at rest under initial.contact_force_N
>>> round(model.outputs(state)["head_height_m"], 6)
0.044286
>>> model.outputs(model.step(state, inputs, t=0.0, h=1e-3))["pantograph_position_m"]  # 250 km/h for 1 ms
0.06944444444444445
"""
from __future__ import annotations

import operator
from typing import NamedTuple

import numpy as np

from modelkit.integrators import GeneralizedAlpha
from modelkit.model import StepSizeCache, finite_input

from .lumped import LumpedPantograph, PantographDynamics, PantographState

STEPPERS_KEPT = 4
# The external load's inputs, in the order of LumpedPantograph.external_load.
EXTERNAL_INPUTS = ("head_force_N", "frame_force_N", "base_height_m", "base_velocity_m_per_s")
_external_values = operator.itemgetter(*EXTERNAL_INPUTS)  # (a third of a generator's time, at every step)


class RunningPantograph(NamedTuple):
    """The pantograph's motion at a time, and the time its run started (the position follows from both).
    A named tuple: a value, and quick to make at every step."""
    motion: PantographState
    time_s: float
    start_time_s: float


class PantographModel:
    """A two-mass pantograph running at constant speed, steppers by step size."""

    def __init__(self, pantograph: LumpedPantograph, p):
        self.pantograph, self.p = pantograph, p
        self.speed_m_per_s, self.start_position_m = p["run.speed_kmh"] / 3.6, p["run.start_position_m"]
        self.steppers = StepSizeCache(STEPPERS_KEPT)

    @classmethod
    def from_parameters(cls, p, log) -> "PantographModel":
        return cls(LumpedPantograph.from_parameters(p), p)

    def _external(self, inputs):
        """The external load of the inputs (None when they are all zero, the EN 50318 case)."""
        if not any(_external_values(inputs)):
            return None
        return self.pantograph.external_load(*(finite_input(inputs, name) for name in EXTERNAL_INPUTS))

    def stepper(self, h: float) -> PantographDynamics:
        return self.steppers.get(h, self._new_stepper)

    def _new_stepper(self, h: float) -> PantographDynamics:
        scheme = GeneralizedAlpha.named(self.p["solver.integrator"], h, self.p["solver.hht_alpha"])
        return PantographDynamics(self.pantograph, scheme)

    # -- the protocol ---------------------------------------------------------------------------------
    def initial_state(self, inputs, t: float) -> RunningPantograph:
        """At rest under the contact force: the input (``initial.use_contact_force_input``) or the
        parameter ``initial.contact_force_N``, and the external load."""
        force = finite_input(inputs, "contact_force_N") if self.p["initial.use_contact_force_input"] else self.p["initial.contact_force_N"]
        external = self._external(inputs)
        motion = PantographState(self.pantograph.static_position(force, external), np.zeros(2), np.zeros(2), force,
                                 external=external)
        return RunningPantograph(motion, t, t)

    def step(self, state: RunningPantograph, inputs, t: float, h: float) -> RunningPantograph:
        motion = self.stepper(h).step(state.motion, finite_input(inputs, "contact_force_N"), self._external(inputs))
        return RunningPantograph(motion, t + h, state.start_time_s)

    def outputs(self, state: RunningPantograph) -> dict:
        head_height, frame_height = state.motion.position.tolist()
        head_velocity, frame_velocity = state.motion.velocity.tolist()
        return {"head_height_m": head_height, "head_velocity_m_per_s": head_velocity,
                "frame_height_m": frame_height, "frame_velocity_m_per_s": frame_velocity,
                "pantograph_position_m": float(self.start_position_m
                                               + self.speed_m_per_s * (state.time_s - state.start_time_s)),
                "speed_m_per_s": float(self.speed_m_per_s)}

    def describe(self, state: RunningPantograph) -> str:
        return (f"at rest under a contact force of {state.motion.contact_force:.3f} N, head at "
                f"{state.motion.position[0]:.6f} m")

    def state_from_fields(self, fields: list) -> RunningPantograph:
        """The state back from its serialised fields (``packed`` is dropped: the arrays are no views of one)."""
        m, time_s, start_time_s = fields
        motion = PantographState(m["position"], m["velocity"], m["acceleration"], m["contact_force"],
                                 external=m["external"])
        return RunningPantograph(motion, time_s, start_time_s)

"""The catenary as a co-simulation component sees it (the ``modelkit.model`` protocol).

Inputs: the pantograph's position along the track and its head height, at the end of
each step (the head is prescribed within the step). Outputs: the contact force, the
contact wire's height, uplift and lateral position at the contact point, the uplift at
every support (steady-arm registration point) and the active-set iterations of the step.
The Catenary FMU's slave only maps FMI variables onto this class, so everything an FMU
does here runs and is tested without FMI.

>>> from catenary_fmu.parameters import default_parameters
>>> p = default_parameters().with_overrides({"geometry.n_spans": 2})
>>> model = CatenaryModel.from_parameters(p, log=None)
>>> state = model.initial_state({"pantograph_position_m": 30.0, "head_height_m": 0.06}, t=0.0)
>>> out = model.outputs(state)
>>> round(out["contact_force_N"], 1), len(out["uplift_support_m"])
(123.6, 3)
>>> stepped = model.step(state, {"pantograph_position_m": 30.1, "head_height_m": 0.06}, t=0.0, h=1e-3)
>>> model.outputs(stepped)["active_set_iterations"] >= 1
True
"""
from __future__ import annotations

from typing import NamedTuple

from modelkit.errors import ModelError
from modelkit.integrators import GeneralizedAlpha
from modelkit.model import StepSizeCache, finite_input

from . import build
from .dynamics import CatenaryDynamics, State
from .geometry import CONTACT_W
from .static_contact import StaticContactSolver

STEPPERS_KEPT = 4  # time steppers (one per communication step size) kept factorised


class CatenaryState(NamedTuple):
    """The catenary's motion and what its last step (or the static contact) gave at the contact point.
    A named tuple: a value, and quick to make at every step."""
    motion: State
    contact_force_N: float
    wire_height_m: float
    uplift_m: float
    lateral_position_m: float
    active_set_iterations: int


class CatenaryModel:
    """A catenary (structure, static shape, steppers by step size) driven by a pantograph's position and head."""

    def __init__(self, dynamics: CatenaryDynamics, p, log):
        self.p, self.log = p, log
        self.dynamics = dynamics
        lay = dynamics.structure.layout
        self.arm_dofs = lay.dof(dynamics.structure.arm_nodes, CONTACT_W)
        self.static_arms = dynamics.shape.displacement[self.arm_dofs]
        self.x_range = (float(lay.x[0]), float(lay.x[-1]))
        self.statics = StaticContactSolver(dynamics)
        self.steppers = StepSizeCache(STEPPERS_KEPT, {dynamics.scheme.h: dynamics})
        self.step_size_bound_s = p.entry("solver.time_step_s").maximum
        if log is not None:
            log.info(f"catenary built: {lay.n_spans} spans, {dynamics.structure.n_dofs} unknowns, wires from "
                     f"{self.x_range[0]:g} m to {self.x_range[1]:g} m")

    @classmethod
    def from_parameters(cls, p, log) -> "CatenaryModel":
        return cls(build(p), p, log)

    # -- inputs ---------------------------------------------------------------------------------------
    def _position(self, inputs) -> float:
        x = inputs["pantograph_position_m"]
        lo, hi = self.x_range
        if not lo <= x <= hi:
            raise ModelError(f"pantograph_position_m = {x!r} m lies outside the catenary "
                             f"(wires from {lo:g} m to {hi:g} m)")
        return x

    # -- the protocol ---------------------------------------------------------------------------------
    def initial_state(self, inputs, t: float) -> CatenaryState:
        """At rest in the static shape, in static contact with the head held at its input height."""
        x = self._position(inputs)
        contact = self.statics.solve(x, finite_input(inputs, "head_height_m"))
        d = contact.displacement
        wire = self.dynamics.wire_height(d, x)
        motion = self.dynamics.state_at_rest(d, contact_force=contact.force_N, contact_position=x)
        return CatenaryState(motion, float(contact.force_N), float(wire), float(wire - contact.static_height_m),
                             float(self.dynamics.lateral_position(d, x)), 0)

    def stepper(self, h: float) -> CatenaryDynamics:
        """The time stepper for communication step size ``h`` (its effective matrix depends on h)."""
        return self.steppers.get(h, self._new_stepper)

    def _new_stepper(self, h: float) -> CatenaryDynamics:
        if h > self.step_size_bound_s and self.log is not None:
            self.log.warn_once(f"h:{h}", f"communication step size {h} s is above solver.time_step_s's bound of "
                                         f"{self.step_size_bound_s} s: the catenary's waves are not resolved")
        p, base = self.p, self.dynamics
        scheme = GeneralizedAlpha.named(p["solver.integrator"], h, p["solver.hht_alpha"])
        stepper = CatenaryDynamics(base.structure, base.shape, scheme, base.contact_stiffness,
                                   base.max_active_set_iterations)
        if self.log is not None:
            self.log.info(f"catenary stepper factorised for step size h = {h!r} s")
        return stepper

    def step(self, state: CatenaryState, inputs, t: float, h: float) -> CatenaryState:
        """One step with the head prescribed; a contact or dropper set that does not settle raises
        ``ContactSolveError`` (a ``StepMayShrink``: a smaller step may settle)."""
        x, head = self._position(inputs), finite_input(inputs, "head_height_m")
        motion, contact = self.stepper(h).step(state.motion, x, head, 0.0)
        return CatenaryState(motion, contact.force_N, contact.wire_height_m, contact.uplift_m,
                             contact.lateral_position_m, contact.iterations)

    def outputs(self, state: CatenaryState) -> dict:
        return {"contact_force_N": state.contact_force_N, "wire_height_m": state.wire_height_m,
                "uplift_m": state.uplift_m, "lateral_position_m": state.lateral_position_m,
                "uplift_support_m": (state.motion.displacement[self.arm_dofs] - self.static_arms).tolist(),
                "active_set_iterations": state.active_set_iterations}

    def describe(self, state: CatenaryState) -> str:
        contact = " in static contact" if state.contact_force_N > 0 else ""
        return (f"static shape{contact} at x = {state.motion.contact_position:g} m, contact force "
                f"{state.contact_force_N:.3f} N")

    def state_from_fields(self, fields: list) -> CatenaryState:
        """The state back from its serialised fields (``fmuruntime.fmustate.state_from_bytes``)."""
        motion, *contact = fields
        return CatenaryState(State(**motion), *contact)


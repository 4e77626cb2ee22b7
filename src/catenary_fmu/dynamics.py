"""Time stepping of the catenary with bilinear droppers and a moving penalty contact.

Each step solves ``K_eff d₁ = r`` once with the pre-factorised banded matrix
(every dropper taken as a linear spring), then resolves the non-linear forces
exactly within the step on a small reduced system:

    d₁ = d₀* + w (Σ_{j slack} c_j g_j + f_c g_c),   g = K_eff⁻¹ b,

where ``b_j`` is the force pattern of dropper j, ``c_j`` the correction that cancels
a slack dropper's spring force, ``g_c`` the response to a unit contact force at
the pantograph's position (interpolated with the contact-wire element's Hermite
shape functions) and ``w`` the integrator's weight of forces at t₁. An active-set
iteration finds which droppers are slack and whether the pantograph touches,
so a change of dropper state within a step is resolved in that step. The
dropper columns ``g_j`` are computed once; the contact columns when the
pantograph enters an element. Each column is a local solve
(:func:`blocksolve.solve_local_into`): zero beyond the few dozen node positions from its load
where it exceeds 1e-30 of its peak (within 1e-28 of the peak of a whole solve).

The head may be given (``head_compliance = 0``) or coupled strongly: the caller
passes the head position it would reach without contact force and its
compliance, ``z_head = z_free - compliance·f_c``.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np

from modelkit.integrators import GeneralizedAlpha
from modelkit.model import StepMayShrink
from . import kernels
from .blocksolve import BLOCK, solve_local_into
from .chains import PAD, Chains, by_chains
from .kernels import hermite
from .packing import Packed
from .geometry import CONTACT_V, CONTACT_VSLOPE, CONTACT_W, CONTACT_WSLOPE
from .statics import StaticShape, factorize
from .structure import Structure

class ContactSolveError(StepMayShrink, RuntimeError):
    """The active-set iteration of a step did not settle (droppers and contact cycling)."""


@dataclass
class State:
    """Everything that determines the continuation of a run (saved and restored by the FMU).

    Treated as a value: :meth:`CatenaryDynamics.step` reads a state and returns a
    new one with new arrays, never writing into the old ones, so saved states
    may share arrays with the live one (``copy`` makes an independent one).
    """
    time: float
    displacement: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    slack: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    slack_correction: np.ndarray = field(default_factory=lambda: np.zeros(0))
    contact_force: float = 0.0
    contact_position: float = 0.0

    def copy(self) -> "State":
        return replace(self, displacement=self.displacement.copy(), velocity=self.velocity.copy(),
                       acceleration=self.acceleration.copy(), slack=self.slack.copy(),
                       slack_correction=self.slack_correction.copy())


class ContactResult(NamedTuple):
    """What a step gave at the contact point (a named tuple: a value, and quick to make at every step)."""
    force_N: float
    wire_height_m: float        # contact-wire height at the contact point, relative to nominal
    uplift_m: float             # the same, relative to the static shape without pantograph
    lateral_position_m: float   # stagger plus lateral displacement of the contact wire there
    head_height_m: float
    iterations: int


@dataclass
class _ContactElement:
    """What the reduced system needs of the contact-wire element under the pantograph, set
    (:func:`kernels.enter_element`, into the same buffers) when the pantograph enters it."""
    bounds: tuple[float, float]  # (x₀, x₁) of the element
    dofs: np.ndarray          # (w₀, w₀', w₁, w₁') of the contact wire, then its (v₀, v₀', v₁, v₁')
    geometry: np.ndarray      # (x₀, length, stagger₀, stagger₁, static shape at the four w unknowns)
    node_columns: np.ndarray  # the kept nodes' columns, a slot each (kernels.Floats.NODE_COLUMNS)
    slots: np.ndarray         # the slots of the element's first and second node
    window: np.ndarray        # entries where its four columns may be non-zero, [start, end)
    dropper_coupling: np.ndarray  # b_j · K_eff⁻¹ e_k, (4, n_droppers)
    self_block: np.ndarray    # e_l · K_eff⁻¹ e_k, (4, 4)

    @property
    def first_columns(self) -> np.ndarray:
        """K_eff⁻¹ e_k for the first node's w, w', (2, n), zero outside ``window``."""
        return self.node_columns[self.slots[0]]

    @property
    def second_columns(self) -> np.ndarray:
        """The same for the second node."""
        return self.node_columns[self.slots[1]]


NODES_KEPT = 4  # contact-wire nodes whose columns are kept (the element's two, and the two before)


_NO_SLACK = np.zeros(0, dtype=np.int64)  # the slack droppers of a state with none (never written: size 0)
_NO_CORRECTION = np.zeros(0)


class CatenaryDynamics:
    def __init__(self, structure: Structure, shape: StaticShape, scheme: GeneralizedAlpha,
                 contact_stiffness: float, max_active_set_iterations: int):
        self.structure, self.shape, self.scheme = structure, shape, scheme
        damping = structure.damping()
        c_m, c_c, c_k = scheme.effective_coefficients()
        k_eff = c_m * structure.mass + c_k * structure.stiffness
        if damping is not None:
            k_eff = k_eff + c_c * damping
        self.factor = factorize(k_eff)
        self.force_weight = c_k
        n, nd = structure.n_dofs, structure.dropper_top.size
        top, bottom = structure.dropper_top, structure.dropper_bottom
        mass, stiffness = (by_chains(m) for m in (structure.mass, structure.stiffness))
        lower, diag_inv, upper, lower_cross, diag_inv_cross, upper_cross, cross = self.factor.factors
        # What kernels.step takes, constants and work space, in two packed buffers (its arguments
        # would cost more than a tenth of the step one by one: catenary_fmu.packing). The
        # attributes below are views into them; the factors are a copy of self.factor's.
        F, I = kernels.Floats, kernels.Integers
        self._floats = Packed(np.float64, {
            F.COEFFICIENTS: np.array([scheme.h, scheme.beta, scheme.gamma, scheme.alpha_m, scheme.alpha_f,
                                      c_m, c_c, c_k, *structure.rayleigh]),
            F.STIFFNESSES: np.array([structure.dropper_stiffness, contact_stiffness]),
            F.LOAD: shape.constant_load(structure),
            F.MASS_PAIRS: mass.pairs, F.MASS_PREVIOUS: mass.previous, F.MASS_VALUES: mass.point_values,
            F.STIFFNESS_PAIRS: stiffness.pairs, F.STIFFNESS_PREVIOUS: stiffness.previous,
            F.STIFFNESS_VALUES: stiffness.point_values, F.NODE_X: structure.layout.x,
            F.LOWER: lower, F.DIAG_INV: diag_inv, F.UPPER: upper, F.LOWER_CROSS: lower_cross,
            F.DIAG_INV_CROSS: diag_inv_cross, F.UPPER_CROSS: upper_cross, F.PRELOAD: shape.dropper_preload,
            F.DROPPER_COLUMNS: (nd, n), F.DROPPER_COUPLING: (nd, nd), F.OPERANDS: (4, n + 2 * PAD), F.RHS: (n,),
            F.START_LOAD: (n,), F.SCRATCH: (2, nd), F.CORRECTION: (nd,), F.SHAPE: (4,), F.RESULT: (6,),
            F.NODE_COLUMNS: (NODES_KEPT, 2, n), F.ELEMENT_GEOMETRY: (8,), F.ELEMENT_DROPPER_COUPLING: (4, nd),
            F.ELEMENT_SELF_BLOCK: (4, 4), F.STAGGER: structure.layout.stagger, F.STATIC_SHAPE: shape.displacement,
            F.UNIT_LOAD: np.zeros(n)})
        self._integers = Packed(np.int64, {
            I.SETTINGS: np.array([structure.droppers_linear, int(max_active_set_iterations)]),
            I.MASS_START: mass.point_start, I.MASS_ROWS: mass.point_rows, I.MASS_COLS: mass.point_cols,
            I.STIFFNESS_START: stiffness.point_start, I.STIFFNESS_ROWS: stiffness.point_rows,
            I.STIFFNESS_COLS: stiffness.point_cols, I.CROSS: cross, I.TOP: top, I.BOTTOM: bottom,
            I.DROPPER_WINDOWS: (nd, 2), I.SLACK: (nd,), I.NEW_SLACK: (nd,), I.ELEMENT_DOFS: (8,),
            I.ELEMENT_WINDOW: (2,), I.ELEMENT_SLOTS: (2,), I.NODE_WINDOWS: np.zeros((NODES_KEPT, 2), np.int64),
            I.SLOT_NODES: np.full(NODES_KEPT, -1, np.int64), I.SLOT_USES: np.zeros(NODES_KEPT, np.int64)})
        floats, integers = self._floats.views, self._integers.views
        self.load = floats[F.LOAD]
        self._coefficients = floats[F.COEFFICIENTS]
        self._matrices = (Chains(floats[F.MASS_PAIRS], floats[F.MASS_PREVIOUS], integers[I.MASS_START],
                                 integers[I.MASS_ROWS], integers[I.MASS_COLS], floats[F.MASS_VALUES]),
                          Chains(floats[F.STIFFNESS_PAIRS], floats[F.STIFFNESS_PREVIOUS], integers[I.STIFFNESS_START],
                                 integers[I.STIFFNESS_ROWS], integers[I.STIFFNESS_COLS], floats[F.STIFFNESS_VALUES]))
        self.n_solves = 0  # whole solves (one a step)
        self.n_local_solves = 0  # local ones (solve_local_into): dropper and contact columns
        self.n_predictions = 0
        self._unit = floats[F.UNIT_LOAD]  # a load for local solves, zero between them
        self._dropper_columns, self._dropper_windows = floats[F.DROPPER_COLUMNS], integers[I.DROPPER_WINDOWS]
        for j in range(nd):
            self._local_solve((top[j], bottom[j]), (-1.0, 1.0), self._dropper_columns[j], self._dropper_windows[j])
        self._dropper_coupling = floats[F.DROPPER_COUPLING]
        self._dropper_coupling[:] = self._dropper_columns[:, bottom] - self._dropper_columns[:, top]
        # Work space of kernels.step (see kernels.Floats and kernels.Integers).
        self._operands, self._rhs, self._start_load = floats[F.OPERANDS], floats[F.RHS], floats[F.START_LOAD]
        self._scratch, self._new_slack = floats[F.SCRATCH], integers[I.NEW_SLACK]
        self._slack, self._correction = integers[I.SLACK], floats[F.CORRECTION]
        self._shape, self._result = floats[F.SHAPE], floats[F.RESULT]
        self._element = _ContactElement(  # none yet: bounds that hold no position
            bounds=(np.inf, -np.inf), dofs=integers[I.ELEMENT_DOFS], geometry=floats[F.ELEMENT_GEOMETRY],
            node_columns=floats[F.NODE_COLUMNS], slots=integers[I.ELEMENT_SLOTS], window=integers[I.ELEMENT_WINDOW], dropper_coupling=floats[F.ELEMENT_DROPPER_COUPLING],
            self_block=floats[F.ELEMENT_SELF_BLOCK])
        self._last_prediction = None

    @property
    def contact_stiffness(self) -> float:
        """The penalty stiffness of the contact [N/m] (as the step reads it: in its packed constants)."""
        return float(self._floats.views[kernels.Floats.STIFFNESSES][1])

    @property
    def max_active_set_iterations(self) -> int:
        return int(self._integers.views[kernels.Integers.SETTINGS][1])

    # -- matrix products -------------------------------------------------------------------
    def mass_times(self, x):
        return self.structure.mass @ x

    def stiffness_times(self, x):
        return self.structure.stiffness @ x

    # -- states ----------------------------------------------------------------------------
    def state_at_rest(self, displacement: np.ndarray | None = None, contact_force: float = 0.0,
                      contact_position: float = 0.0) -> State:
        d = self.shape.displacement.copy() if displacement is None else displacement.copy()
        n = d.size
        return State(time=0.0, displacement=d, velocity=np.zeros(n), acceleration=np.zeros(n),
                     contact_force=contact_force, contact_position=contact_position)

    # -- contact geometry ------------------------------------------------------------------
    def contact_interpolation(self, x_track: float) -> tuple[np.ndarray, np.ndarray]:
        """Contact-wire vertical unknowns of the element under ``x_track`` and their shape functions."""
        lay = self.structure.layout
        e, xi = lay.element_at(x_track)
        dofs = np.array([lay.dof(e, CONTACT_W), lay.dof(e, CONTACT_WSLOPE),
                         lay.dof(e + 1, CONTACT_W), lay.dof(e + 1, CONTACT_WSLOPE)])
        return dofs, hermite(xi, lay.x[e + 1] - lay.x[e])

    def _contact_element(self, x_track: float) -> _ContactElement:
        element = self._element
        if element.bounds[0] <= x_track <= element.bounds[1]:
            return element
        x0, x1, local_solves = kernels.enter_element(x_track, self._floats.buffer, self._floats.layout,
                                                     self._integers.buffer, self._integers.layout)
        element.bounds = (x0, x1)
        self.n_local_solves += local_solves
        return element

    def _local_solve(self, dofs, values, out: np.ndarray, window: np.ndarray) -> None:
        """K_eff⁻¹ b for the load b of ``values`` at ``dofs`` (all in one block) into ``out``, which
        must be zero outside the window it gets (``window``): :func:`blocksolve.solve_local_into`."""
        unit, block = self._unit, dofs[0] // BLOCK
        if any(dof // BLOCK != block for dof in dofs):  # (a dropper joins the two wires at one node position)
            raise ValueError(f"a local solve's load must lie in one block of {BLOCK} unknowns, got unknowns {list(dofs)}")
        unit[list(dofs)] = values
        solve_local_into(*self.factor.factors, unit, block, block, out, window)
        unit[list(dofs)] = 0.0
        self.n_local_solves += 1

    def wire_height(self, displacement: np.ndarray, x_track: float) -> float:
        dofs, shape = self.contact_interpolation(x_track)
        return float(shape @ displacement[dofs])

    def lateral_position(self, displacement: np.ndarray, x_track: float) -> float:
        """Lateral position of the contact wire at ``x_track``: stagger plus lateral displacement [m]."""
        lay = self.structure.layout
        e, xi = lay.element_at(x_track)
        shape = hermite(xi, lay.x[e + 1] - lay.x[e])
        dofs = np.array([lay.dof(e, CONTACT_V), lay.dof(e, CONTACT_VSLOPE),
                         lay.dof(e + 1, CONTACT_V), lay.dof(e + 1, CONTACT_VSLOPE)])
        stagger = lay.stagger[e] + xi * (lay.stagger[e + 1] - lay.stagger[e])
        return float(stagger + shape @ displacement[dofs])

    # -- one step --------------------------------------------------------------------------
    def step(self, state: State, x_contact: float, head_free: float, head_compliance: float = 0.0
             ) -> tuple[State, ContactResult]:
        """Advance ``state`` by one time step with the pantograph at ``x_contact`` at the step end.

        One call of :func:`kernels.step` does the step's work. Stepping the same ``state``
        again (a co-simulation master iterating at frozen time restores it and retries with
        another head position) reuses its right-hand side and the forward sweep over it: the
        backward sweep, the contact and dropper resolution and the correction are redone, with
        the same result as a full step.
        """
        s = self.scheme
        self._contact_element(x_contact)
        predict = not self._predicted(state)
        ns = state.slack.size
        if ns:
            self._slack[:ns], self._correction[:ns] = state.slack, state.slack_correction
        n = state.displacement.size
        d1, v1, a1 = np.empty(n), np.empty(n), np.empty(n)
        if predict:  # the buffers are overwritten from here on: a step that raises leaves no state's prediction
            self._last_prediction = None
        ns = kernels.step(state.displacement, state.velocity, state.acceleration, state.contact_force,
                          state.contact_position, predict, ns, x_contact, head_free, head_compliance,
                          self._floats.buffer, self._floats.layout, self._integers.buffer, self._integers.layout,
                          d1, v1, a1)
        self.n_solves += 1
        if predict:
            self.n_predictions += 1
            self._last_prediction = ((state.displacement, state.velocity, state.acceleration, state.slack,
                                      state.slack_correction), (state.time, state.contact_force,
                                                                state.contact_position))
        force, wire, head, iterations, uplift, lateral = self._result.tolist()
        if iterations < 0:
            raise ContactSolveError(f"dropper/contact active set did not settle within "
                                    f"{self.max_active_set_iterations} iteration(s) in the step to "
                                    f"t = {state.time + s.h:.6g} s (h = {s.h:g} s)")
        slack, correction = ((self._slack[:ns].copy(), self._correction[:ns].copy()) if ns
                             else (_NO_SLACK, _NO_CORRECTION))
        new_state = State(state.time + s.h, d1, v1, a1, slack, correction, force, x_contact)
        return new_state, ContactResult(force, wire, uplift, lateral, head, int(iterations))

    def _predicted(self, state: State) -> bool:
        """Whether the work buffers hold the predictor and right-hand side of ``state``.

        They hold those of the last state stepped from (only the next new prediction
        overwrites them); that state is recognised by the identity of its arrays (never
        written to, see :class:`State`) and the equality of its scalars.
        """
        cached = self._last_prediction
        if cached is None:
            return False
        arrays, scalars = cached
        return (scalars == (state.time, state.contact_force, state.contact_position)
                and arrays[0] is state.displacement and arrays[1] is state.velocity
                and arrays[2] is state.acceleration and arrays[3] is state.slack
                and arrays[4] is state.slack_correction)

    def dropper_tension(self, state: State) -> np.ndarray:
        st = self.structure
        t = self.shape.dropper_preload + st.dropper_stiffness * (state.displacement[st.dropper_top]
                                                                 - state.displacement[st.dropper_bottom])
        return t if st.droppers_linear else np.maximum(t, 0.0)

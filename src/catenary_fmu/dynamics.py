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
pantograph enters an element.

The head may be given (``head_compliance = 0``) or coupled strongly: the caller
passes the head position it would reach without contact force and its
compliance, ``z_head = z_free - compliance·f_c``.
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field, replace

import numpy as np

from modelkit.integrators import GeneralizedAlpha
from modelkit.model import StepMayShrink
from . import kernels
from .assembly import hermite
from .geometry import CONTACT_V, CONTACT_VSLOPE, CONTACT_W, CONTACT_WSLOPE
from .statics import StaticShape, factorize, solve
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


@dataclass(frozen=True)
class ContactResult:
    force_N: float
    wire_height_m: float        # contact-wire height at the contact point, relative to nominal
    uplift_m: float             # the same, relative to the static shape without pantograph
    lateral_position_m: float   # stagger plus lateral displacement of the contact wire there
    head_height_m: float
    iterations: int


@dataclass(frozen=True)
class _ContactElement:
    """What the reduced system needs of one contact-wire element, computed when the pantograph enters it."""
    dofs: np.ndarray          # (w₀, w₀', w₁, w₁') of the contact wire
    lateral_dofs: np.ndarray  # (v₀, v₀', v₁, v₁')
    stagger: tuple[float, float]
    static_heights: np.ndarray  # static shape at ``dofs``
    x0: float
    length: float
    columns: np.ndarray       # K_eff⁻¹ e_k for those four unknowns, (4, n)
    dropper_coupling: np.ndarray  # b_j · K_eff⁻¹ e_k, (4, n_droppers)
    self_block: np.ndarray    # e_l · K_eff⁻¹ e_k, (4, 4)


class CatenaryDynamics:
    def __init__(self, structure: Structure, shape: StaticShape, scheme: GeneralizedAlpha,
                 contact_stiffness: float, max_active_set_iterations: int):
        self.structure, self.shape, self.scheme = structure, shape, scheme
        self.contact_stiffness = contact_stiffness
        self.max_active_set_iterations = int(max_active_set_iterations)
        self.load = shape.constant_load(structure)
        self._damping = structure.damping()
        c_m, c_c, c_k = scheme.effective_coefficients()
        k_eff = c_m * structure.mass + c_k * structure.stiffness
        if self._damping is not None:
            k_eff = k_eff + c_c * self._damping
        self.factor = factorize(k_eff)
        self.force_weight = c_k
        self._coefficients = np.array([scheme.h, scheme.beta, scheme.gamma, scheme.alpha_m, scheme.alpha_f,
                                       c_m, c_c, c_k])
        n = structure.n_dofs
        self._matrices = tuple(kernels.by_diagonals(m, n) for m in (structure.mass, structure.stiffness,
                                                                       self._damping)) + (self._damping is not None,)
        self._work = [np.empty(n) for _ in range(4)]
        top, bottom = structure.dropper_top, structure.dropper_bottom
        pattern = structure.dropper_pattern().toarray()
        self._dropper_columns = np.ascontiguousarray(solve(self.factor, pattern).T)  # (nd, n)
        self._dropper_coupling = self._dropper_columns[:, bottom] - self._dropper_columns[:, top]
        self._node_columns: OrderedDict[int, np.ndarray] = OrderedDict()
        self._element: _ContactElement | None = None
        self._element_index = -1
        self._last_prediction = None
        self.n_solves = 0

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

    def _contact_element(self, x_track: float) -> tuple[_ContactElement, np.ndarray]:
        lay = self.structure.layout
        e = self._element_index
        if not (e >= 0 and lay.x[e] <= x_track <= lay.x[e + 1]):
            e, _ = lay.element_at(x_track)
            dofs, _ = self.contact_interpolation(x_track)
            columns = np.vstack([self._columns_of_node(e), self._columns_of_node(e + 1)])
            st = self.structure
            self._element = _ContactElement(
                dofs=dofs, lateral_dofs=dofs + (CONTACT_V - CONTACT_W),
                stagger=(float(lay.stagger[e]), float(lay.stagger[e + 1])),
                static_heights=self.shape.displacement[dofs], x0=float(lay.x[e]), length=float(lay.x[e + 1] - lay.x[e]), columns=columns,
                dropper_coupling=columns[:, st.dropper_bottom] - columns[:, st.dropper_top],
                self_block=columns[:, dofs])
            self._element_index = e
        el = self._element
        return el, hermite((x_track - el.x0) / el.length, el.length)

    def _columns_of_node(self, node: int) -> np.ndarray:
        """K_eff⁻¹ e for the contact wire's vertical displacement and slope at ``node``, (2, n)."""
        cols = self._node_columns.get(node)
        if cols is None:
            lay = self.structure.layout
            unit = np.zeros((self.structure.n_dofs, 2))
            unit[[lay.dof(node, CONTACT_W), lay.dof(node, CONTACT_WSLOPE)], [0, 1]] = 1.0
            cols = np.ascontiguousarray(solve(self.factor, unit).T)
            self.n_solves += 2
            self._node_columns[node] = cols
            if len(self._node_columns) > 4:
                self._node_columns.popitem(last=False)
        return cols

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

        Stepping the same ``state`` again (a co-simulation master iterating at frozen
        time restores it and retries with another head position) reuses its predictor and
        right-hand side: one solve and the contact and dropper resolution are redone, with
        the same result as a full step.
        """
        s, st = self.scheme, self.structure
        d0, d_pred, v_pred = self._prediction(state)

        element, shape = self._contact_element(x_contact)
        nd = st.dropper_top.size
        slack = np.empty(nd, np.int64)
        correction = np.empty(nd)
        ns = state.slack.size
        slack[:ns], correction[:ns] = state.slack, state.slack_correction
        result = np.empty(4)
        ns = kernels.contact_step(d0, st.dropper_top, st.dropper_bottom, self.shape.dropper_preload,
                                  st.dropper_stiffness, self._dropper_columns, self._dropper_coupling,
                                  st.droppers_linear, element.dofs, element.columns, element.dropper_coupling,
                                  element.self_block, shape, head_free, head_compliance, self.contact_stiffness,
                                  self.force_weight, state.contact_force > 0.0, self.max_active_set_iterations,
                                  slack, ns, correction, result)
        force, wire, head, iterations = result
        if iterations < 0:
            raise ContactSolveError(f"dropper/contact active set did not settle within "
                                    f"{self.max_active_set_iterations} iteration(s) in the step to "
                                    f"t = {state.time + s.h:.6g} s (h = {s.h:g} s)")
        d1, v1, a1 = d0, np.empty_like(d0), np.empty_like(d0)
        kernels.correct(d1, d_pred, v_pred, s.beta, s.gamma, s.h, v1, a1)
        new_state = State(time=state.time + s.h, displacement=d1, velocity=v1, acceleration=a1,
                          slack=slack[:ns].copy(), slack_correction=correction[:ns].copy(), contact_force=force,
                          contact_position=x_contact)
        xi = (x_contact - element.x0) / element.length
        lateral = (1 - xi) * element.stagger[0] + xi * element.stagger[1] + shape @ d1[element.lateral_dofs]
        return new_state, ContactResult(force_N=force, wire_height_m=wire, uplift_m=wire - shape @ element.static_heights,
                                        lateral_position_m=float(lateral), head_height_m=head,
                                        iterations=int(iterations))

    def _prediction(self, state: State) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """d₀ (the step end with every dropper linear and no contact; a new array), d̃ and ṽ.

        The predictor and right-hand side of the last state stepped from stay in the work
        buffers (only the next new prediction overwrites them); that state is recognised by
        the identity of its arrays (never written to, see :class:`State`) and the equality
        of its scalars, and stepping it again costs one solve.
        """
        key = (state.displacement, state.velocity, state.acceleration, state.slack, state.slack_correction)
        scalars = (state.time, state.contact_force, state.contact_position)
        d_pred, v_pred, work, rhs = self._work
        cached = self._last_prediction
        if not (cached is not None and cached[1] == scalars and all(a is b for a, b in zip(cached[0], key))):
            s = self.scheme
            load_old = self._nonlinear_force(state) + self.load if s.alpha_f else self.load
            kernels.predict_rhs(state.displacement, state.velocity, state.acceleration, self.load, load_old,
                                self._coefficients, *self._matrices, d_pred, v_pred, work, rhs)
            self._last_prediction = (key, scalars)
        self.n_solves += 1
        return solve(self.factor, rhs), d_pred, v_pred

    def _nonlinear_force(self, state: State) -> np.ndarray:
        """Slack-dropper corrections and contact force acting at the start of the step."""
        f = np.zeros(self.structure.n_dofs)
        st = self.structure
        if state.slack.size:
            np.add.at(f, st.dropper_bottom[state.slack], state.slack_correction)
            np.add.at(f, st.dropper_top[state.slack], -state.slack_correction)
        if state.contact_force:
            dofs, shape = self.contact_interpolation(state.contact_position)
            f[dofs] += state.contact_force * shape
        return f

    def dropper_tension(self, state: State) -> np.ndarray:
        st = self.structure
        t = self.shape.dropper_preload + st.dropper_stiffness * (state.displacement[st.dropper_top]
                                                                 - state.displacement[st.dropper_bottom])
        return t if st.droppers_linear else np.maximum(t, 0.0)

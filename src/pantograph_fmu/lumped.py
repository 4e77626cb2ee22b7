"""EN 50318 reference pantograph: head and frame masses on springs and dampers.

Unknowns q = (z_head, z_frame), upwards, from the nominal contact-wire height.
The static uplift F0 acts on the frame, the contact force (compression positive)
pushes the head down; external forces f_h on the head and f_f on the frame
(aerodynamics, say; upwards positive) and the vertical motion z_b of the base
the frame's spring and damper stand on (the vehicle roof, 0 at rest) enter the
load:

    m1 z1'' = -k1 (z1 - z2) - c1 (z1' - z2') - F_c + f_h
    m2 z2'' =  k1 (z1 - z2) + c1 (z1' - z2') - k2 (z2 - z_b) - c2 (z2' - z_b') + F0 + f_f

>>> p = LumpedPantograph(7.2, 15.0, 4200.0, 50.0, 10.0, 90.0, 120.0)
>>> q = p.static_position(contact_force=120.0 - 50.0 * 0.04)
>>> round(float(q[1]), 6)
0.04
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from modelkit.integrators import GeneralizedAlpha

from . import lumped_kernel as kernel


@dataclass(frozen=True)
class LumpedPantograph:
    head_mass: float
    frame_mass: float
    head_stiffness: float
    frame_stiffness: float
    head_damping: float
    frame_damping: float
    uplift_force: float

    @classmethod
    def from_parameters(cls, p) -> "LumpedPantograph":
        return cls(p["head.mass_kg"], p["frame.mass_kg"], p["head.stiffness_N_per_m"], p["frame.stiffness_N_per_m"],
                   p["head.damping_Ns_per_m"], p["frame.damping_Ns_per_m"], p["uplift.static_force_N"])

    def matrices(self):
        k1, k2, c1, c2 = self.head_stiffness, self.frame_stiffness, self.head_damping, self.frame_damping
        m = np.diag([self.head_mass, self.frame_mass])
        c = np.array([[c1, -c1], [-c1, c1 + c2]])
        k = np.array([[k1, -k1], [-k1, k1 + k2]])
        return m, c, k

    def load(self, contact_force: float) -> np.ndarray:
        return np.array([-contact_force, self.uplift_force])

    def external_load(self, head_force: float = 0.0, frame_force: float = 0.0, base_height: float = 0.0,
                      base_velocity: float = 0.0) -> np.ndarray:
        """The load of the external forces and the base motion, (on the head, on the frame) [N].

        >>> p = LumpedPantograph(7.2, 15.0, 4200.0, 50.0, 10.0, 90.0, 120.0)
        >>> p.external_load(head_force=3.0, base_height=0.01, base_velocity=0.1).tolist()
        [3.0, 9.5]
        """
        return np.array([head_force, frame_force + self.frame_stiffness * base_height
                         + self.frame_damping * base_velocity])

    def static_position(self, contact_force: float, external: np.ndarray | None = None) -> np.ndarray:
        """At rest under the contact force (and ``external_load(...)``, if given).

        >>> p = LumpedPantograph(7.2, 15.0, 4200.0, 50.0, 10.0, 90.0, 120.0)
        >>> raised = p.static_position(118.0, p.external_load(base_height=0.01)) - p.static_position(118.0)
        >>> [round(float(x), 12) for x in raised]     # a raised base lifts the whole pantograph
        [0.01, 0.01]
        """
        _, _, k = self.matrices()
        load = self.load(contact_force) if external is None else self.load(contact_force) + external
        return np.linalg.solve(k, load)

    def static_contact(self, wire_height: float, wire_compliance: float, contact_stiffness: float):
        """Static contact with a wire of height ``wire_height`` (no load) and compliance [m/N].

        Returns (contact force, head and frame positions).
        """
        _, _, k = self.matrices()
        # Head position under a contact force f is linear in f; so is the wire's; solve for f.
        q0, dq = self.static_position(0.0), self.static_position(1.0) - self.static_position(0.0)
        f = contact_stiffness * (q0[0] - wire_height) / (1.0 - contact_stiffness * (dq[0] - wire_compliance))
        if f <= 0:
            raise ValueError("the pantograph does not reach the contact wire in its static position")
        return f, q0 + f * dq


@dataclass
class PantographState:
    """Head and frame state. :class:`PantographDynamics` makes new arrays at every step and
    never writes into a state's, so saved states may share them (``copy`` for an independent one)."""

    position: np.ndarray       # (head, frame) [m]
    velocity: np.ndarray       # [m/s]
    acceleration: np.ndarray   # [m/s²]
    contact_force: float       # [N]
    packed: np.ndarray | None = None  # (position, velocity, acceleration) if the three are views of it
    external: np.ndarray | None = None  # external_load at this time (None: none)

    def copy(self) -> "PantographState":
        return PantographState(self.position.copy(), self.velocity.copy(), self.acceleration.copy(),
                               self.contact_force, external=None if self.external is None else self.external.copy())

    def vector(self) -> np.ndarray:
        if self.packed is not None:
            return self.packed
        return np.concatenate([self.position, self.velocity, self.acceleration])


class PantographDynamics:
    """Steps the lumped pantograph with a generalized-α scheme; the contact force enters implicitly.

    The step of a linear system is affine in its state and forces, so it is
    tabulated once from :class:`GeneralizedAlpha` (``_reference_step``) into ``table``
    and applied by one compiled call per step (:mod:`pantograph_fmu.lumped_kernel`).
    """

    def __init__(self, model: LumpedPantograph, scheme: GeneralizedAlpha):
        self.model, self.scheme = model, scheme
        self.m, self.c, self.k = model.matrices()
        c_m, c_c, c_k = scheme.effective_coefficients()
        self._k_eff_inv = np.linalg.inv(c_m * self.m + c_c * self.c + c_k * self.k)
        zero, units = np.zeros(kernel.STATE), np.eye(kernel.EXTERNAL)
        constant = self._reference_step(zero, 0.0, 0.0)

        def response(*args, **extra):
            return self._reference_step(*args, **extra) - constant

        # responses to a unit state entry, unit contact forces at the step start and end, and unit
        # external loads on the head and on the frame at the step start and end (lumped_kernel's columns)
        self.table = np.column_stack([*(response(e, 0.0, 0.0) for e in np.eye(kernel.STATE)),
                                      response(zero, 1.0, 0.0), constant, response(zero, 0.0, 1.0),
                                      *(response(zero, 0.0, 0.0, old_extra=e) for e in units),
                                      *(response(zero, 0.0, 0.0, new_extra=e) for e in units)])
        self.head_compliance = float(-self.table[0, kernel.NEW_FORCE])  # [m/N]

    def _reference_step(self, state: np.ndarray, old_force: float, new_force: float,
                        old_extra: np.ndarray | float = 0.0, new_extra: np.ndarray | float = 0.0) -> np.ndarray:
        s = self.scheme
        q, v, a = state[:2], state[2:4], state[4:]
        q_pred, v_pred = s.predict(q, v, a)
        r = s.rhs(self.m.__matmul__, self.c.__matmul__, self.k.__matmul__, q, v, a, q_pred, v_pred,
                  self.model.load(new_force) + new_extra, self.model.load(old_force) + old_extra)
        q1 = self._k_eff_inv @ r
        v1, a1 = s.correct(q1, q_pred, v_pred)
        return np.concatenate([q1, v1, a1])

    def state_at_rest(self, contact_force: float) -> PantographState:
        return PantographState(self.model.static_position(contact_force), np.zeros(2), np.zeros(2), contact_force)

    def free_step(self, state: PantographState, external: np.ndarray | None = None) -> np.ndarray:
        """The state at the step end (positions, velocities, accelerations) without the new contact
        force; ``external``: the external load at the step end (None: none)."""
        free = np.empty(kernel.STATE)
        kernel.free_step(self.table, state.vector(), state.contact_force, _external(state.external),
                         _external(external), free)
        return free

    def predict_head(self, state: PantographState) -> tuple[float, float, np.ndarray]:
        """Head position at the step end without contact force, its compliance [m/N], and the free step."""
        free = self.free_step(state)
        return float(free[0]), self.head_compliance, free

    def finish(self, free: np.ndarray, contact_force: float, external: np.ndarray | None = None) -> PantographState:
        new = np.empty(kernel.STATE)
        kernel.finish(self.table, free, contact_force, new)
        return _unpacked(new, contact_force, external)

    def step(self, state: PantographState, contact_force: float,
             external: np.ndarray | None = None) -> PantographState:
        """One step with the contact force (and the external load, if any) at its end given."""
        new = np.empty(kernel.STATE)
        kernel.step(self.table, state.vector(), state.contact_force, contact_force, _external(state.external),
                    _external(external), new)
        return _unpacked(new, contact_force, external)


def _unpacked(new: np.ndarray, contact_force: float, external: np.ndarray | None) -> PantographState:
    """The state whose position, velocity and acceleration are views of the kernels' ``new``."""
    return PantographState(new[:2], new[2:4], new[4:], contact_force, new, external)


def _external(load: np.ndarray | None) -> np.ndarray:
    """An external load as the kernels take it (``lumped_kernel.NO_EXTERNAL`` for none)."""
    return kernel.NO_EXTERNAL if load is None else load

"""Index-3 generalized-α time stepping of a planar multibody system, with joint dry friction.

The equations of motion in absolute coordinates (constant diagonal mass matrix M),

    M q̈ + Φ_qᵀ λ = f(q, q̇, u) + Wᵀ τ,      Φ(q) = 0,

are discretised as Arnold & Brüls (Multibody Syst. Dyn. 18, 2007) do: with the
algorithmic accelerations ``a``,

    q₁ = q₀ + h q̇₀ + h² ((½ − β) a₀ + β a₁),   q̇₁ = q̇₀ + h ((1 − γ) a₀ + γ a₁),
    (1 − α_m) a₁ + α_m a₀ = (1 − α_f) q̈₁ + α_f q̈₀,

and the position constraints are kept exactly at the end of every step (index 3),
so the constraint drift is the Newton tolerance and does not grow with time. The
Newton unknowns are q₁, the scaled multipliers λ/β′ and the scaled friction
torques τ/β′ (β′ = (1 − α_m) / ((1 − α_f) β h²)), which keeps the iteration
matrix well conditioned for small steps (Bottasso, Bauchau & Cardona 2007).

Dry friction in revolute joint k, with relative angular velocity ω_k = (W q̇)_k,
is set-valued: |τ_k| ≤ τ_max,k, and τ_k = −τ_max,k sign ω_k when the joint slips.
τ_max,k = τ₀,k + μ_k r_k |λ_k| (a constant torque plus Coulomb friction on the pin
of radius r_k under the joint's reaction force λ_k, taken at the start of the step:
with the limit moving inside the iteration, the pantograph's loops cycled between
sticking and slipping without converging; one step behind is 1 ms here). It is written as the
projection τ_k = proj[−τ_max, τ_max](τ_k − ρ ω_k), solved by a semi-smooth Newton
method: a sticking joint gets the equation ω_k = −c τ_k at the end of the step, a
slipping one its full friction torque. The creep compliance c (default 1e-7 rad/s
per N·m: a stuck joint under 10 N·m creeps at 1e-6 rad/s) only makes the torques
of joints that stick together in one closed loop determinate (rigid bodies leave
them statically indeterminate); the loop still breaks away when the friction of
all its joints, weighted by their transmission ratios, is exceeded.

The iteration matrix is built from the state at the start of every step and kept
for the step (rebuilt only when a joint changes between sticking and slipping or
convergence is slow), so a step is a deterministic function of (state, inputs,
step): a state saved and restored continues bit for bit.

>>> from pantograph_fmu.multibody.model import Body, RevoluteJoint, compile_system, constraint_residual
>>> s = compile_system([Body("rod", 1.0, 1.0 / 12, (0.5, 0.0))], [RevoluteJoint("pin", None, "rod", (0.0, 0.0))])
>>> stepper = Stepper(s, scheme_parameters("generalized-alpha", rho_infinity=0.9))
>>> state = stepper.initial_state(s.reference_q, np.zeros(3), np.zeros(0))
>>> for _ in range(100):
...     state = stepper.step(state, 1e-3, np.zeros(0))
>>> bool(np.abs(constraint_residual(s, state.q)).max() < 1e-12), round(state.time_s, 12)
(True, 0.1)
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from pantograph_fmu.multibody import kernels
from pantograph_fmu.multibody.model import (
    System, _constraint_terms, _force_terms, applied_force, constraint_jacobian, joint_rate_jacobian)

SCHEMES = ("generalized-alpha", "hht")


@dataclass(frozen=True)
class SchemeParameters:
    """α_m, α_f, β, γ of the generalized-α family (α weights the old values)."""

    alpha_m: float
    alpha_f: float
    beta: float
    gamma: float


def scheme_parameters(name: str, rho_infinity: float = 0.9, hht_alpha: float = 0.05) -> SchemeParameters:
    """Second-order members of the family.

    ``generalized-alpha``: Chung & Hulbert's optimal choice for spectral radius
    ρ∞ at infinite frequency; ``hht``: Hilber–Hughes–Taylor (α_m = 0, α_f = α).
    Both need some dissipation (ρ∞ < 1, α > 0): at index 3 the undamped
    trapezoidal rule lets velocities and reactions oscillate with period 2h and
    grow (seen on the four-bar of the tests, divergent after 1.1 s at h = 1 ms).

    >>> p = scheme_parameters("generalized-alpha", rho_infinity=0.5)
    >>> (round(p.alpha_m, 12), round(p.alpha_f, 12), round(p.beta, 12), round(p.gamma, 12))
    (0.0, 0.333333333333, 0.444444444444, 0.833333333333)
    """
    if name == "generalized-alpha":
        if not 0.0 <= rho_infinity < 1.0:
            raise ValueError(f"rho_infinity must lie in [0, 1) (got {rho_infinity})")
        am, af = (2 * rho_infinity - 1) / (rho_infinity + 1), rho_infinity / (rho_infinity + 1)
    elif name == "hht":
        if not 0.0 < hht_alpha <= 1.0 / 3.0:
            raise ValueError(f"hht_alpha must lie in (0, 1/3] (got {hht_alpha})")
        am, af = 0.0, hht_alpha
    else:
        raise ValueError(f"unknown scheme '{name}' (choose one of {', '.join(SCHEMES)})")
    gamma = 0.5 + af - am
    return SchemeParameters(am, af, 0.25 * (gamma + 0.5) ** 2, gamma)


@dataclass(frozen=True)
class State:
    """Everything a step needs, as plain arrays: copy it to save, hand it back to restore.

    ``acceleration`` is q̈, ``algorithmic_acceleration`` the a of the scheme;
    ``multipliers_N`` the constraint reactions λ [N, N·m]; ``friction_torque_Nm``
    the joint friction torques τ (zeros without friction).
    """

    time_s: float
    q: np.ndarray
    v: np.ndarray
    acceleration: np.ndarray
    algorithmic_acceleration: np.ndarray
    multipliers_N: np.ndarray
    friction_torque_Nm: np.ndarray

    def copy(self) -> "State":
        return replace(self, **{k: getattr(self, k).copy() for k in
                                ("q", "v", "acceleration", "algorithmic_acceleration", "multipliers_N",
                                 "friction_torque_Nm")})


class ConvergenceError(RuntimeError):
    """The Newton iteration of a step or a static solve did not converge."""


class Stepper:
    """Steps a :class:`System` (friction on or off); holds no state between steps."""

    def __init__(self, system: System, scheme: SchemeParameters, friction: bool = True,
                 creep_rad_per_s_per_Nm: float = 1e-7, tolerance_m: float = 1e-12, max_iterations: int = 40):
        self.system = system
        self.scheme = scheme
        has_friction = (system.rev_friction_Nm > 0) | (system.rev_friction_m > 0)
        # the joints whose friction torques are unknowns of the step (none with the switch off)
        self.friction_joints = np.nonzero(has_friction)[0] if friction else np.zeros(0, int)
        if not creep_rad_per_s_per_Nm > 0:
            raise ValueError(f"creep_rad_per_s_per_Nm must be positive (got {creep_rad_per_s_per_Nm})")
        self.creep = creep_rad_per_s_per_Nm
        self.tolerance_m = tolerance_m
        self.max_iterations = max_iterations
        self.w = joint_rate_jacobian(system)[self.friction_joints]
        self.m = system.mass_diagonal
        s, joints = system, self.friction_joints
        # the kernel's system arguments, gathered once (a step's Python part is mostly argument passing)
        self.system_arrays = (
            s.mass_diagonal, s.gravity_force, s.rev_a, s.rev_b, s.rev_sa, s.rev_sb, s.pri_a, s.pri_b, s.pri_sa,
            s.pri_sb, s.pri_normal, s.pri_angle_rad, s.driver_body, s.driver_s, s.driver_dir, s.spring_a,
            s.spring_b, s.spring_sa, s.spring_sb, s.spring_k, s.spring_c, s.spring_free_m, s.torsion_a,
            s.torsion_b, s.torsion_k, s.torsion_c, s.torsion_free_rad, s.force_body, s.force_s, s.force_dir,
            s.torque_a, s.torque_b, joints, s.rev_friction_Nm[joints], s.rev_friction_m[joints])
        self._zero_pose = np.zeros(3)
        self._no_targets = np.zeros(0)

    # -- friction law -------------------------------------------------------------------------
    def _joint_reactions(self, multipliers: np.ndarray) -> np.ndarray:
        """The reaction forces (k, 2) of the friction joints, from the multipliers."""
        return multipliers[:2 * self.system.friction_count].reshape(-1, 2)[self.friction_joints]

    def _friction_limit(self, multipliers: np.ndarray) -> np.ndarray:
        """τ_max of each friction joint [N·m] under the reactions in ``multipliers``."""
        lam = self._joint_reactions(multipliers)
        k = self.friction_joints
        return self.system.rev_friction_Nm[k] + self.system.rev_friction_m[k] * np.hypot(lam[:, 0], lam[:, 1])

    # -- initial state ------------------------------------------------------------------------
    def initial_state(self, q: np.ndarray, v: np.ndarray, inputs: np.ndarray, time_s: float = 0.0,
                      driver_acceleration: np.ndarray = np.zeros(0), base_pose: np.ndarray | None = None,
                      base_velocity: np.ndarray | None = None, base_acceleration: np.ndarray | None = None) -> State:
        """A state with consistent accelerations, reactions and friction torques at (q, v).

        Joints at rest stick if the torque that holds them is within their friction
        limit, and slip with the limit torque otherwise (an active-set iteration).
        The base (the ground) has the given pose, velocity and acceleration (default 0).
        """
        s, n, nc = self.system, self.system.coordinate_count, self.system.constraint_count
        nr = len(self.friction_joints)
        q, v = np.array(q, float), np.array(v, float)
        g, g_v, g_a = (np.zeros(3) if x is None else np.asarray(x, float)
                       for x in (base_pose, base_velocity, base_acceleration))
        jac = constraint_jacobian(s, q, g)
        eps = 1e-7
        # Φ_q q̈ = −(d/dt Φ_(q,g)) (q̇, ġ) − Φ_g g̈, the time derivative by a central difference
        # along the motion (exact at rest)
        motion = np.concatenate([v, g_v])
        curvature = (constraint_jacobian(s, q + eps * v, g + eps * g_v, with_base=True)
                     - constraint_jacobian(s, q - eps * v, g - eps * g_v, with_base=True)) @ motion / (2 * eps)
        curvature += constraint_jacobian(s, q, g, with_base=True)[:, n:] @ g_a
        f = applied_force(s, q, v, inputs, g, g_v)
        # relative rates of the friction joints; those on the ground turn against the base (a row of W
        # sums to +1 or −1 exactly when one side is the ground)
        omega = self.w @ v - g_v[2] * (self.w.sum(axis=1))
        sticking = np.abs(omega) < 1e-12
        torque = np.zeros(nr)
        lam = np.zeros(nc)
        for _ in range(50):
            stick_rows = self.w[sticking]
            k = np.block([[np.diag(self.m), jac.T, -stick_rows.T],
                          [jac, np.zeros((nc, nc + len(stick_rows)))],
                          [stick_rows, np.zeros((len(stick_rows), nc + len(stick_rows)))]])
            slip_torque = np.where(sticking, 0.0, torque)
            rhs = np.concatenate([f + self.w.T @ slip_torque,
                                  -curvature + np.pad(driver_acceleration, (nc - len(driver_acceleration), 0)),
                                  np.zeros(len(stick_rows))])
            # least squares: joints that stick together in a loop leave their torques indeterminate
            x = np.linalg.lstsq(k, rhs, rcond=None)[0]
            acc, lam = x[:n], x[n:n + nc]
            if not nr:
                break
            limit = self._friction_limit(lam)
            held = np.zeros(nr)
            held[sticking] = x[n + nc:]
            new_torque = np.where(sticking, held, -limit * np.sign(omega))
            breaks = sticking & (np.abs(held) > limit)
            new_torque[breaks] = limit[breaks] * np.sign(held[breaks])
            if np.array_equal(breaks, np.zeros(nr, bool)) and np.allclose(new_torque, torque, rtol=1e-13, atol=0):
                torque = new_torque
                break
            sticking = sticking & ~breaks
            torque = new_torque
        torques = np.zeros(s.friction_count)
        torques[self.friction_joints] = torque
        return State(float(time_s), q, v, acc, acc.copy(), lam, torques)

    # -- one step -----------------------------------------------------------------------------
    def step(self, state: State, h: float, inputs: np.ndarray, targets: np.ndarray | None = None,
             base_pose: np.ndarray | None = None, base_velocity: np.ndarray | None = None) -> State:
        """The state after a step of ``h`` seconds with ``inputs``, the drivers' ``targets`` and
        the base's pose and velocity (default at rest at (0, 0, 0)) at their end-of-step values."""
        s, p, joints = self.system, self.scheme, self.friction_joints
        inputs = np.asarray(inputs, float)
        targets = self._no_targets if targets is None else np.asarray(targets, float)
        if len(inputs) != len(s.input_names):
            raise ValueError(f"expected {len(s.input_names)} input values ({', '.join(s.input_names)}), "
                             f"got {len(inputs)}")
        if len(targets) != len(s.driver_names):
            raise ValueError(f"expected {len(s.driver_names)} driver targets, got {len(targets)}")
        if not h > 0:
            raise ValueError(f"the step must be positive (got {h} s)")
        q, v, acc, alg, lam, tau, iterations = kernels.generalized_alpha_step(
            state.q, state.v, state.acceleration, state.algorithmic_acceleration, state.multipliers_N,
            state.friction_torque_Nm[joints], h, p.alpha_m, p.alpha_f, p.beta, p.gamma, inputs, targets,
            self._zero_pose if base_pose is None else np.asarray(base_pose, float),
            self._zero_pose if base_velocity is None else np.asarray(base_velocity, float),
            *self.system_arrays, self.creep, self.tolerance_m, self.max_iterations)
        if iterations < 0:
            raise ConvergenceError(f"step at t = {state.time_s:.6f} s did not converge in "
                                   f"{self.max_iterations} iterations")
        torque = np.zeros(s.friction_count)
        torque[joints] = tau
        return State(state.time_s + h, q, v, acc, alg, lam, torque)


def static_equilibrium(system: System, q_guess: np.ndarray, inputs: np.ndarray, targets: np.ndarray = np.zeros(0),
                       tolerance_m: float = 1e-12, max_iterations: int = 100):
    """Frictionless static equilibrium: f(q, 0, u) = Φ_qᵀ λ, Φ(q, targets) = 0.

    Returns (q, λ); the last entries of λ are the drivers' forces (see
    :class:`~pantograph_fmu.multibody.model.PointDriver`).
    """
    s, n, nc = system, system.coordinate_count, system.constraint_count
    q = np.array(q_guess, float)
    lam = np.zeros(nc)
    zero_v = np.zeros(n)
    # the Newton matrix [[K, Φ_qᵀ], [Φ_q, 0]], filled in place at each iteration (np.block costs
    # more than the iteration's arithmetic; the same entries)
    matrix = np.zeros((n + nc, n + nc))
    for _ in range(max_iterations):
        # Φ, Φ_q and the Hessian's diagonal (at λ), f and K_t, each from one compiled call: the values of
        # constraint_residual, constraint_jacobian, constraint_hessian_diagonal, applied_force, force_tangents
        phi, jac_with_base, hessian_diagonal = _constraint_terms(s, q, lam, targets)
        jac = jac_with_base[:, :n]
        force, k_t, _ = _force_terms(s, q, zero_v, inputs)
        r = np.concatenate([jac.T @ lam - force, phi])
        matrix[:n, :n] = k_t + np.diag(hessian_diagonal[:n])
        matrix[:n, n:] = jac.T
        matrix[n:, :n] = jac
        dx = np.linalg.solve(matrix, r)
        step = np.abs(dx[:n]).max()
        scale = min(1.0, 0.2 / step) if step > 0 else 1.0      # limit the first, far-off updates
        q -= scale * dx[:n]
        lam -= scale * dx[n:]
        if step <= tolerance_m:
            return q, lam
    raise ConvergenceError(f"static equilibrium did not converge in {max_iterations} iterations "
                           f"(last change {step:.3e})")

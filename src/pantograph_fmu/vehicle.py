"""Rail vehicle, vertical dynamics: car body, two bogies, four wheelsets on Hertzian wheel–rail contact.

Seventeen coordinates, displacements from the static equilibrium on a smooth
track (upwards): car body (z, pitch θ, roll φ), bogies 1 (leading) and 2 (z, θ, φ),
wheelsets 1-4 (z, φ). A point at (x, y) of a body (x forward from its centre, y to
the left) rises by w = z + x θ + y φ (small angles: θ > 0 lifts the front, φ > 0
the left side). Primary (per axle box) and secondary (per side and bogie) springs
and dampers are linear; each wheel sits on its rail through a Hertzian spring,
compression only: with δ = δ₀ + z_rail − w_wheel, the contact force is
P = (δ/G)^{3/2} for δ > 0 and 0 otherwise (the wheel can lift, the run goes on),
δ₀ = G P₀^{2/3} under the static wheel load P₀. Gravity and the static preloads
cancel, so

    M q̈ + C q̇ + K q = Bᵀ (P(q, z_rail) − P₀),

B holding each wheel's contact row (w_wheel = B q). Time stepping: the
generalized-α family of ``modelkit.integrators`` (HHT-α as the published model),
with Newton iterations on the contact forces.

>>> from pantograph_fmu.multibody.pantograph import default_parameters
>>> vehicle = Vehicle.from_parameters(default_parameters())
>>> round(vehicle.static_wheel_load_N), round(vehicle.static_deflection_m * 1e6, 1)
(54527, 73.8)
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from numba import njit

from modelkit.integrators import GeneralizedAlpha
from pantograph_fmu.multibody.kernels import lu_factor, lu_solve
from pantograph_fmu.multibody.model import GRAVITY_M_PER_S2

CAR_BODY, BOGIES, WHEELSETS = 0, (3, 6), (9, 11, 13, 15)     # index of each body's first coordinate
COORDINATES = 17
SIDES = (1.0, -1.0)                                           # left, right (y > 0 to the left)


def _point(first: int, x_m: float, y_m: float, pitches: bool = True) -> np.ndarray:
    """The row L with w = L q for the point (x, y) of the body whose coordinates start at ``first``."""
    row = np.zeros(COORDINATES)
    row[first] = 1.0
    if pitches:
        row[first + 1] = x_m
        row[first + 2] = y_m
    else:                       # a wheelset: (z, roll) only
        row[first + 1] = y_m
    return row


@dataclass(frozen=True)
class Vehicle:
    """The vehicle's matrices, contact rows and static contact state."""

    mass_kg: np.ndarray                 # (17,) diagonal
    stiffness_N_per_m: np.ndarray       # (17, 17)
    damping_Ns_per_m: np.ndarray
    contact_rows: np.ndarray            # (8, 17): wheel i of wheelset i // 2, left then right
    wheel_delay_m: np.ndarray           # (8,) distance of each wheel behind the leading wheelset
    wheel_rail: np.ndarray              # (8,) 0 left rail, 1 right rail
    static_wheel_load_N: float
    hertz_G_m_per_N23: float
    roof_row: np.ndarray                # w of the pantograph base (on the car body)
    roof_height_m: float
    knee_leading: bool
    leading_wheelset_ahead_m: float     # the leading wheelset's distance ahead of the pantograph base

    @property
    def static_deflection_m(self) -> float:
        return self.hertz_G_m_per_N23 * self.static_wheel_load_N ** (2.0 / 3.0)

    @classmethod
    def from_parameters(cls, p) -> "Vehicle":
        v = {k.split(".", 1)[1]: p[k] for k in p if k.startswith("vehicle.")}
        m = np.zeros(COORDINATES)
        m[0:3] = v["car_body_mass_kg"], v["car_body_pitch_inertia_kgm2"], v["car_body_roll_inertia_kgm2"]
        for first in BOGIES:
            m[first:first + 3] = v["bogie_mass_kg"], v["bogie_pitch_inertia_kgm2"], v["bogie_roll_inertia_kgm2"]
        for first in WHEELSETS:
            m[first:first + 2] = v["wheelset_mass_kg"], v["wheelset_roll_inertia_kgm2"]
        half_base, half_bogies = v["wheelbase_m"] / 2, v["bogie_centre_spacing_m"] / 2
        if not half_base < half_bogies:
            raise ValueError("vehicle.wheelbase_m must be shorter than vehicle.bogie_centre_spacing_m")
        k = np.zeros((COORDINATES, COORDINATES))
        c = np.zeros_like(k)

        def connect(upper, lower, stiffness, damping):
            d = upper - lower
            k[:] += stiffness * np.outer(d, d)
            c[:] += damping * np.outer(d, d)

        bogie_x = (half_bogies, -half_bogies)
        for j, first in enumerate(BOGIES):
            for side in SIDES:
                y = side * v["secondary_half_spacing_m"]
                connect(_point(CAR_BODY, bogie_x[j], y), _point(first, 0.0, y),
                        v["secondary_stiffness_N_per_m"], v["secondary_damping_Ns_per_m"])
                for axle, x in enumerate((half_base, -half_base)):
                    y = side * v["primary_half_spacing_m"]
                    connect(_point(first, x, y), _point(WHEELSETS[2 * j + axle], 0.0, y, pitches=False),
                            v["primary_stiffness_N_per_m"], v["primary_damping_Ns_per_m"])
        wheelset_x = np.array([bogie_x[0] + half_base, bogie_x[0] - half_base,
                               bogie_x[1] + half_base, bogie_x[1] - half_base])
        rows, delay, rail = [], [], []
        for i, first in enumerate(WHEELSETS):
            for r, side in enumerate(SIDES):
                rows.append(_point(first, 0.0, side * v["contact_half_spacing_m"], pitches=False))
                delay.append(wheelset_x[0] - wheelset_x[i])
                rail.append(r)
        weight_N = GRAVITY_M_PER_S2 * (v["car_body_mass_kg"] + 2 * v["bogie_mass_kg"] + 4 * v["wheelset_mass_kg"])
        hertz = v["hertz_coefficient_m_per_N23"] * v["wheel_radius_m"] ** -0.149
        return cls(m, k, c, np.array(rows), np.array(delay), np.array(rail, dtype=int), weight_N / 8, hertz,
                   _point(CAR_BODY, v["pantograph_position_m"], 0.0), v["roof_height_m"],
                   v["pantograph_knee_leading"], float(wheelset_x[0] - v["pantograph_position_m"]))

    def contact_forces_N(self, q: np.ndarray, rail_heights_m: np.ndarray):
        """Wheel–rail forces P [N] (compression positive, 0 when lifted) and their stiffnesses dP/dδ [N/m]."""
        force, stiffness = np.empty(len(self.contact_rows)), np.empty(len(self.contact_rows))
        _hertz_at(self.contact_rows, np.asarray(q, float), np.asarray(rail_heights_m, float),
                  self.static_deflection_m, self.hertz_G_m_per_N23, force, stiffness)
        return force, stiffness

    def base_motion(self, q: np.ndarray, v: np.ndarray):
        """Pose (x, z, θ) and velocity of the pantograph's base frame, in the pantograph's coordinates.

        The mounting point at ``roof_height_m`` above the car body's centre of mass
        heaves by ``roof_row`` and moves back by height times pitch; the frame pitches
        with the car body. With the knee trailing, the pantograph's x and angles are
        the vehicle's mirrored.
        """
        pose, velocity = np.empty(3), np.empty(3)
        _base_motion(np.asarray(q, float), np.asarray(v, float), self.roof_row, self.roof_height_m,
                     self.knee_sign, pose, velocity)
        return pose, velocity

    @property
    def knee_sign(self) -> float:
        """+1 with the knee leading, −1 trailing: the pantograph's x and angles against the vehicle's."""
        return 1.0 if self.knee_leading else -1.0

    def base_load_N(self, pantograph_load: np.ndarray) -> np.ndarray:
        """The generalized load (17,) on the vehicle of a load (Fx, Fz, M, M_roll) on the base frame: force
        and pitching moment (about the mounting point) in the pantograph's coordinates, rolling moment
        about +x (lifting the left side). By virtual work through :meth:`base_motion` (linear in q: the
        load times its Jacobian); the mounting point is on the car body's centre line.

        >>> from pantograph_fmu.multibody.pantograph import default_parameters
        >>> vehicle = Vehicle.from_parameters(default_parameters())
        >>> load = vehicle.base_load_N(np.array([0.0, -100.0, 0.0, 5.0]))   # 100 N down, above the bogie
        >>> [round(float(x), 6) for x in load[:3]]                          # heave, pitch (x = 9.5 m), roll
        [-100.0, -950.0, 5.0]
        """
        load = np.empty(COORDINATES)
        _load_on_car_body(np.asarray(pantograph_load, float), self.roof_row, self.roof_height_m, self.knee_sign, load)
        return load

    def linear_stiffness_N_per_m(self) -> np.ndarray:
        """K with the contact springs linearised at the static wheel load: K + Bᵀ k_H B."""
        k_contact = 1.5 * self.static_wheel_load_N / self.static_deflection_m
        return self.stiffness_N_per_m + k_contact * self.contact_rows.T @ self.contact_rows


@dataclass(frozen=True)
class VehicleState:
    """Plain arrays and the time: copy to save, hand back to restore."""

    time_s: float
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    contact_load_N: np.ndarray          # Bᵀ (P − P₀) at time_s: the old load of the next step

    def copy(self) -> "VehicleState":
        return replace(self, q=self.q.copy(), v=self.v.copy(), a=self.a.copy(),
                       contact_load_N=self.contact_load_N.copy())


def at_rest(vehicle: Vehicle) -> VehicleState:
    """The static equilibrium on a smooth track."""
    zeros = np.zeros(COORDINATES)
    return VehicleState(0.0, zeros, zeros.copy(), zeros.copy(), zeros.copy())


def at_rest_on(vehicle: Vehicle, rail_heights_m: np.ndarray, time_s: float = 0.0,
               rail_velocities_m_per_s: np.ndarray | None = None, tolerance_m: float = 1e-13,
               max_iterations: int = 30) -> VehicleState:
    """The static equilibrium with each wheel's rail at ``rail_heights_m`` (8,): K q = Bᵀ (P(q) − P₀) (Newton).

    With the rails under the wheels moving at ``rail_velocities_m_per_s`` (a vehicle running over
    an irregular track), the vehicle moves quasi-statically with them: the velocity is the static
    solution's rate, (K + Bᵀ k_H B) q̇ = Bᵀ k_H ż_rail, and the acceleration balances the dampers,
    M q̈ = −C q̇. Starting at rest instead, the wheelsets would be struck by rails rising at a tenth
    of a metre per second at 160 km/h (wheels lifting, 240 kN peaks in the first 0.5 s).

    >>> from pantograph_fmu.multibody.pantograph import default_parameters
    >>> vehicle = Vehicle.from_parameters(default_parameters())
    >>> state = at_rest_on(vehicle, np.full(8, 1e-3))      # the whole track 1 mm higher
    >>> round(float(vehicle.roof_row @ state.q) * 1e3, 9)
    1.0
    """
    k, b = vehicle.stiffness_N_per_m, vehicle.contact_rows
    # from the linearised contact's answer: rails millimetres off lift every wheel of q = 0 (δ₀ = 74 µm)
    k_contact = 1.5 * vehicle.static_wheel_load_N / vehicle.static_deflection_m
    q = np.linalg.solve(vehicle.linear_stiffness_N_per_m(), b.T @ (k_contact * rail_heights_m))
    for _ in range(max_iterations):
        force, stiffness = vehicle.contact_forces_N(q, rail_heights_m)
        dq = np.linalg.solve(k + (b.T * stiffness) @ b, k @ q - b.T @ (force - vehicle.static_wheel_load_N))
        q = q - dq
        if np.abs(dq).max() <= tolerance_m:
            break
    else:
        raise RuntimeError("the vehicle's static equilibrium on the track did not converge")
    force, stiffness = vehicle.contact_forces_N(q, rail_heights_m)
    v = np.zeros(COORDINATES)
    if rail_velocities_m_per_s is not None:
        v = np.linalg.solve(k + (b.T * stiffness) @ b, b.T @ (stiffness * rail_velocities_m_per_s))
    return VehicleState(float(time_s), q, v, -(vehicle.damping_Ns_per_m @ v) / vehicle.mass_kg,
                        b.T @ (force - vehicle.static_wheel_load_N))


def step(vehicle: Vehicle, scheme: GeneralizedAlpha, state: VehicleState, rail_heights_m: np.ndarray,
         external_load_N: np.ndarray | None = None, tolerance_m: float = 1e-13,
         max_iterations: int = 30) -> VehicleState:
    """Advance by ``scheme.h`` with each wheel's rail height (8,) at the end of the step (Newton on the
    contacts), under a generalized ``external_load_N`` (17,) held over the step (default none)."""
    external = np.zeros(COORDINATES) if external_load_N is None else np.asarray(external_load_N, float)
    q, v, a, load, iterations = _step(vehicle.mass_kg, vehicle.damping_Ns_per_m, vehicle.stiffness_N_per_m,
                                      vehicle.contact_rows, state.q, state.v, state.a, state.contact_load_N,
                                      external, np.asarray(rail_heights_m, float), scheme.alpha_m, scheme.alpha_f,
                                      scheme.beta, scheme.gamma, scheme.h, vehicle.static_deflection_m,
                                      vehicle.hertz_G_m_per_N23, vehicle.static_wheel_load_N, tolerance_m,
                                      max_iterations)
    if iterations < 0:
        raise RuntimeError(f"vehicle step at t = {state.time_s:.6f} s did not converge")
    return VehicleState(state.time_s + scheme.h, q, v, a, load)


@njit(cache=True)
def _step(m, c, k, rows, q0, v0, a0, contact_load0, external, rail_heights_m, alpha_m, alpha_f, beta, gamma, h,
          static_deflection_m, hertz_G, static_load_N, tolerance_m, max_iterations):
    """One step of ``modelkit.integrators.GeneralizedAlpha`` (its predict, rhs and correct, the same
    formulas) with the contact Newton: q, v, a, the contact load and the iterations (−1: failed).
    Compiled: in numpy the step's dozen small array operations cost ≈ 40 µs of call overhead."""
    c_m, c_c, c_k = (1 - alpha_m) / (beta * h * h), (1 - alpha_f) * gamma / (beta * h), 1 - alpha_f
    d_pred = q0 + h * v0 + (h * h * (0.5 - beta)) * a0
    v_pred = v0 + (h * (1 - gamma)) * a0
    known = (c_k * external + m * (c_m * d_pred - alpha_m * a0) + alpha_f * (contact_load0 + external)
             - alpha_f * (k @ q0) + c @ (c_c * d_pred - c_k * v_pred - alpha_f * v0))
    k_eff = c_c * c + c_k * k
    for i in range(m.shape[0]):
        k_eff[i, i] += c_m * m[i]
    q, load, iterations = _contact_newton(k_eff, known, c_k, rows, d_pred, rail_heights_m, static_deflection_m,
                                          hertz_G, static_load_N, tolerance_m, max_iterations)
    a1 = (q - d_pred) / (beta * h * h)
    return q, v_pred + (gamma * h) * a1, a1, load, iterations


@njit(cache=True, boundscheck=False)
def _contact_newton(k_eff, known, c_k, rows, q_start, rail_heights_m, static_deflection_m, hertz_G, static_load_N,
                    tolerance_m, max_iterations):
    """Newton on K_eff q = known + c_k Bᵀ (P(q) − P₀) (the contact law of ``Vehicle.contact_forces_N``):
    q, the contact load Bᵀ (P − P₀) at q, and the iterations (−1: no convergence). Compiled, in loops
    (17 coordinates, 8 wheels: BLAS and LAPACK calls would cost more than their work)."""
    n, wheels = q_start.shape[0], rows.shape[0]
    q = q_start.copy()
    matrix = np.empty((n, n))
    force, stiffness = np.empty(wheels), np.empty(wheels)
    for iteration in range(1, max_iterations + 1):
        _hertz_at(rows, q, rail_heights_m, static_deflection_m, hertz_G, force, stiffness)
        residual = k_eff @ q - known
        for w in range(wheels):
            excess = c_k * (force[w] - static_load_N)
            for i in range(n):
                residual[i] -= rows[w, i] * excess
        matrix[:, :] = k_eff
        for w in range(wheels):
            for i in range(n):
                if rows[w, i] != 0.0:
                    ri = c_k * stiffness[w] * rows[w, i]
                    for j in range(n):
                        matrix[i, j] += ri * rows[w, j]
        dq = lu_solve(matrix, lu_factor(matrix), residual)
        q -= dq
        if np.abs(dq).max() <= tolerance_m:
            _hertz_at(rows, q, rail_heights_m, static_deflection_m, hertz_G, force, stiffness)
            return q, rows.T @ (force - static_load_N), iteration
    return q, np.zeros_like(q), -1


@njit(cache=True, boundscheck=False)
def _hertz_at(rows, q, rail_heights_m, static_deflection_m, hertz_G, force, stiffness):
    """The Hertz law P = (δ/G)^{3/2} and dP/dδ into ``force`` and ``stiffness`` (8,), compression
    δ = δ₀ + z_rail − B q, 0 for a lifted wheel."""
    for w in range(rows.shape[0]):
        compression = static_deflection_m + rail_heights_m[w]
        for i in range(q.shape[0]):
            compression -= rows[w, i] * q[i]
        pressed = max(compression, 0.0)
        force[w] = (pressed / hertz_G) ** 1.5
        stiffness[w] = 1.5 * np.sqrt(pressed) / hertz_G ** 1.5


@njit(cache=True, boundscheck=False)
def _base_motion(q, v, roof_row, roof_height_m, knee_sign, pose, velocity):
    """``Vehicle.base_motion`` into ``pose`` and ``velocity`` (compiled for ``step_kernel`` too)."""
    pitch = CAR_BODY + 1
    for x, out in ((q, pose), (v, velocity)):
        lift = 0.0
        for i in range(roof_row.shape[0]):
            lift += roof_row[i] * x[i]
        out[0], out[1], out[2] = -knee_sign * roof_height_m * x[pitch], lift, knee_sign * x[pitch]


@njit(cache=True, boundscheck=False)
def _load_on_car_body(pantograph_load, roof_row, roof_height_m, knee_sign, load):
    """``Vehicle.base_load_N`` into ``load`` (17,) (compiled for ``step_kernel`` too)."""
    fx, fz, moment, roll_moment = pantograph_load[0], pantograph_load[1], pantograph_load[2], pantograph_load[3]
    for i in range(roof_row.shape[0]):
        load[i] = fz * roof_row[i]
    load[CAR_BODY + 1] += knee_sign * (moment - roof_height_m * fx)
    load[CAR_BODY + 2] += roll_moment

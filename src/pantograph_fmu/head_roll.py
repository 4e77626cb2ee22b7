"""The head's roll on its left and right springs: one out-of-plane coordinate beside the planar pantograph.

The head suspension (K, C in total) is split over a left and a right spring-damper, K/2 and C/2
each, at y = ±b (``head.suspension_half_spacing_m``; y to the left). The planar chain carries their
sum, the heave; the difference turns the head about the longitudinal axis by the angle φ relative
to the head support (small angles, φ > 0 lifts the left side, as the car body's roll). With the
contact force F (downwards) at the lateral position y of the contact point, a rolling moment M
(about +x, lifting the left side) and the head support rolling with the car body (angle β; the
frame is stiff laterally),

    J φ̈ + C b² φ̇ + K b² φ = −y F + M − J β̈,

J = ``head.roll_inertia_kgm2``. A symmetric head decouples heave and roll to first order, so the
planar chain keeps the total force and this equation the moment. At rest under a force at y the
springs share the contact force by the lever rule, (b + y) / 2b on the left; the contact strip
under the wire is y (φ + β) higher than at the centre. Stepped with the same HHT-α as the chain.

>>> from pantograph_fmu.multibody.pantograph import default_parameters
>>> roll = HeadRoll.from_parameters(default_parameters())
>>> round(roll.natural_frequency_Hz, 3)
3.88
>>> round(roll.static_angle_rad(0.2, 110.0, 0.0) * 1e3, 3)        # 110 N, 0.2 m to the left: left side down
-18.506
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

# the roll's state as one plain array: angle [rad], rate [rad/s], acceleration [rad/s²], load [N m]
ANGLE, RATE, ACCELERATION, LOAD = range(4)


@dataclass(frozen=True)
class HeadRoll:
    inertia_kgm2: float
    stiffness_Nm_per_rad: float     # K b²
    damping_Nms_per_rad: float      # C b²
    half_spacing_m: float

    @classmethod
    def from_parameters(cls, p) -> "HeadRoll":
        b, k = p["head.suspension_half_spacing_m"], p["head.suspension_stiffness_N_per_m"]
        return cls(p["head.roll_inertia_kgm2"], k * b * b, p["head.suspension_damping_Ns_per_m"] * b * b, b)

    @property
    def natural_frequency_Hz(self) -> float:
        return math.sqrt(self.stiffness_Nm_per_rad / self.inertia_kgm2) / (2 * math.pi)

    def load_Nm(self, lateral_position_m: float, contact_force_N: float, rolling_moment_Nm: float,
                base_roll_acceleration_rad_per_s2: float) -> float:
        """The right-hand side −y F + M − J β̈."""
        return roll_load_Nm(self.inertia_kgm2, lateral_position_m, contact_force_N, rolling_moment_Nm,
                            base_roll_acceleration_rad_per_s2)

    def static_angle_rad(self, lateral_position_m: float, contact_force_N: float, rolling_moment_Nm: float) -> float:
        return self.load_Nm(lateral_position_m, contact_force_N, rolling_moment_Nm, 0.0) / self.stiffness_Nm_per_rad

    def at_rest(self, load_Nm: float) -> np.ndarray:
        return np.array([load_Nm / self.stiffness_Nm_per_rad, 0.0, 0.0, load_Nm])


@njit(cache=True)
def roll_load_Nm(inertia_kgm2, lateral_position_m, contact_force_N, rolling_moment_Nm,
                 base_roll_acceleration_rad_per_s2):
    """−y F + M − J β̈ (``HeadRoll.load_Nm``; compiled for ``step_kernel``)."""
    return -lateral_position_m * contact_force_N + rolling_moment_Nm - inertia_kgm2 * base_roll_acceleration_rad_per_s2


@njit(cache=True, inline="always")
def spring_force_change_N(stiffness_Nm_per_rad, damping_Nms_per_rad, half_spacing_m, roll):
    """The change of the right spring-damper's compression force by the roll, (K/2 φ + C/2 φ̇) b, and
    minus that of the left's (their sum is the planar suspension's): their difference's moment about the
    centre balances the roll."""
    return (stiffness_Nm_per_rad * roll[ANGLE] + damping_Nms_per_rad * roll[RATE]) / (2 * half_spacing_m)


@njit(cache=True, inline="always")
def roll_step(inertia_kgm2, damping_Nms_per_rad, stiffness_Nm_per_rad, h, alpha_m, alpha_f, beta, gamma, roll,
              load_Nm, out):
    """The roll (state array) after one step of the generalized-α scheme (h, α_m, α_f, β, γ) under
    ``load_Nm`` at its end (the old load is in ``roll``), into ``out``: ``modelkit.integrators.
    GeneralizedAlpha``'s predict, rhs and correct for one coordinate."""
    m, c, k = inertia_kgm2, damping_Nms_per_rad, stiffness_Nm_per_rad
    d, v, a, old = roll[ANGLE], roll[RATE], roll[ACCELERATION], roll[LOAD]
    am, af = alpha_m, alpha_f
    c_m, c_c, c_k = (1 - am) / (beta * h * h), (1 - af) * gamma / (beta * h), 1 - af
    d_pred, v_pred = d + h * v + h * h * (0.5 - beta) * a, v + h * (1 - gamma) * a
    r = (c_k * load_Nm + m * (c_m * d_pred - am * a) + af * (old - k * d)
         + c * (c_c * d_pred - c_k * v_pred - af * v))
    d1 = r / (c_m * m + c_c * c + c_k * k)
    a1 = (d1 - d_pred) / (beta * h * h)
    out[ANGLE], out[RATE], out[ACCELERATION], out[LOAD] = d1, v_pred + gamma * h * a1, a1, load_Nm

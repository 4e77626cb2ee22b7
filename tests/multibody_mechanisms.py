"""Small mechanisms with closed-form answers, shared by the multibody core tests."""
from __future__ import annotations

import numpy as np

from pantograph_fmu.multibody.model import (
    GRAVITY_M_PER_S2, Body, PointDriver, PointForce, RevoluteJoint, SpringDamper, Torque, compile_system)

ROD_LENGTH_M = 1.0
ROD_MASS_KG = 1.0


def pendulum(angle_rad: float, friction_torque_Nm: float = 0.0, friction_coefficient: float = 0.0,
             pin_radius_m: float = 0.0):
    """A uniform rod pinned at one end at the origin, ``angle_rad`` from hanging straight down."""
    d = ROD_LENGTH_M / 2
    rod = Body("rod", ROD_MASS_KG, ROD_MASS_KG * ROD_LENGTH_M ** 2 / 12,
               (d * np.sin(angle_rad), -d * np.cos(angle_rad)), angle_rad - np.pi / 2)
    pin = RevoluteJoint("pin", None, "rod", (0.0, 0.0), friction_torque_Nm, friction_coefficient, pin_radius_m)
    return compile_system([rod], [pin])


def pendulum_period_s(amplitude_rad: float) -> float:
    """Exact period of the compound pendulum: 4 sqrt(l/g) K(sin²(θ₀/2)), l = J_pivot / (m d)."""
    from scipy.special import ellipk
    d = ROD_LENGTH_M / 2
    equivalent_length_m = (ROD_LENGTH_M ** 2 / 12 + d * d) / d
    return 4 * np.sqrt(equivalent_length_m / GRAVITY_M_PER_S2) * ellipk(np.sin(amplitude_rad / 2) ** 2)


def pendulum_angle_rad(q) -> float:
    """Angle of the rod from hanging straight down."""
    return float(q[2] + np.pi / 2)


# crank-rocker four-bar (Grashof: 0.3 + 0.9 <= 0.8 + 0.7): ground A-D, crank A-B, coupler B-C, rocker D-C
GROUND_M, CRANK_M, COUPLER_M, ROCKER_M = 0.8, 0.3, 0.9, 0.7
LINK_MASS_KG = {"crank": 1.0, "coupler": 2.0, "rocker": 1.5}


def four_bar_angles(crank_rad: float):
    """(coupler, rocker) angles for a crank angle, by intersecting two circles (C above the ground line)."""
    b = CRANK_M * np.array([np.cos(crank_rad), np.sin(crank_rad)])
    d = np.array([GROUND_M, 0.0])
    bd = d - b
    dist = np.linalg.norm(bd)
    along = (COUPLER_M ** 2 - ROCKER_M ** 2 + dist ** 2) / (2 * dist)
    across = np.sqrt(COUPLER_M ** 2 - along ** 2)
    e = bd / dist
    c = b + along * e + across * np.array([-e[1], e[0]])
    return np.arctan2(*(c - b)[::-1]), np.arctan2(*(c - d)[::-1])


def four_bar_points(crank_rad: float):
    coupler, rocker = four_bar_angles(crank_rad)
    a, d = np.zeros(2), np.array([GROUND_M, 0.0])
    b = CRANK_M * np.array([np.cos(crank_rad), np.sin(crank_rad)])
    c = d + ROCKER_M * np.array([np.cos(rocker), np.sin(rocker)])
    return a, b, c, d, coupler, rocker


def four_bar(crank_rad: float, spring_stiffness_N_per_m: float = 0.0, with_driver: bool = False):
    """The four-bar as uniform bars; optionally a spring from (0.4, −0.5) to the coupler's middle
    (free length 0.3 m), a torque input on the crank, a vertical force input and a vertical driver
    at the coupler's middle."""
    a, b, c, d, coupler, rocker = four_bar_points(crank_rad)
    links = {"crank": (a, b, CRANK_M, crank_rad), "coupler": (b, c, COUPLER_M, coupler),
             "rocker": (d, c, ROCKER_M, rocker)}
    bodies = [Body(name, LINK_MASS_KG[name], LINK_MASS_KG[name] * length ** 2 / 12, tuple((p + r) / 2), angle)
              for name, (p, r, length, angle) in links.items()]
    joints = [RevoluteJoint("A", None, "crank", tuple(a)), RevoluteJoint("B", "crank", "coupler", tuple(b)),
              RevoluteJoint("C", "coupler", "rocker", tuple(c)), RevoluteJoint("D", None, "rocker", tuple(d))]
    middle = tuple((b + c) / 2)
    if with_driver:
        joints.append(PointDriver("hold", "coupler", middle, (0.0, 1.0)))
    springs = [SpringDamper("spring", None, (0.4, -0.5), "coupler", middle, spring_stiffness_N_per_m,
                            free_length_m=0.3)] if spring_stiffness_N_per_m else []
    inputs = [PointForce("push", "coupler", middle, (0.0, 1.0)), Torque("drive", None, "crank")]
    return compile_system(bodies, joints, springs, inputs)


def four_bar_potential_J(crank_rad: float, torque_Nm: float, spring_stiffness_N_per_m: float) -> float:
    """Gravity, spring and drive potential of the four-bar as a function of the crank angle alone."""
    a, b, c, d, _, _ = four_bar_points(crank_rad)
    middle = (b + c) / 2
    heights = {"crank": (a + b)[1] / 2, "coupler": middle[1], "rocker": (d + c)[1] / 2}
    gravity = sum(GRAVITY_M_PER_S2 * LINK_MASS_KG[k] * z for k, z in heights.items())
    stretch = np.linalg.norm(middle - np.array([0.4, -0.5])) - 0.3
    return gravity + 0.5 * spring_stiffness_N_per_m * stretch ** 2 - torque_Nm * crank_rad

"""The 160 km/h single-arm pantograph as data on the planar multibody core.

Kinematic chain (x forward, z up; parameter file ``multibody_parameters.toml``)::

    base frame ── A ── lower arm ── B (knee) ── upper arm ── E ── head support ═ head (prismatic, springs)
         └──── D ── lower guide rod ── C (knee lever of the upper arm)
    lower arm ── F ── upper guide rod ── G (lever of the head support)

A-B-C-D is the four-bar that raises the upper arm as the lower arm turns (the head
moves near vertically); B-E-G-F keeps the head support level. The head slides
vertically on the head support on a left and a right spring-damper (in the plane
they act in parallel; the head's roll on them is out of plane: ``head_roll.py``). The pneumatic
drive is a torque at A, computed so that the static contact force at the nominal
working height is ``drive.static_contact_force_N``, with a slope (a torsion spring
at A, zero at the nominal angle) computed so that the static force falls by
``drive.quasi_static_stiffness_N_per_m`` per metre of rise there.

>>> pantograph = build(default_parameters())
>>> round(pantograph.drive_torque_Nm, 1) > 0, pantograph.system.coordinate_count, pantograph.system.constraint_count
(True, 18, 16)
>>> round(working_height_m(pantograph, pantograph.system.reference_q), 9)
1.7
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from modelkit.parameters import ParameterSet
from pantograph_fmu.multibody.integrator import static_equilibrium
from pantograph_fmu.multibody.loads import LOADED_BODIES
from pantograph_fmu.multibody.model import (
    GRAVITY_M_PER_S2, Body, PointDriver, PointForce, PrismaticJoint, RevoluteJoint, SpringDamper, System, Torque, TorsionSpring, applied_force,
    compile_system, constraint_jacobian, point_positions)

PARAMETER_FILE = Path(__file__).resolve().parent.parent / "multibody_parameters.toml"

# revolute joints by name: (body a, body b, the friction parameter's key)
JOINTS = {
    "lower_arm_pivot": (None, "lower_arm"),
    "knee": ("lower_arm", "upper_arm"),
    "knee_lever": ("upper_arm", "lower_guide_rod"),
    "guide_rod_pivot": (None, "lower_guide_rod"),
    "head_pivot": ("upper_arm", "head_support"),
    "upper_rod_lower": ("lower_arm", "upper_guide_rod"),
    "upper_rod_head": ("head_support", "upper_guide_rod"),
}


def default_parameters() -> ParameterSet:
    return ParameterSet.from_file(PARAMETER_FILE)


def _direction(angle_rad: float) -> np.ndarray:
    return np.array([np.cos(angle_rad), np.sin(angle_rad)])


def _rotated(angle_rad: float, v) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def _circles(centre_a, radius_a, centre_b, radius_b, closing: str):
    """Both intersections of two circles; ValueError naming ``closing`` if they do not meet."""
    d = np.asarray(centre_b) - np.asarray(centre_a)
    dist = float(np.linalg.norm(d))
    along = (radius_a ** 2 - radius_b ** 2 + dist ** 2) / (2 * dist)
    if radius_a ** 2 - along ** 2 < 0:
        raise ValueError(f"the linkage cannot close: {closing} does not reach (distance {dist:.4f} m)")
    across = np.sqrt(radius_a ** 2 - along ** 2)
    e = d / dist
    normal = np.array([-e[1], e[0]])
    return centre_a + along * e + across * normal, centre_a + along * e - across * normal


def _closest_angle(candidates, target_rad: float) -> float:
    return min(candidates, key=lambda a: abs((a - target_rad + np.pi) % (2 * np.pi) - np.pi))


def configuration(p: ParameterSet, lower_arm_angle_rad: float) -> dict:
    """Joint points, body angles and centres of mass for a lower-arm angle (closed form).

    >>> c = configuration(default_parameters(), np.radians(20.0))
    >>> round(float(np.degrees(c["angle"]["upper_arm"])), 2), round(float(np.degrees(c["angle"]["head"])), 3)
    (161.12, -0.0)
    """
    a = np.array([0.0, p["base.pivot_height_m"]])
    d = a + np.array([p["base.guide_rod_pivot_x_m"], p["base.guide_rod_pivot_z_m"]])
    phi1 = float(lower_arm_angle_rad)
    b = a + p["lower_arm.length_m"] * _direction(phi1)
    lever_angle = np.radians(p["upper_arm.knee_lever_angle_deg"])
    # the lever B->C points along E->B turned by the lever angle; pick the branch nearest the design
    candidates = [np.arctan2(*(c - b)[::-1]) - np.pi - lever_angle
                  for c in _circles(b, p["upper_arm.knee_lever_m"], d, p["lower_guide_rod.length_m"],
                                    "lower_guide_rod.length_m")]
    reference = np.radians(p["upper_arm.reference_angle_deg"])
    theta2 = reference + (_closest_angle(candidates, reference) - reference + np.pi) % (2 * np.pi) - np.pi
    c = b + p["upper_arm.knee_lever_m"] * _direction(theta2 + np.pi + lever_angle)
    e = b + p["upper_arm.length_m"] * _direction(theta2)
    f = b + _rotated(phi1, (p["upper_guide_rod.lower_point_x_m"], p["upper_guide_rod.lower_point_z_m"]))
    g_local = np.array([p["upper_guide_rod.head_point_x_m"], p["upper_guide_rod.head_point_z_m"]])
    candidates = [np.arctan2(*(g - e)[::-1]) - np.arctan2(g_local[1], g_local[0])
                  for g in _circles(e, float(np.linalg.norm(g_local)), f, p["upper_guide_rod.length_m"],
                                    "upper_guide_rod.length_m")]
    theta5 = _closest_angle(candidates, 0.0)
    theta5 = (theta5 + np.pi) % (2 * np.pi) - np.pi
    g = e + _rotated(theta5, g_local)
    points = {"lower_arm_pivot": a, "knee": b, "knee_lever": c, "guide_rod_pivot": d, "head_pivot": e,
              "upper_rod_lower": f, "upper_rod_head": g,
              "head_centre": e + _rotated(theta5, (0.0, p["head.centre_height_m"])),
              "contact": e + _rotated(theta5, (0.0, p["head.contact_height_m"]))}
    angle = {"lower_arm": phi1, "upper_arm": theta2, "lower_guide_rod": float(np.arctan2(*(c - d)[::-1])),
             "upper_guide_rod": float(np.arctan2(*(g - f)[::-1])), "head_support": theta5, "head": theta5}
    centre = {"lower_arm": a + p["lower_arm.centre_fraction"] * (b - a),
              "upper_arm": b + p["upper_arm.centre_fraction"] * (e - b),
              "lower_guide_rod": (c + d) / 2, "upper_guide_rod": (f + g) / 2,
              "head_support": e + _rotated(theta5, (0.0, p["head_support.centre_height_m"])),
              "head": points["head_centre"]}
    return {"points": points, "angle": angle, "centre": centre}


def lower_arm_angle_for_height(p: ParameterSet, working_height_m: float) -> float:
    """The lower-arm angle [rad] at which the contact strip is ``working_height_m`` above the base.

    The linkage is followed from a lower-arm angle of 0.5° upwards while it closes
    and the head rises (beyond, the four-bars pass dead points); the height must
    lie on that stretch.
    """
    angles, heights = [], []
    for phi in np.radians(np.arange(0.5, 80.0, 0.5)):
        try:
            height = configuration(p, phi)["points"]["contact"][1]
        except ValueError as err:
            if not heights:
                raise ValueError(f"working height {working_height_m} m cannot be reached: {err}") from None
            break
        if heights and height <= heights[-1]:
            break
        angles.append(phi)
        heights.append(height)
    if not heights[0] <= working_height_m <= heights[-1]:
        raise ValueError(
            f"working height {working_height_m} m cannot be reached: the linkage reaches "
            f"{heights[0]:.3f}-{heights[-1]:.3f} m (check lower_arm.length_m, upper_arm.length_m, "
            f"base.pivot_height_m and the guide rods)")
    i = int(np.searchsorted(heights, working_height_m))
    if heights[i] == working_height_m:
        return float(angles[i])
    return brentq(lambda phi: configuration(p, phi)["points"]["contact"][1] - working_height_m,
                  angles[i - 1], angles[i], xtol=1e-15)


def describe(p: ParameterSet, lower_arm_angle_rad: float, held_by_wire: bool = False,
             drive_slope_Nm_per_rad: float = 0.0, nominal_lower_arm_angle_rad: float | None = None):
    """(bodies, joints, springs, inputs) of the pantograph in the configuration of ``lower_arm_angle_rad``.

    The drive's torque falls by ``drive_slope_Nm_per_rad`` per radian of lower-arm
    rise above ``nominal_lower_arm_angle_rad`` (default: the configuration's angle).
    ``held_by_wire`` adds a vertical driver at the contact strip (a rigid wire; its
    multiplier is the contact force) for static characteristics and slow sweeps.
    """
    config = configuration(p, lower_arm_angle_rad)
    pts, angle, centre = config["points"], config["angle"], config["centre"]
    bodies = [Body(name, p[f"{name}.mass_kg"], p[f"{name}.inertia_kgm2"], tuple(centre[name]), angle[name])
              for name in ("lower_arm", "upper_arm", "lower_guide_rod", "upper_guide_rod", "head_support", "head")]
    friction = p["friction.pin_friction_coefficient"]
    joints = [RevoluteJoint(name, body_a, body_b, tuple(pts[name]), friction_torque_Nm=p[f"friction.{name}_Nm"],
                            friction_coefficient=friction, pin_radius_m=p["friction.pin_radius_m"])
              for name, (body_a, body_b) in JOINTS.items()]
    up = _rotated(angle["head_support"], (0.0, 1.0))
    joints.append(PrismaticJoint("head_guide", "head_support", "head", tuple(pts["head_centre"]), tuple(up)))
    if held_by_wire:
        joints.append(PointDriver("wire", "head", tuple(pts["contact"]), (0.0, 1.0)))
    # the springs are at their static length under the nominal contact force and the head's weight
    # (both vertical; the guide is tilted by the head support's pitch)
    stiffness, damping = p["head.suspension_stiffness_N_per_m"], p["head.suspension_damping_Ns_per_m"]
    static_load_N = (p["drive.static_contact_force_N"] + p["head.mass_kg"] * GRAVITY_M_PER_S2) * np.cos(
        angle["head_support"])
    length_m = p["head.centre_height_m"]
    springs = [SpringDamper(f"suspension_{side}", "head_support", tuple(pts["head_pivot"]), "head",
                            tuple(pts["head_centre"]), stiffness / 2, damping / 2,
                            free_length_m=length_m + static_load_N / stiffness) for side in ("left", "right")]
    nominal = lower_arm_angle_rad if nominal_lower_arm_angle_rad is None else nominal_lower_arm_angle_rad
    springs.append(TorsionSpring("drive_slope", None, "lower_arm", drive_slope_Nm_per_rad, nominal))
    inputs = [PointForce("contact_force_N", "head", tuple(pts["contact"]), (0.0, -1.0))]
    for body in LOADED_BODIES:
        inputs += [PointForce(f"{body}_force_x_N", body, tuple(centre[body]), (1.0, 0.0)),
                   PointForce(f"{body}_force_z_N", body, tuple(centre[body]), (0.0, 1.0))]
    # the electromagnetic FMU's loads: on the head, and the frame's as a vertical force at the head support
    # (the upper arm's head pivot E) doing the same virtual work
    inputs += [PointForce("head_electromagnetic_force_N", "head", tuple(centre["head"]), (0.0, 1.0)),
               PointForce("frame_electromagnetic_force_N", "upper_arm", tuple(pts["head_pivot"]), (0.0, 1.0))]
    inputs.append(Torque("drive_torque_Nm", None, "lower_arm"))
    inputs += [Torque(f"{body}_moment_Nm", None, body) for body in LOADED_BODIES]
    return bodies, joints, springs, inputs


@dataclass(frozen=True)
class Pantograph:
    """The compiled pantograph at its nominal working height, with its drive torque."""

    parameters: ParameterSet
    system: System              # contact force as an input
    held_system: System         # the same, with the contact strip held by a rigid wire (a driver)
    drive_torque_Nm: float      # at the nominal height
    drive_slope_Nm_per_rad: float
    friction: bool

    def inputs(self, contact_force_N: float = 0.0, **external: float) -> np.ndarray:
        """The input vector: contact force, the drive torque and any external force (by input name)."""
        u = np.zeros(len(self.system.input_names))
        u[self.system.input_index("contact_force_N")] = contact_force_N
        u[self.system.input_index("drive_torque_Nm")] = self.drive_torque_Nm
        for name, value in external.items():
            u[self.system.input_index(name)] = value
        return u


def _check_parameters(p: ParameterSet) -> None:
    low, high, nominal = p["working_range.lowest_m"], p["working_range.highest_m"], p["drive.nominal_working_height_m"]
    if not low < high:
        raise ValueError(f"working_range.lowest_m ({low}) must be below working_range.highest_m ({high})")
    if not low <= nominal <= high:
        raise ValueError(f"drive.nominal_working_height_m ({nominal}) must lie in the working range {low}-{high} m")
    for height in (low, high):
        lower_arm_angle_for_height(p, height)


def build(p: ParameterSet) -> Pantograph:
    """Compile the pantograph at ``drive.nominal_working_height_m`` and compute its drive.

    The drive torque T makes the nominal configuration, with the springs at their
    static length, a static equilibrium under the static contact force: the
    generalized forces f + T e_T lie in the span of Φ_qᵀ (solved by least squares;
    the head's own balance holds by the springs' free length). By virtual work,
    F W′ = T(φ) − Σ m g z_i′ (′ = d/dφ, φ the lower-arm angle), so a torque slope
    −k adds −k / W′² to dF/dW: k is set from the slope of the constant-torque
    characteristic (two static solves) to give dF/dW = −quasi_static_stiffness.
    """
    _check_parameters(p)
    phi = lower_arm_angle_for_height(p, p["drive.nominal_working_height_m"])
    system = compile_system(*describe(p, phi))
    q = system.reference_q
    zero_v = np.zeros(system.coordinate_count)
    u = np.zeros(len(system.input_names))
    u[system.input_index("contact_force_N")] = p["drive.static_contact_force_N"]
    f = applied_force(system, q, zero_v, u)
    u_torque = np.zeros_like(u)
    u_torque[system.input_index("drive_torque_Nm")] = 1.0
    e_torque = applied_force(system, q, zero_v, u_torque) - applied_force(system, q, zero_v, np.zeros_like(u))
    a = np.column_stack([constraint_jacobian(system, q).T, -e_torque])
    x, *_ = np.linalg.lstsq(a, f, rcond=None)
    imbalance = np.abs(a @ x - f).max()
    if imbalance > 1e-6:
        raise ValueError(f"no drive torque balances the nominal configuration (residual {imbalance:.2e} N)")
    constant_torque = Pantograph(p, system, compile_system(*describe(p, phi, held_by_wire=True)), float(x[-1]),
                                 0.0, bool(p["friction.enabled"]))
    step_m = 1e-3
    height = p["drive.nominal_working_height_m"]
    force, _ = static_characteristic(constant_torque, [height - step_m, height + step_m])
    eps = 1e-6
    lever = (configuration(p, phi + eps)["points"]["contact"][1]
             - configuration(p, phi - eps)["points"]["contact"][1]) / (2 * eps)
    slope = ((force[1] - force[0]) / (2 * step_m) + p["drive.quasi_static_stiffness_N_per_m"]) * lever ** 2
    return Pantograph(p, compile_system(*describe(p, phi, drive_slope_Nm_per_rad=slope)),
                      compile_system(*describe(p, phi, held_by_wire=True, drive_slope_Nm_per_rad=slope)),
                      float(x[-1]), float(slope), bool(p["friction.enabled"]))


def working_height_m(pantograph: Pantograph, q: np.ndarray) -> float:
    """Height of the contact strip above the base's mounting plane [m]."""
    s = pantograph.system
    index = s.input_index("contact_force_N")
    positions, _ = point_positions(s, q, s.force_body[index:index + 1], s.force_s[index:index + 1])
    return float(positions[0, 1])


def head_pitch_rad(pantograph: Pantograph, q: np.ndarray) -> float:
    """Pitch angle of the head (0 when level) [rad]."""
    return float(q[3 * pantograph.system.body("head") + 2])


def joint_angles_rad(p: ParameterSet, lower_arm_angle_rad: float) -> np.ndarray:
    """Relative angle θ_b − θ_a of each revolute joint (order of ``JOINTS``) in the closed-form configuration."""
    angle = configuration(p, lower_arm_angle_rad)["angle"]
    return np.array([angle[b] - (0.0 if a is None else angle[a]) for a, b in JOINTS.values()])


def joint_rates_per_m(p: ParameterSet, working_height_m: float) -> np.ndarray:
    """d(joint angle)/d(working height) [rad/m] of each revolute joint, head suspension frozen."""
    phi = lower_arm_angle_for_height(p, working_height_m)
    eps = 1e-6
    d_angles = (joint_angles_rad(p, phi + eps) - joint_angles_rad(p, phi - eps)) / (2 * eps)
    d_height = (configuration(p, phi + eps)["points"]["contact"][1]
                - configuration(p, phi - eps)["points"]["contact"][1]) / (2 * eps)
    return d_angles / d_height


def static_characteristic(pantograph: Pantograph, heights_m, inputs: np.ndarray | None = None,
                          friction_widths: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Frictionless static contact force [N] at each working height, and the friction half-width [N].

    ``inputs``: the pantograph's input vector (external loads; its contact force is ignored, the
    wire's multiplier takes its place); default the drive alone, ``pantograph.inputs(0.0)``.
    ``friction_widths`` false: the half-widths are not computed (zeros; they cost a root search of the
    linkage per height).

    The force is the multiplier of a rigid wire holding the contact strip (static
    equilibrium, solved from height to height). By virtual work, joint friction
    shifts it by ± Σ τ_max,k |dψ_k/dW| (raising: lower; lowering: higher), with the
    joints' friction limits at the static reactions; the half-width is that sum (0
    with friction off).

    >>> force, half_width = static_characteristic(build(default_parameters()), [1.7])
    >>> round(float(force[0]), 6)
    110.0
    """
    held, p = pantograph.held_system, pantograph.parameters
    q = held.reference_q
    u = pantograph.inputs(0.0) if inputs is None else np.array(inputs, dtype=float)
    u[held.input_index("contact_force_N")] = 0.0
    forces, half_widths = [], []
    for height in heights_m:
        q, lam = static_equilibrium(held, q, u, np.array([height]))
        forces.append(lam[-1])
        reaction = np.hypot(lam[0:2 * len(JOINTS):2], lam[1:2 * len(JOINTS):2])
        limit = held.rev_friction_Nm + held.rev_friction_m * reaction
        half_widths.append(float(limit @ np.abs(joint_rates_per_m(p, height)))
                           if pantograph.friction and friction_widths else 0.0)
    return np.array(forces), np.array(half_widths)

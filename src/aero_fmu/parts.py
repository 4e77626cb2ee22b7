"""The air loads on the pantograph's parts: ½ρv²·C·A per part, at its centre of mass, with a pitching moment.

Each part's load is a force at its centre of pressure, carried to the centre of mass of the body
that takes it (the head, the upper arm, the lower arm: the pantograph-vehicle FMU's external-load
inputs) as the same force plus the moment of the offset, M = (r_p − r_c) × F (x towards z positive).

- **Head** (strips, horns, suspension boxes, head support): drag q·C_D·A along the flow, lift
  q·C_L·A up in both directions of travel, a pitching moment q·C_M·A·l (leading side up positive),
  at the strips' mid-height.
- **Arms and guide rods**: circular cylinders, joint to joint, at any angle to the flow (the
  independence principle): with u the flow's direction and e the axis, the normal force
  q·C_N·d·L·|u_n|·u_n with u_n = u − (u·e)e (|u_n| = sin α), and the axial friction
  q·C_A·d·L·|u·e|·(u·e)e, at mid-length. Each guide rod is carried by the arm beside it.

The flow runs towards −x with the knee leading (the pantograph's x is the direction of travel)
and towards +x with the knee trailing. By hand for the head at 40 m/s (q = ½·1.225·40² = 980 Pa):

>>> from aero_fmu.parameters import default_parameters
>>> from pantograph_fmu.multibody.pantograph import default_parameters as multibody_parameters
>>> loads = part_loads(default_parameters(), multibody_parameters(), 1.7, 40.0, knee_leading=True)
>>> round(loads["head_force_z_N"], 6), round(loads["head_force_x_N"], 6)    # 980·0.1·0.2, −980·1.2·0.2
(19.6, -235.2)
"""
from __future__ import annotations

import numpy as np

LOADS = ("head_force_x_N", "head_force_z_N", "head_moment_Nm", "upper_arm_force_x_N", "upper_arm_force_z_N",
         "upper_arm_moment_Nm", "lower_arm_force_x_N", "lower_arm_force_z_N", "lower_arm_moment_Nm")
# the cylinders: (part, its joints from, to, the body that carries it)
TUBES = (("lower_arm", "lower_arm_pivot", "knee", "lower_arm"), ("upper_arm", "knee", "head_pivot", "upper_arm"),
         ("lower_guide_rod", "guide_rod_pivot", "knee_lever", "lower_arm"),
         ("upper_guide_rod", "upper_rod_lower", "upper_rod_head", "upper_arm"))


def flow_direction(knee_leading: bool) -> np.ndarray:
    """The air's direction relative to the pantograph (a unit vector in x-z)."""
    return np.array([-1.0 if knee_leading else 1.0, 0.0])


def dynamic_pressure_Pa(density_kg_per_m3: float, air_speed_m_per_s: float) -> float:
    """½ρv²: ``dynamic_pressure_Pa(1.225, 40.0)`` is 980 Pa (to rounding)."""
    return 0.5 * density_kg_per_m3 * air_speed_m_per_s ** 2


def cylinder_force(p, diameter_m: float, start, end, flow, q_Pa: float, normal_factor: float = 1.0) -> np.ndarray:
    """The force [N] on a cylinder from ``start`` to ``end`` in the flow ``flow`` (unit) at dynamic pressure ``q_Pa``.

    >>> from aero_fmu.parameters import default_parameters
    >>> across = cylinder_force(default_parameters(), 0.1, (0.0, 0.0), (0.0, 1.0), (-1.0, 0.0), 1000.0)
    >>> [round(float(f), 9) for f in across]     # vertical tube, flow along -x: 1000·1.1·0.1·1 along -x
    [-110.0, 0.0]
    """
    start, end, flow = np.asarray(start, float), np.asarray(end, float), np.asarray(flow, float)
    length = float(np.linalg.norm(end - start))
    axis = (end - start) / length
    along = float(flow @ axis)
    normal = flow - along * axis
    area = diameter_m * length
    return q_Pa * area * (normal_factor * p["tubes.normal_force_coefficient"] * np.linalg.norm(normal) * normal
                          + p["tubes.axial_force_coefficient"] * abs(along) * along * axis)


def _moment(offset, force) -> float:
    """(r × F) about the lateral axis, x towards z positive."""
    return float(offset[0] * force[1] - offset[1] * force[0])


def configuration_at(multibody, working_height_m: float) -> dict:
    """The closed-form configuration of the multibody pantograph with its contact strip at ``working_height_m``."""
    # imported here: only building a table needs the multibody pantograph (the FMU carries aero_fmu alone)
    from pantograph_fmu.multibody.pantograph import configuration, lower_arm_angle_for_height

    return configuration(multibody, lower_arm_angle_for_height(multibody, working_height_m))


def part_loads(p, multibody, working_height_m: float, air_speed_m_per_s: float, knee_leading: bool,
               head_lift_factor: float = 1.0, all_lift_factor: float = 1.0, config: dict | None = None) -> dict:
    """The nine loads (``LOADS``) at the air density ``air.reference_density_kg_per_m3``.

    ``head_lift_factor`` scales the head's lift coefficient, ``all_lift_factor`` every lift coefficient
    and the tubes' normal-force coefficient (the calibration's two kinds of free factor);
    ``config`` is the configuration at ``working_height_m`` if already known."""
    config = configuration_at(multibody, working_height_m) if config is None else config
    points, centre, angle = config["points"], config["centre"], config["angle"]
    q = dynamic_pressure_Pa(p["air.reference_density_kg_per_m3"], air_speed_m_per_s)
    flow = flow_direction(knee_leading)
    loads = dict.fromkeys(LOADS, 0.0)

    area = p["head.frontal_area_m2"]
    head_force = q * area * np.array([p["head.drag_coefficient"] * flow[0],
                                      p["head.lift_coefficient"] * head_lift_factor * all_lift_factor])
    pressure_height = multibody["head.contact_height_m"] - p["head.pressure_centre_below_strip_top_m"]
    pitch = angle["head"]
    offset = (pressure_height - multibody["head.centre_height_m"]) * np.array([-np.sin(pitch), np.cos(pitch)])
    # nose up: the leading side (+x with the knee leading) rises
    own_moment = q * area * p["head.moment_length_m"] * p["head.moment_coefficient"] * -flow[0]
    loads.update(head_force_x_N=float(head_force[0]), head_force_z_N=float(head_force[1]),
                 head_moment_Nm=float(own_moment) + _moment(offset, head_force))

    for part, start, end, body in TUBES:
        if part.endswith("guide_rod") and not p["guide_rods.included"]:
            continue
        force = cylinder_force(p, p[f"{part}.diameter_m"], points[start], points[end], flow, q, all_lift_factor)
        offset = (points[start] + points[end]) / 2 - centre[body]
        loads[f"{body}_force_x_N"] += float(force[0])
        loads[f"{body}_force_z_N"] += float(force[1])
        loads[f"{body}_moment_Nm"] += _moment(offset, force)
    return loads

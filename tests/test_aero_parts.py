"""The aerodynamic part model (aero_fmu.parts): ½ρv²CA by hand, the v² law, both directions of travel, and how
the loads enter the multibody pantograph's static contact force (virtual work, the moments of the offsets)."""
from __future__ import annotations

import numpy as np
import pytest

from aero_fmu.calibration import StaticContact
from aero_fmu.parameters import default_parameters
from aero_fmu.parts import LOADS, cylinder_force, dynamic_pressure_Pa, part_loads
from pantograph_fmu.multibody.pantograph import configuration, lower_arm_angle_for_height
from pantograph_fmu.multibody.pantograph import default_parameters as multibody_parameters

V = 160 / 3.6


@pytest.fixture(scope="module")
def p():
    return default_parameters()


@pytest.fixture(scope="module")
def multibody():
    return multibody_parameters()


def test_head_lift_and_drag_are_half_rho_v2_c_a_by_hand(p, multibody):
    loads = part_loads(p, multibody, 1.7, V, knee_leading=True)
    q = 0.5 * 1.225 * V ** 2                              # 1209.9 Pa
    assert q == pytest.approx(1209.8765, rel=1e-6)
    assert loads["head_force_z_N"] == pytest.approx(q * 0.1 * 0.2, rel=1e-12)       # C_L A
    assert loads["head_force_x_N"] == pytest.approx(-q * 1.2 * 0.2, rel=1e-12)      # C_D A, along the flow (-x)
    # the drag acts 0.02 m above the head's centre of mass (strip top 0.25 m, 0.03 m below it, centre 0.20 m):
    # M = -r_z F_x (x towards z), the head level to 1e-3 rad
    assert loads["head_moment_Nm"] == pytest.approx(0.02 * q * 1.2 * 0.2, rel=2e-3)


def test_lower_arm_cross_flow_by_hand(p, multibody):
    """The lower arm alone (guide rods off): q C_N d L sin²θ, with the flow along -x and the arm at θ."""
    bare = p.with_overrides({"guide_rods.included": False, "tubes.axial_force_coefficient": 0.0})
    loads = part_loads(bare, multibody, 1.7, V, knee_leading=True)
    theta = lower_arm_angle_for_height(multibody, 1.7)                     # 18.9°
    q, d, length = dynamic_pressure_Pa(1.225, V), 0.09, 1.65
    normal = q * 1.1 * d * length * np.sin(theta) ** 2                     # |u_n| u_n, |u_n| = sin θ
    assert loads["lower_arm_force_z_N"] == pytest.approx(normal * np.cos(theta), rel=1e-12)   # lift
    assert loads["lower_arm_force_x_N"] == pytest.approx(-normal * np.sin(theta), rel=1e-12)  # drag
    assert loads["lower_arm_moment_Nm"] == pytest.approx(0.0, abs=1e-12)   # centre of mass at mid-length


def test_a_tube_along_the_flow_has_friction_only(p):
    force = cylinder_force(p, 0.05, (0.0, 0.0), (-2.0, 0.0), (-1.0, 0.0), 1000.0)
    assert force == pytest.approx([-1000.0 * 0.02 * 0.05 * 2.0, 0.0], abs=1e-12)


@pytest.mark.parametrize("knee_leading", [True, False])
def test_loads_scale_with_v_squared(p, multibody, knee_leading):
    slow, fast = (np.array([part_loads(p, multibody, 1.5, v, knee_leading)[n] for n in LOADS]) for v in (20.0, 60.0))
    assert np.allclose(fast, 9.0 * slow, rtol=1e-12, atol=1e-12)
    assert not np.allclose(slow, 0.0)


def test_both_directions_of_travel(p, multibody):
    """Reversing the flow reverses every tube's force and moment and the head's drag; the head's lift stays."""
    leading, trailing = (part_loads(p, multibody, 1.7, V, k) for k in (True, False))
    for name in LOADS:
        if name.startswith(("upper_arm", "lower_arm")) or name == "head_force_x_N":
            assert trailing[name] == pytest.approx(-leading[name], rel=1e-12), name
    assert trailing["head_force_z_N"] == leading["head_force_z_N"] > 0
    # with the knee leading the lower arm is lifted and the upper arm (pointing back up) pressed down
    assert leading["lower_arm_force_z_N"] > 0 > leading["upper_arm_force_z_N"]


def test_the_arms_angles_change_their_loads_with_the_working_height(p, multibody):
    low, high = (part_loads(p, multibody, h, V, True) for h in (1.0, 2.4))
    assert high["lower_arm_force_z_N"] > 2 * low["lower_arm_force_z_N"] > 0   # the arm rises into the flow
    assert high["head_force_z_N"] == pytest.approx(low["head_force_z_N"], rel=1e-12)


@pytest.fixture(scope="module")
def contact(multibody):
    return StaticContact(multibody)


@pytest.fixture(scope="module")
def stiff_head(multibody):
    """The pantograph with a near rigid head suspension: its frame does not move when the contact force changes."""
    return StaticContact(multibody.with_overrides({"head.suspension_stiffness_N_per_m": 3.93e7}))


def _virtual_work_per_height(multibody, loads, height_m):
    """Σ (F·dr + M dθ) / dW over the three bodies along the mechanism at ``height_m``."""
    phi, eps = lower_arm_angle_for_height(multibody, height_m), 1e-6
    up, down = configuration(multibody, phi + eps), configuration(multibody, phi - eps)
    d_height = up["points"]["contact"][1] - down["points"]["contact"][1]
    work = 0.0
    for body in ("head", "upper_arm", "lower_arm"):
        dr = up["centre"][body] - down["centre"][body]
        work += (loads.get(f"{body}_force_x_N", 0.0) * dr[0] + loads.get(f"{body}_force_z_N", 0.0) * dr[1]
                 + loads.get(f"{body}_moment_Nm", 0.0) * (up["angle"][body] - down["angle"][body]))
    return work / d_height


@pytest.mark.parametrize("knee_leading", [True, False])
def test_the_static_force_rises_by_the_loads_virtual_work(p, multibody, stiff_head, knee_leading):
    loads = part_loads(p, multibody, stiff_head.height_m, V, knee_leading)
    rise = stiff_head.force_N(loads) - stiff_head.force_N({})
    assert rise == pytest.approx(_virtual_work_per_height(multibody, loads, stiff_head.height_m), rel=1e-5)
    assert abs(rise) > 5.0


def test_the_head_suspension_lets_the_frame_give_way(p, multibody, contact):
    """With the real suspension (k_s = 3930 N/m) the frame moves by ΔF/k_s against its quasi-static stiffness
    k_qs = 50 N/m: a moment on an arm raises the force by its virtual work over 1 + k_qs/k_s (1.3 % less);
    the full air load (the head's lift unloads the springs too) within 1.5 % of its virtual work."""
    moment = {"lower_arm_moment_Nm": 10.0}
    rise = contact.force_N(moment) - contact.force_N({})
    virtual = _virtual_work_per_height(multibody, moment, contact.height_m)
    assert rise == pytest.approx(virtual / (1 + 50.0 / 3930.0), rel=3e-4)
    assert abs(rise - virtual) > 1e-2 * abs(virtual)
    loads = part_loads(p, multibody, contact.height_m, V, True)
    assert contact.force_N(loads) - contact.force_N({}) == pytest.approx(
        _virtual_work_per_height(multibody, loads, contact.height_m), rel=0.015)


@pytest.mark.parametrize("body", ["upper_arm", "lower_arm", "head"])
def test_a_moment_alone_enters_through_the_bodys_rotation(multibody, stiff_head, body):
    """A pure moment M on a body changes the static force by M dθ/dW: the upper arm's angle falls as the head
    rises (negative), the lower arm's rises (positive), the level head's hardly turns."""
    moment = {f"{body}_moment_Nm": 10.0}
    rise = stiff_head.force_N(moment) - stiff_head.force_N({})
    assert rise == pytest.approx(_virtual_work_per_height(multibody, moment, 1.7), rel=1e-4, abs=1e-6)
    assert {"upper_arm": rise < -1.0, "lower_arm": rise > 1.0, "head": 0 < rise < 0.2}[body]


def test_moving_a_centre_of_mass_moves_the_moment_not_the_static_force(p, multibody, contact):
    """The loads are carried to the centres of mass with the moment of the offset: a body's centre of mass
    elsewhere gives other loads but the same virtual work, so the same static force (gravity aside)."""
    shifted_multibody = multibody.with_overrides({"upper_arm.centre_fraction": 0.3})
    shifted = StaticContact(shifted_multibody)
    base_loads = part_loads(p, multibody, 1.7, V, True)
    shifted_loads = part_loads(p, shifted_multibody, 1.7, V, True)
    assert abs(shifted_loads["upper_arm_moment_Nm"] - base_loads["upper_arm_moment_Nm"]) > 1.0
    rise = contact.force_N(base_loads) - contact.force_N({})
    shifted_rise = shifted.force_N(shifted_loads) - shifted.force_N({})
    assert shifted_rise == pytest.approx(rise, rel=1e-4)

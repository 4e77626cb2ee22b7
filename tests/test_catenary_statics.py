"""Static equilibrium and shape finding of the catenary."""
from __future__ import annotations

import numpy as np
import pytest

from catenary_fmu.geometry import CONTACT_V, CONTACT_W, MESSENGER_W
from catenary_fmu.statics import ShapeFindingError, find_shape, shape_from_parameters
from catenary_fmu.structure import GRAVITY_M_PER_S2, build_structure


def test_gravity_load_is_the_total_weight(small_catenary_params):
    p = small_catenary_params
    s = build_structure(p)
    lay = s.layout
    wire_length = lay.x[-1] - lay.x[0]
    n_droppers = lay.dropper_nodes.size
    weight = GRAVITY_M_PER_S2 * (
        (p["contact_wire.linear_mass_kg_per_m"] + p["messenger_wire.linear_mass_kg_per_m"]) * wire_length
        + n_droppers * (p["droppers.mass_kg"] + p["droppers.contact_clamp_mass_kg"] + p["droppers.messenger_clamp_mass_kg"])
        + lay.support_nodes.size * 0.5 * p["steady_arm.mass_kg"])
    # The pinned anchors take their share directly: the load vector omits it there.
    anchors = ~s.free & np.isin(np.arange(s.n_dofs) % 8, [MESSENGER_W, CONTACT_W])
    assert -s.gravity_load.sum() == pytest.approx(weight, rel=2e-3)
    assert not s.gravity_load[anchors].any()


def test_support_reactions_carry_the_total_weight(small_catenary_params):
    p = small_catenary_params
    s = build_structure(p)
    shape = shape_from_parameters(s, p)
    d, lay = shape.displacement, s.layout
    vertical = np.isin(np.arange(s.n_dofs) % 8, [MESSENGER_W, CONTACT_W])
    # Anchors: the force the pinned ends must supply, K d − F at the fixed unknowns.
    anchors = (s.unconstrained_stiffness @ d - shape.constant_load(s))[~s.free & vertical].sum()
    messenger_supports = -p["messenger_support.vertical_stiffness_N_per_m"] * d[lay.dof(s.arm_nodes, MESSENGER_W)].sum()
    # Steady arms: transverse spring about the offset force-free position, stiff along the arm axis.
    tip = np.stack([d[lay.dof(s.arm_nodes, CONTACT_V)], d[lay.dof(s.arm_nodes, CONTACT_W)]], axis=1)
    t = s.arm_transverse
    axis = np.stack([t[:, 1], -t[:, 0]], axis=1)
    transverse = s.arm_stiffness * (shape.arm_offset - np.einsum("ai,ai->a", t, tip)) * t[:, 1]
    axial = -p["steady_arm.axial_stiffness_N_per_m"] * np.einsum("ai,ai->a", axis, tip) * axis[:, 1]
    weight = -s.gravity_load[vertical].sum()
    assert anchors + messenger_supports + (transverse + axial).sum() == pytest.approx(weight, rel=1e-9)
    assert messenger_supports > 0.8 * weight  # the messenger supports carry most of it


def test_shape_finding_reaches_the_tolerance_with_zero_presag(small_catenary_params):
    s = build_structure(small_catenary_params)
    shape = find_shape(s, presag=0.0, tolerance=2e-4)
    heights = shape.displacement[s.dropper_bottom]
    assert shape.max_error_m < 2e-4
    assert np.abs(heights).max() < 2e-4
    assert np.all(shape.dropper_tension > 0)


def test_shape_finding_realises_a_presag(small_catenary_params):
    s = build_structure(small_catenary_params)
    shape = find_shape(s, presag=0.05, tolerance=2e-4)
    lay = s.layout
    xi = np.mod(lay.x[lay.dropper_nodes], lay.span_length) / lay.span_length
    assert np.abs(shape.displacement[s.dropper_bottom] + 0.05 * 4 * xi * (1 - xi)).max() < 2e-4


def test_dropper_lengths_are_symmetric_in_a_central_span_and_follow_the_messenger_sag(catenary_params):
    p = catenary_params
    s = build_structure(p)
    shape = shape_from_parameters(s, p)
    span = 5
    lengths = shape.dropper_lengths[9 * span: 9 * span + 9]
    assert np.allclose(lengths, lengths[::-1], atol=1e-4)
    # Parabolic messenger sag under the wires' weight alone (the reference case's figure); clamps add a few cm.
    x = np.array(p["geometry.dropper_positions_m"])
    w = (p["contact_wire.linear_mass_kg_per_m"] + p["messenger_wire.linear_mass_kg_per_m"]) * GRAVITY_M_PER_S2
    parabola = p["geometry.system_height_m"] - w * x * (60 - x) / (2 * p["messenger_wire.tension_N"])
    assert np.all(lengths < parabola) and np.all(parabola - lengths < 0.03)


def test_an_unrealisable_presag_names_the_slack_dropper(small_catenary_params):
    s = build_structure(small_catenary_params)
    with pytest.raises(ShapeFindingError, match="slack"):
        find_shape(s, presag=1.0)  # deeper than the contact wire's free sag: droppers would have to push

"""States are independent copies; the static contact and the lateral position against independent
checks (equilibrium of the assembled structure, exact interpolation); the pantograph's external
load by its equations of motion. (Written for the mutants `make mutants` found surviving.)"""
from __future__ import annotations

import numpy as np
import pytest

import catenary_fmu
from catenary_fmu.geometry import CONTACT_V, CONTACT_VSLOPE
from catenary_fmu.static_contact import StaticContactSolver
from catenary_fmu.parameters import default_parameters as catenary_defaults
from pantograph_fmu.lumped import LumpedPantograph, PantographDynamics
from modelkit.integrators import GeneralizedAlpha
from pantograph_fmu.parameters import default_parameters as pantograph_defaults


@pytest.fixture
def catenary():
    """Four spans, built per test (so that `make mutants` credits each test that uses it)."""
    return catenary_fmu.build(catenary_defaults().with_overrides({"geometry.n_spans": 4}))


def contact_load(cat, x):
    dofs, shape = cat.contact_interpolation(x)
    load = np.zeros(cat.structure.n_dofs)
    load[dofs] = shape
    return load


@pytest.mark.parametrize("x, rise", [(150.3, 0.01), (121.0, 0.03), (60.0, 0.005)])
def test_static_contact_is_an_equilibrium_that_obeys_the_penalty_law(catenary, x, rise):
    """K d = F_constant + f b (b the unit load at x) and f = k_c (z_head − z_wire(d)): together these
    fix f and d; the solver's compliance and static height describe that solution."""
    solver = StaticContactSolver(catenary)
    static_height = catenary.wire_height(catenary.shape.displacement, x)
    contact = solver.solve(x, static_height + rise)
    d, f = contact.displacement, contact.force_N
    residual = catenary.structure.stiffness @ d - catenary.load - f * contact_load(catenary, x)
    assert np.abs(residual).max() < 1e-9 * np.abs(catenary.load).max()
    wire = catenary.wire_height(d, x)
    assert f > 0 and f == pytest.approx(catenary.contact_stiffness * (static_height + rise - wire), rel=1e-9)
    assert contact.static_height_m == pytest.approx(static_height, abs=1e-15)
    assert contact.compliance_m_per_N == pytest.approx((wire - static_height) / f, rel=1e-9)
    assert solver.solve(x, static_height + 2 * rise).force_N > f  # (the kept response, another head)


def test_no_static_contact_below_the_wire(catenary):
    below = StaticContactSolver(catenary).solve(150.3, catenary.wire_height(catenary.shape.displacement, 150.3) - 1e-3)
    assert below.force_N == 0.0 and np.array_equal(below.displacement, catenary.shape.displacement)


def test_hht_keeps_a_static_contact_at_rest(catenary):
    """HHT-α weights the forces at the step's start by α: the contact force of the state stepped
    from must be among them, or a catenary in static contact would start to move."""
    cat = catenary_fmu.build(catenary_defaults().with_overrides({"geometry.n_spans": 4, "solver.integrator": "hht",
                                                                  "solver.hht_alpha": 0.2}))
    x = 150.3
    head = cat.wire_height(cat.shape.displacement, x) + 0.01
    contact = StaticContactSolver(cat).solve(x, head)
    state = cat.state_at_rest(contact.displacement, contact_force=contact.force_N, contact_position=x)
    for _ in range(20):
        state, result = cat.step(state, x, head)
    assert result.force_N == pytest.approx(contact.force_N, rel=1e-9)
    assert np.abs(state.displacement - contact.displacement).max() < 1e-12


def test_lateral_position_interpolates_a_cubic_exactly(catenary):
    """Stagger (linear between supports) plus the lateral displacement, which Hermite cubics
    reproduce exactly for a cubic field: v(x) = 1e-7 x³ − 1e-5 x²."""
    lay = catenary.structure.layout
    d = catenary.shape.displacement.copy()
    nodes = np.arange(lay.n_nodes)
    d[lay.dof(nodes, CONTACT_V)] = 1e-7 * lay.x**3 - 1e-5 * lay.x**2
    d[lay.dof(nodes, CONTACT_VSLOPE)] = 3e-7 * lay.x**2 - 2e-5 * lay.x
    for x in (61.37, 95.01, 150.3, 179.9):
        stagger = np.interp(x, 60.0 * np.arange(5), 0.2 * np.array([1, -1, 1, -1, 1]))
        assert catenary.lateral_position(d, x) == pytest.approx(stagger + 1e-7 * x**3 - 1e-5 * x**2, abs=1e-13)


def test_catenary_state_copy_is_independent_and_equal(catenary):
    state = catenary.state_at_rest()
    state, _ = catenary.step(state, 150.3, catenary.wire_height(catenary.shape.displacement, 150.3) + 0.3)
    assert state.slack.size > 0
    copy = state.copy()
    for name in ("displacement", "velocity", "acceleration", "slack", "slack_correction"):
        original, copied = getattr(state, name), getattr(copy, name)
        assert copied is not original and np.array_equal(copied, original), name
    assert (copy.time, copy.contact_force, copy.contact_position) == (state.time, state.contact_force,
                                                                       state.contact_position)


def test_pantograph_state_copy_is_independent_and_keeps_the_external_load():
    model = LumpedPantograph.from_parameters(pantograph_defaults())
    pan = PantographDynamics(model, GeneralizedAlpha.named("houbolt", 1e-3))
    state = pan.step(pan.state_at_rest(110.0), 112.0, model.external_load(head_force=1.0, base_height=0.002))
    copy = state.copy()
    for name in ("position", "velocity", "acceleration", "external"):
        assert getattr(copy, name) is not getattr(state, name) and np.array_equal(getattr(copy, name),
                                                                                   getattr(state, name)), name
    assert copy.contact_force == state.contact_force and np.array_equal(copy.vector(), state.vector())


def test_external_load_is_the_equations_of_motion():
    """m2 z2'' = … − k2 (z2 − z_b) − c2 (z2' − z_b') + F0 + f_f: the base enters as k2 z_b + c2 z_b'
    on the frame, f_h on the head; nothing by default. A raised base lifts both masses by as much."""
    p = pantograph_defaults()
    model = LumpedPantograph.from_parameters(p)
    assert np.array_equal(model.external_load(), [0.0, 0.0])
    load = model.external_load(head_force=3.0, frame_force=2.0, base_height=0.01, base_velocity=0.1)
    k2, c2 = p["frame.stiffness_N_per_m"], p["frame.damping_Ns_per_m"]
    assert load == pytest.approx([3.0, 2.0 + k2 * 0.01 + c2 * 0.1], rel=1e-15)
    raised = model.static_position(118.0, model.external_load(base_height=0.01)) - model.static_position(118.0)
    assert raised == pytest.approx([0.01, 0.01], rel=1e-12)
    pushed = model.static_position(118.0, model.external_load(head_force=5.0)) - model.static_position(118.0)
    assert pushed == pytest.approx([5.0 / p["frame.stiffness_N_per_m"] + 5.0 / p["head.stiffness_N_per_m"],
                                    5.0 / p["frame.stiffness_N_per_m"]], rel=1e-12)


def test_dropper_tension_is_the_static_weight_share_at_rest_and_zero_when_slack(catenary):
    """At rest each dropper of a central span carries the contact wire halfway to its neighbours,
    its contact clamp and half its own mass (as the shape's tensions); a slack dropper carries nothing."""
    p = catenary_defaults()
    per_span = len(p["geometry.dropper_positions_m"])
    at_rest = catenary.dropper_tension(catenary.state_at_rest())[per_span:2 * per_span]
    positions = np.array(p["geometry.dropper_positions_m"])
    neighbours = np.concatenate([[0.0], positions, [p["geometry.span_length_m"]]])
    share = 9.81 * (p["contact_wire.linear_mass_kg_per_m"] * 0.5 * (neighbours[2:] - neighbours[:-2])
                    + p["droppers.contact_clamp_mass_kg"] + 0.5 * p["droppers.mass_kg"])
    assert at_rest == pytest.approx(share, rel=3e-3)
    state = catenary.state_at_rest()
    for _ in range(5):
        state, _ = catenary.step(state, 150.3, catenary.wire_height(catenary.shape.displacement, 150.3) + 0.3)
    tension = catenary.dropper_tension(state)
    assert state.slack.size > 0 and np.all(tension[state.slack] == 0.0)
    assert np.all(np.delete(tension, state.slack) > 0.0)


def test_a_step_advances_time_and_records_where_and_how_hard_it_pressed(catenary):
    state = catenary.state_at_rest()
    x = 131.3  # where the stagger is not 0
    static = catenary.wire_height(catenary.shape.displacement, x)
    new, contact = catenary.step(state, x, static + 0.02)
    assert new.time == pytest.approx(state.time + catenary.scheme.h, abs=1e-15)
    assert new.contact_position == x and new.contact_force == contact.force_N > 0.0
    assert contact.lateral_position_m == pytest.approx(catenary.lateral_position(new.displacement, x), abs=1e-15)
    assert abs(contact.lateral_position_m) > 0.05
    wire = catenary.wire_height(new.displacement, x)
    assert contact.wire_height_m == pytest.approx(wire, abs=1e-15)
    assert contact.uplift_m == pytest.approx(wire - static, abs=1e-15) and contact.uplift_m > 0.0


def test_an_unsettled_active_set_is_an_error_naming_the_limit_and_the_time():
    cat = catenary_fmu.build(catenary_defaults().with_overrides({"geometry.n_spans": 4,
                                                                 "solver.max_active_set_iterations": 1}))
    state = cat.state_at_rest()
    with pytest.raises(catenary_fmu.dynamics.ContactSolveError,
                       match=r"did not settle within 1 iteration\(s\) in the step to t = 0\.001 s \(h = 0\.001 s\)"):
        cat.step(state, 150.3, cat.wire_height(cat.shape.displacement, 150.3) + 0.3)


@pytest.mark.parametrize("integrator", ["houbolt", "hht", "newmark"])
def test_pantograph_at_rest_under_external_loads_stays_at_rest(integrator):
    """Static under a contact force, a head force, a frame force and a raised base: every step with
    the same loads keeps it there (the loads enter the step with the signs of the statics)."""
    model = LumpedPantograph.from_parameters(pantograph_defaults())
    pan = PantographDynamics(model, GeneralizedAlpha.named(integrator, 1e-3))
    external = model.external_load(head_force=4.0, frame_force=-3.0, base_height=0.02)
    state = pan.state_at_rest(110.0)
    state.position[:] = model.static_position(110.0, external)
    state.external = external
    for _ in range(50):
        state = pan.step(state, 110.0, external)
    assert state.position == pytest.approx(model.static_position(110.0, external), abs=1e-12)
    assert np.abs(state.velocity).max() < 1e-10


def test_pantograph_static_contact_down_to_a_light_touch_and_not_beyond_its_reach():
    model = LumpedPantograph.from_parameters(pantograph_defaults())
    reach = model.static_position(0.0)[0]
    light, _ = model.static_contact(reach - 1e-5, wire_compliance=1e-4, contact_stiffness=50000.0)
    assert 0.0 < light < 1.0
    with pytest.raises(ValueError, match="does not reach the contact wire in its static position"):
        model.static_contact(reach + 1e-3, wire_compliance=1e-4, contact_stiffness=50000.0)

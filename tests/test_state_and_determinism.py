"""Saving and restoring the state gives bit-identical continuations; runs are deterministic."""
from __future__ import annotations

import numpy as np
import pytest

import catenary_fmu
from modelkit.integrators import GeneralizedAlpha
from pantocat.standalone import simulate, static_contact
from pantograph_fmu.lumped import LumpedPantograph, PantographDynamics


def coupled_steps(cat, pan, cat_state, pan_state, x0, n, speed=70.0):
    forces = []
    for i in range(n):
        head, compliance, free = pan.predict_head(pan_state)
        x = x0 + speed * cat.scheme.h * (i + 1)
        cat_state, contact = cat.step(cat_state, x, head, compliance)
        pan_state = pan.finish(free, contact.force_N)
        forces.append(contact.force_N)
    return cat_state, pan_state, np.array(forces)


def test_restored_state_continues_bit_identically(small_catenary_params, pantograph_params):
    cat = catenary_fmu.build(small_catenary_params)
    model = LumpedPantograph.from_parameters(pantograph_params)
    pan = PantographDynamics(model, cat.scheme)

    def start():
        force, displacement, q = static_contact(cat, model, 60.0)
        pan_state = pan.state_at_rest(force)
        pan_state.position[:] = q
        return cat.state_at_rest(displacement, force, 60.0), pan_state

    cat_state, pan_state = start()
    cat_state, pan_state, _ = coupled_steps(cat, pan, cat_state, pan_state, 60.0, 300)
    saved_cat, saved_pan = cat_state.copy(), pan_state.copy()
    end_a, _, forces_a = coupled_steps(cat, pan, cat_state, pan_state, 81.0, 200)
    # Interleave other work that moves the contact-column caches elsewhere before restoring.
    coupled_steps(cat, pan, *start(), 150.0, 50)
    end_b, _, forces_b = coupled_steps(cat, pan, saved_cat, saved_pan, 81.0, 200)
    assert np.array_equal(forces_a, forces_b)
    assert np.array_equal(end_a.displacement, end_b.displacement)
    assert forces_a.min() > 50.0  # the continuation really is in contact


def test_saved_state_is_not_changed_by_continuing(small_catenary_params):
    """Saved states share arrays with the live one (State is a value): stepping on, and stepping
    the saved state itself again, must leave every array and scalar of it as it was."""
    cat = catenary_fmu.build(small_catenary_params)
    state = cat.state_at_rest()
    for _ in range(3):
        state, _ = cat.step(state, 100.0, cat.wire_height(cat.shape.displacement, 100.0) + 0.05)
    saved, snapshot = state, state.copy()
    assert saved.contact_force > 0 and saved.velocity.any()  # a state worth corrupting
    for head in (0.05, 0.06):  # restepping the saved state (a master iterating at frozen time)
        cat.step(saved, 100.07, cat.wire_height(cat.shape.displacement, 100.07) + head)
    live = saved
    for i in range(10):
        live, _ = cat.step(live, 100.0 + 0.07 * i, 0.1)
    for name in ("displacement", "velocity", "acceleration", "slack", "slack_correction"):
        assert np.array_equal(getattr(saved, name), getattr(snapshot, name)), name
    assert (saved.time, saved.contact_force, saved.contact_position) == (
        snapshot.time, snapshot.contact_force, snapshot.contact_position)


def test_restepping_a_state_reuses_its_prediction_and_equals_a_full_step(small_catenary_params):
    """A master iterating at frozen time steps the same state with several head positions:
    only the first of those steps computes the predictor (each solves once), and every one
    of them equals the step of a fresh stepper that never saw the others."""
    cat = catenary_fmu.build(small_catenary_params)
    state = cat.state_at_rest()
    for _ in range(5):
        state, _ = cat.step(state, 60.0, 0.1)
    restored = catenary_fmu.dynamics.State(**{f: getattr(state, f) for f in state.__dataclass_fields__})
    predictions = cat.n_predictions
    heads = [0.1, 0.1002, 0.0998, 0.1]
    results = [cat.step(restored if i % 2 else state, 60.07, head) for i, head in enumerate(heads)]
    assert cat.n_predictions == predictions + 1

    fresh = catenary_fmu.build(small_catenary_params)
    for (new_state, contact), head in zip(results, heads):
        reference, reference_contact = fresh.step(state.copy(), 60.07, head)
        assert contact == reference_contact
        for name in ("displacement", "velocity", "acceleration"):
            assert np.array_equal(getattr(new_state, name), getattr(reference, name))
    assert results[1][1].force_N > results[0][1].force_N > results[2][1].force_N > 0.0
    # the prediction goes by the arrays' identity: equal values in other arrays are predicted anew
    before = cat.n_predictions
    cat.step(state.copy(), 60.07, 0.1)
    assert cat.n_predictions == before + 1


def test_same_parameters_give_the_same_numbers(small_catenary_params, pantograph_params):
    a = simulate(small_catenary_params, pantograph_params).history
    b = simulate(small_catenary_params, pantograph_params).history
    assert a.equals(b)


def test_tabulated_pantograph_step_equals_the_reference_integrator(pantograph_params):
    model = LumpedPantograph.from_parameters(pantograph_params)
    pan = PantographDynamics(model, GeneralizedAlpha.named("hht", 1e-3))
    state = pan.state_at_rest(100.0)
    state.velocity[:] = [0.3, -0.1]
    head, compliance, free = pan.predict_head(state)
    new = pan.finish(free, 95.0)
    reference = pan._reference_step(state.vector(), state.contact_force, 95.0)
    # Accelerations come from (d₁ − d̃)/(βh²), which magnifies rounding by ~1e6.
    assert np.allclose(new.position, reference[:2], rtol=1e-14)
    assert np.allclose(new.velocity, reference[2:4], rtol=1e-11)
    assert np.allclose(new.acceleration, reference[4:], rtol=1e-8)
    assert compliance > 0 and head == free[0]


@pytest.mark.parametrize("integrator", ["hht", "houbolt", "newmark"])
def test_tabulated_pantograph_step_with_external_loads_equals_the_reference_integrator(pantograph_params, integrator):
    """External head/frame forces and base motion enter at the step start (HHT's α-weighted old load)
    and at its end, as the contact force does."""
    model = LumpedPantograph.from_parameters(pantograph_params)
    pan = PantographDynamics(model, GeneralizedAlpha.named(integrator, 1e-3))
    old = model.external_load(head_force=2.0, frame_force=-1.0, base_height=0.004, base_velocity=0.05)
    new = model.external_load(head_force=2.5, frame_force=-0.5, base_height=0.0041, base_velocity=0.06)
    state = pan.state_at_rest(100.0)
    state.velocity[:] = [0.3, -0.1]
    state.external = old
    stepped = pan.step(state, 95.0, new)
    reference = pan._reference_step(state.vector(), 100.0, 95.0, old_extra=old, new_extra=new)
    assert np.allclose(stepped.position, reference[:2], rtol=1e-13)
    assert np.allclose(stepped.velocity, reference[2:4], rtol=1e-10)
    assert stepped.external is new
    plain = state.copy()
    plain.external = None
    assert not np.allclose(pan.step(plain, 95.0).position, stepped.position, rtol=1e-9)  # the loads are felt


def test_pantograph_static_contact_force_is_uplift_minus_frame_spring(pantograph_params):
    model = LumpedPantograph.from_parameters(pantograph_params)
    force, q = model.static_contact(wire_height=0.05, wire_compliance=1 / 2000.0, contact_stiffness=50000.0)
    assert force == pytest.approx(model.uplift_force - model.frame_stiffness * q[1], rel=1e-12)
    assert q[0] - (0.05 + force / 2000.0) == pytest.approx(force / 50000.0, rel=1e-9)  # penalty law

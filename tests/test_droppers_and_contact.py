"""Slack droppers and the moving contact, resolved within the step."""
from __future__ import annotations

import numpy as np
import pytest

import catenary_fmu


def pushed_up(params, head_rise_m, steps=60, x=150.0):
    """Hold a stiff head ``head_rise_m`` above the static wire at mid-span and step the catenary."""
    cat = catenary_fmu.build(params)
    state = cat.state_at_rest()
    head = cat.wire_height(cat.shape.displacement, x) + head_rise_m
    results = []
    for _ in range(steps):
        state, contact = cat.step(state, x, head)
        results.append(contact)
    return cat, state, results


def linear_tension(cat, state):
    st = cat.structure
    d = state.displacement
    return cat.shape.dropper_preload + st.dropper_stiffness * (d[st.dropper_top] - d[st.dropper_bottom])


def test_slack_droppers_carry_no_compression_under_a_large_uplift(small_catenary_params):
    cat, state, _ = pushed_up(small_catenary_params, 0.25)
    spring_tension = linear_tension(cat, state)
    slack = spring_tension < 0
    assert slack.sum() >= 2                                    # the uplift really slackens droppers
    assert np.array_equal(np.flatnonzero(slack), state.slack)  # and the step knows which
    # A slack dropper's correction cancels its spring force exactly: it transmits nothing.
    assert np.allclose(state.slack_correction, -spring_tension[state.slack], rtol=1e-9, atol=1e-9)
    assert np.all(cat.dropper_tension(state) >= 0)


def test_linear_droppers_do_carry_compression(small_catenary_params):
    cat, state, _ = pushed_up(small_catenary_params.with_overrides({"droppers.linear": True}), 0.25)
    assert state.slack.size == 0
    assert cat.dropper_tension(state).min() < -10.0


def test_every_step_ends_with_a_consistent_active_set(small_catenary_params):
    """No dropper in the slack set pulls, none outside it pushes, and contact force only in compression."""
    cat, state, results = pushed_up(small_catenary_params, 0.15, steps=120)
    assert all(r.force_N >= 0 for r in results)
    assert any(r.iterations > 1 for r in results)             # state changes happened within steps
    t = linear_tension(cat, state)
    assert np.all(t[state.slack] <= 0) and np.all(np.delete(t, state.slack) >= 0)


@pytest.mark.parametrize("penalty", [50000.0, 20000.0])
@pytest.mark.parametrize("compliance", [0.0, 2e-4])
def test_contact_force_is_the_penalty_law(small_catenary_params, penalty, compliance):
    """F = k_c (z_head − z_wire), with the wire's height interpolated here from the step's own
    displacements (not the solver's report of it) and the head where the caller's law puts it:
    z_head = z_free − compliance·F."""
    cat = catenary_fmu.build(small_catenary_params.with_overrides({"contact.penalty_stiffness_N_per_m": penalty}))
    state = cat.state_at_rest()
    x = 150.3
    head_free = cat.wire_height(cat.shape.displacement, x) + 0.02
    for _ in range(5):
        state, contact = cat.step(state, x, head_free, compliance)
    head = head_free - compliance * contact.force_N
    wire = cat.wire_height(state.displacement, x)
    assert contact.force_N > 50.0
    assert contact.force_N == pytest.approx(penalty * (head - wire), rel=1e-9)
    assert contact.head_height_m == pytest.approx(head, abs=1e-15)


def test_contact_is_lost_when_the_head_is_below_the_wire(small_catenary_params):
    _, state, results = pushed_up(small_catenary_params, -0.05, steps=5)
    assert all(r.force_N == 0.0 for r in results)
    assert state.contact_force == 0.0


def test_contact_point_follows_the_stagger(small_catenary_params):
    cat = catenary_fmu.build(small_catenary_params)
    state = cat.state_at_rest()
    stagger = small_catenary_params["geometry.stagger_m"]
    at_support = cat.lateral_position(state.displacement, 60.0)
    mid_span = cat.lateral_position(state.displacement, 90.0)
    assert abs(at_support) == pytest.approx(stagger, abs=1e-3)
    assert abs(mid_span) < 1e-3


def test_uplift_at_a_steady_arm_moves_the_wire_laterally(small_catenary_params):
    """The sloping arm turns uplift into lateral motion; a horizontal arm does not."""
    def lateral_motion(params):
        cat, state, _ = pushed_up(params, 0.05, x=120.0)
        return abs(cat.lateral_position(state.displacement, 120.0) - cat.lateral_position(cat.shape.displacement, 120.0))
    assert lateral_motion(small_catenary_params) > 1e-3
    assert lateral_motion(small_catenary_params.with_overrides({"steady_arm.inclination_rad": 0.0})) < 1e-9


def nonlinear_force(cat, state):
    """The slack droppers' corrections and the contact force of ``state`` as nodal forces."""
    st = cat.structure
    f = np.zeros(st.n_dofs)
    np.add.at(f, st.dropper_bottom[state.slack], state.slack_correction)
    np.add.at(f, st.dropper_top[state.slack], -state.slack_correction)
    dofs, shape = cat.contact_interpolation(state.contact_position)
    f[dofs] += state.contact_force * shape
    return f


@pytest.mark.parametrize("integrator", ["houbolt", "hht", "newmark"])
def test_a_step_satisfies_the_time_discrete_equations_with_the_forces_at_both_ends(small_catenary_params,
                                                                                    integrator):
    """(1−α_m) M a₁ + α_m M a₀ + (1−α_f)(C v₁ + K d₁) + α_f (C v₀ + K d₀) = (1−α_f) F₁ + α_f F₀,
    F being gravity and pre-loads plus the slack droppers' corrections and the contact force at
    each end: the compiled step (predictor, solve, active set, correction) checked against the
    integrator's equations assembled here, across steps that start and end with slack droppers."""
    p = small_catenary_params.with_overrides({"solver.integrator": integrator, "solver.hht_alpha": 0.1,
                                              "damping.rayleigh_mass_per_s": 0.5,
                                              "damping.rayleigh_stiffness_s": 1e-4})
    cat, state, _ = pushed_up(p, 0.25, steps=60)
    assert state.slack.size >= 1 and state.contact_force > 0  # the start state has both non-linear forces
    st, s = cat.structure, cat.scheme
    mass, stiffness, damping = st.mass, st.stiffness, st.damping()
    for x in (150.0, 150.05, 150.1):
        new, contact = cat.step(state, x, cat.wire_height(cat.shape.displacement, x) + 0.25)
        assert new.slack.size >= 1 and contact.force_N > 0
        f0 = cat.load + nonlinear_force(cat, state)
        f1 = cat.load + nonlinear_force(cat, new)
        lhs = ((1 - s.alpha_m) * (mass @ new.acceleration) + s.alpha_m * (mass @ state.acceleration)
               + (1 - s.alpha_f) * (damping @ new.velocity + stiffness @ new.displacement)
               + s.alpha_f * (damping @ state.velocity + stiffness @ state.displacement))
        rhs = (1 - s.alpha_f) * f1 + s.alpha_f * f0
        assert np.linalg.norm(lhs - rhs) < 1e-9 * np.linalg.norm(rhs)
        d_pred, v_pred = s.predict(state.displacement, state.velocity, state.acceleration)
        v1, a1 = s.correct(new.displacement, d_pred, v_pred)
        assert np.allclose(new.velocity, v1, rtol=1e-12, atol=1e-12)
        assert np.allclose(new.acceleration, a1, rtol=1e-9, atol=1e-9 * np.abs(a1).max())
        state = new


def test_the_steps_velocity_and_acceleration_are_the_correction_of_its_displacement_to_the_last_bit(
        small_catenary_params):
    """The step corrects each block in its backward sweep and again where the contact's and the
    slack droppers' responses change d₁ afterwards: the same numbers as the correction of the
    final d₁ in one pass (kernels.correct), in steps with slack droppers and contact."""
    from catenary_fmu import kernels
    cat, state, _ = pushed_up(small_catenary_params, 0.25, steps=40)
    s = cat.scheme
    for x in (150.0, 150.05, 150.1, 150.15):
        new, contact = cat.step(state, x, cat.wire_height(cat.shape.displacement, x) + 0.25)
        assert new.slack.size >= 1 and contact.force_N > 0
        v1, a1 = np.empty_like(new.velocity), np.empty_like(new.acceleration)
        kernels.correct(new.displacement, state.displacement, state.velocity, state.acceleration, s.beta, s.gamma,
                        s.h, v1, a1)
        assert np.array_equal(new.velocity, v1) and np.array_equal(new.acceleration, a1)
        state = new

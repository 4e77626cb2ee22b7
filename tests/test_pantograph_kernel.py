"""The EN 50318 pantograph's compiled step (pantograph_fmu.lumped_kernel) and the standalone loop built on it."""
from __future__ import annotations

import numpy as np
import pytest

import catenary_fmu
from catenary_fmu.geometry import CONTACT_W
from modelkit.integrators import GeneralizedAlpha
from pantocat.standalone import simulate, static_contact
from pantograph_fmu import lumped_kernel as kernel
from pantograph_fmu.lumped import LumpedPantograph, PantographDynamics, PantographState


def tabulated_in_numpy(table, state, old_force, new_force, old_external, new_external):
    """The tabulated step as numpy products (how PantographDynamics applied its table before the kernel)."""
    transition = np.ascontiguousarray(table[:, kernel.TRANSITION:kernel.TRANSITION + kernel.STATE])
    free = transition @ state + table[:, kernel.OLD_FORCE] * old_force + table[:, kernel.CONSTANT]
    if old_external is not None:
        free += np.ascontiguousarray(table[:, kernel.OLD_EXTERNAL:kernel.OLD_EXTERNAL + 2]) @ old_external
    if new_external is not None:
        free += np.ascontiguousarray(table[:, kernel.NEW_EXTERNAL:kernel.NEW_EXTERNAL + 2]) @ new_external
    return free + table[:, kernel.NEW_FORCE] * new_force


@pytest.mark.parametrize("integrator", ["houbolt", "hht", "newmark"])
def test_compiled_step_is_the_tabulated_numpy_step(pantograph_params, integrator):
    """To round-off on any processor (bit for bit where numpy's product sums in the kernel's order,
    as on the machine that made the kernel: the module's docstring); loads on and off."""
    model = LumpedPantograph.from_parameters(pantograph_params)
    pan = PantographDynamics(model, GeneralizedAlpha.named(integrator, 1e-3))
    rng = np.random.default_rng(14)
    for k in range(200):
        vector = rng.standard_normal(6) * 10.0 ** rng.uniform(-5, 2, 6)
        old_force, new_force = rng.uniform(50.0, 200.0, 2)
        old_external = rng.standard_normal(2) * 10.0 if k % 2 else None
        new_external = rng.standard_normal(2) * 10.0 if k % 3 else None
        state = PantographState(vector[:2], vector[2:4], vector[4:], old_force, vector, old_external)
        stepped = pan.step(state, new_force, new_external).vector()
        expected = tabulated_in_numpy(pan.table, vector, old_force, new_force, old_external, new_external)
        np.testing.assert_allclose(stepped, expected, rtol=1e-13, atol=1e-13 * np.abs(expected).max())


def test_predicted_and_finished_step_is_the_whole_step_bit_for_bit(pantograph_params):
    """What the standalone run does (predict_head, the catenary, finish) and what the FMU does (step)
    give the same numbers; the compliance is the head's response to the contact force."""
    model = LumpedPantograph.from_parameters(pantograph_params)
    pan = PantographDynamics(model, GeneralizedAlpha.named("hht", 1e-3))
    state = pan.state_at_rest(100.0)
    state.velocity[:] = [0.3, -0.1]
    head, compliance, free = pan.predict_head(state)
    finished, stepped = pan.finish(free, 95.0), pan.step(state, 95.0)
    assert np.array_equal(finished.vector(), stepped.vector())
    assert head == free[0] and finished.position[0] == pytest.approx(head - compliance * 95.0, abs=1e-15)
    assert compliance == pytest.approx(pan.step(state, 96.0).position[0] - pan.step(state, 97.0).position[0],
                                       rel=1e-6)
    assert np.array_equal(state.vector(), pan.state_at_rest(100.0).vector() + [0, 0, 0.3, -0.1, 0, 0])  # unchanged


def test_standalone_history_is_the_step_by_step_loop(small_catenary_params, pantograph_params):
    """simulate's compiled finish-record-predict writes what the step-by-step loop of the models' own
    methods gives, bit for bit: every column of every row (times, positions, the contact, head and
    frame heights, iterations, the arms' uplifts)."""
    run = simulate(small_catenary_params, pantograph_params)
    cat = catenary_fmu.build(small_catenary_params)
    model = LumpedPantograph.from_parameters(pantograph_params)
    pan = PantographDynamics(model, GeneralizedAlpha.named(pantograph_params["solver.integrator"], cat.scheme.h,
                                                           pantograph_params["solver.hht_alpha"]))
    x_start, speed, h = pantograph_params["run.start_position_m"], pantograph_params["run.speed_kmh"] / 3.6, cat.scheme.h
    force, displacement, q = static_contact(cat, model, x_start)
    pan_state = pan.state_at_rest(force)
    pan_state.position[:] = q
    cat_state = cat.state_at_rest(displacement, contact_force=force, contact_position=x_start)
    arms = cat.structure.layout.dof(cat.structure.arm_nodes, CONTACT_W)
    static = cat.shape.displacement
    rows = []
    for i in range(1, run.steps + 1):
        x = x_start + speed * h * i
        head_free, compliance, free = pan.predict_head(pan_state)
        cat_state, contact = cat.step(cat_state, x, head_free, compliance)
        pan_state = pan.finish(free, contact.force_N)
        rows.append([i * h, x, contact.force_N, contact.wire_height_m, contact.uplift_m, contact.lateral_position_m,
                     pan_state.position[0], pan_state.position[1], contact.iterations,
                     *(cat_state.displacement[arms] - static[arms])])
    history = run.history.to_numpy(dtype=float)
    assert history.shape == (run.steps + 1, 9 + arms.size)
    assert np.array_equal(history[1:], np.array(rows))
    assert np.array_equal(history[0, 6:8], q) and np.array_equal(history[0, 9:], displacement[arms] - static[arms])
    assert run.history["active_set_iterations"].dtype.kind == "i"


def test_standalone_record_row_from_the_kernel():
    """finish_record_and_predict on a table of plain numbers: the finished state, the row, the next
    free step and its head position."""
    table = np.zeros((kernel.STATE, kernel.TABLE_COLUMNS))
    table[:, kernel.TRANSITION:kernel.TRANSITION + kernel.STATE] = 2.0 * np.eye(kernel.STATE)
    table[:, kernel.NEW_FORCE] = -0.5
    table[:, kernel.OLD_FORCE] = 0.25
    table[:, kernel.CONSTANT] = 1.0
    motion, free = np.empty(6), np.arange(6.0)
    record = np.full((3, 11), np.nan)
    displacement, static_arms = np.array([5.0, 6.0, 7.0]), np.array([1.0, 2.0])
    head_free = kernel.finish_record_and_predict(table, motion, free, 4.0, record, 1, 0.5, 10.0, 0.1, 0.2, 0.3,
                                                 3, displacement, np.array([2, 0]), static_arms)
    assert motion.tolist() == [-2.0, -1.0, 0.0, 1.0, 2.0, 3.0]                  # free - 0.5 f
    assert record[1].tolist() == [0.5, 10.0, 4.0, 0.1, 0.2, 0.3, -2.0, -1.0, 3.0, 6.0, 3.0]
    assert np.isnan(record[[0, 2]]).all()                                       # one row only
    assert free.tolist() == [-2.0, 0.0, 2.0, 4.0, 6.0, 8.0] and head_free == -2.0  # 2 motion + 0.25 f + 1

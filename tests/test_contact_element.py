"""The switch to a new contact element (kernels.enter_element): which nodes' columns it keeps and
solves, and that what it sets up does not depend on the elements visited before."""
from __future__ import annotations

from collections import OrderedDict

import numpy as np
import pytest

import catenary_fmu
from catenary_fmu.blocksolve import solve_local_into
from catenary_fmu.dynamics import NODES_KEPT
from catenary_fmu.geometry import CONTACT_W, CONTACT_WSLOPE, DOFS_PER_NODE


@pytest.fixture(scope="module")
def catenary():
    from catenary_fmu.parameters import default_parameters
    return catenary_fmu.build(default_parameters().with_overrides({"geometry.n_spans": 2}))


def node_columns(cat, node):
    """K_eff⁻¹ e for the contact wire's w and w' at ``node``, each from its own local solve on a zero array."""
    n = cat.structure.n_dofs
    columns = np.zeros((2, n))
    for k, component in enumerate((CONTACT_W, CONTACT_WSLOPE)):
        unit, window = np.zeros(n), np.empty(2, np.int64)
        dof = DOFS_PER_NODE * node + component
        unit[dof] = 1.0
        solve_local_into(*cat.factor.factors, unit, dof // 8, dof // 8, columns[k], window)
    return columns


def a_tour(cat):
    """Positions along the line: forward through elements, back to the ones kept and beyond, a
    jump, a node itself, and past both ends of the line."""
    x = cat.structure.layout.x
    middle = x.size // 2
    centres = [(x[e] + x[e + 1]) / 2 for e in range(middle, middle + 7)]
    return [*centres, centres[4], centres[1], centres[0], (x[middle - 3] + x[middle - 2]) / 2, centres[6],
            float(x[middle + 20]), (x[5] + x[6]) / 2, x[0] - 1.0, x[-1] + 1.0, centres[2]]


def test_each_element_entered_holds_its_nodes_columns_and_couplings_whatever_came_before(catenary):
    """After any sequence of switches, the element's columns are those of its nodes, to the last bit
    and zero everywhere else (a reused slot leaves nothing of its last node), and its couplings
    are read from them; the local solves made are two for each node an LRU of NODES_KEPT misses."""
    cat, lay, st = catenary, catenary.structure.layout, catenary.structure
    kept, expected_solves = OrderedDict(), cat.n_local_solves
    for x_track in a_tour(cat):
        element = cat._contact_element(x_track)
        e, _ = lay.element_at(x_track)
        for node in (e, e + 1):
            if node in kept:
                kept.move_to_end(node)
            else:
                if len(kept) == NODES_KEPT:
                    kept.popitem(last=False)
                kept[node] = True
                expected_solves += 2
        assert cat.n_local_solves == expected_solves, x_track
        assert element.bounds == (lay.x[e], lay.x[e + 1])
        first, second = node_columns(cat, e), node_columns(cat, e + 1)
        assert np.array_equal(element.first_columns, first) and np.array_equal(element.second_columns, second)
        both = np.concatenate([first, second])
        dofs = element.dofs[:4]
        assert dofs.tolist() == [8 * e + CONTACT_W, 8 * e + CONTACT_WSLOPE, 8 * e + 8 + CONTACT_W,
                                 8 * e + 8 + CONTACT_WSLOPE]
        assert np.array_equal(element.self_block, both[:, dofs])
        assert np.array_equal(element.dropper_coupling, both[:, st.dropper_bottom] - both[:, st.dropper_top])
        nonzero = np.flatnonzero(np.any(both != 0.0, axis=0))
        assert element.window[0] <= nonzero[0] and nonzero[-1] < element.window[1]
        assert element.geometry.tolist() == [lay.x[e], lay.x[e + 1] - lay.x[e], lay.stagger[e], lay.stagger[e + 1],
                                             *cat.shape.displacement[dofs]]


def test_a_step_after_many_switches_equals_the_step_of_a_new_stepper(catenary):
    """The same state stepped under the same inputs by a stepper that has switched elements along
    a tour and by a new one: the same numbers to the last bit."""
    from catenary_fmu.parameters import default_parameters
    fresh = catenary_fmu.build(default_parameters().with_overrides({"geometry.n_spans": 2}))
    for x_track in a_tour(catenary):
        catenary._contact_element(x_track)
    x = catenary.structure.layout.x
    x_contact = float(x[x.size // 2] + 0.3)
    results = []
    for cat in (catenary, fresh):
        state = cat.state_at_rest()
        state, _ = cat.step(state, x_contact - 0.07, head_free=0.03)
        state, contact = cat.step(state, x_contact, head_free=0.03)
        results.append((state.displacement, state.velocity, contact))
    assert results[0][2].force_N > 0.0
    assert np.array_equal(results[0][0], results[1][0]) and np.array_equal(results[0][1], results[1][1])
    assert results[0][2] == results[1][2]

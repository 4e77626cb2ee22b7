"""Every option of the parameter files does what its entry says: integrators, mass matrix,
Rayleigh damping, shape-finding limits, the pantograph's integrator and start; and every
parameter of both files is used by some test."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import catenary_fmu
from catenary_fmu import assembly
from catenary_fmu.parameters import default_parameters as catenary_defaults
from catenary_fmu.statics import ShapeFindingError, shape_from_parameters
from catenary_fmu.structure import build_structure
from modelkit.integrators import energy
from pantocat.standalone import simulate, static_contact
from pantograph_fmu.lumped import LumpedPantograph
from pantograph_fmu.parameters import default_parameters as pantograph_defaults

from test_assembled_catenary import two_string_frequencies, model_vertical_frequencies

TESTS = Path(__file__).parent


def free_vibration(params, n_steps=300):
    """Displacements about the static shape and velocities of a free vibration of a linear
    catenary (droppers linear, no contact) started by a velocity kick at a central dropper."""
    cat = catenary_fmu.build(params.with_overrides({"droppers.linear": True}))
    state = cat.state_at_rest()
    state.velocity[cat.structure.dropper_bottom[cat.structure.dropper_bottom.size // 2]] = 0.5
    static = cat.shape.displacement
    out = [(state.displacement - static, state.velocity)]
    for _ in range(n_steps):
        state, _ = cat.step(state, 100.0, -1e3)
        out.append((state.displacement - static, state.velocity))
    return cat, out


# -- integrators -----------------------------------------------------------------------------

def test_hht_with_alpha_zero_is_newmark_and_a_larger_alpha_dissipates_more(small_catenary_params):
    p = small_catenary_params
    _, newmark = free_vibration(p.with_overrides({"solver.integrator": "newmark"}), 100)
    _, hht_zero = free_vibration(p.with_overrides({"solver.integrator": "hht", "solver.hht_alpha": 0.0}), 100)
    assert np.allclose(newmark[-1][0], hht_zero[-1][0], rtol=0, atol=1e-15)

    def final_energy(alpha):
        cat, run = free_vibration(p.with_overrides({"solver.integrator": "hht", "solver.hht_alpha": alpha}))
        return [energy(cat.mass_times, cat.stiffness_times, d, v) for d, v in (run[0], run[-1])]
    (start, mild), (_, strong) = final_energy(0.05), final_energy(0.3)
    assert strong < mild < start


def test_pantograph_integrator_is_the_one_its_file_names(small_catenary_params):
    """The standalone run builds the pantograph's scheme from its own file: Newmark there changes the run."""
    houbolt = simulate(small_catenary_params, pantograph_defaults()).history["contact_force_N"]
    newmark = simulate(small_catenary_params, pantograph_defaults().with_overrides(
        {"solver.integrator": "newmark"})).history["contact_force_N"]
    assert houbolt.size == newmark.size and np.abs(houbolt - newmark).max() > 0.1
    assert abs(houbolt.mean() - newmark.mean()) < 1.0  # the same physics, another dissipation


# -- mass matrix ----------------------------------------------------------------------------

def test_lumped_mass_is_the_hrz_diagonal_of_the_consistent_one():
    """HRZ (Hinton, Rock & Zienkiewicz 1976): the consistent matrix's diagonal, scaled so that the
    translational terms add up to the element's mass; here computed from the consistent matrix."""
    h = np.array([0.6, 0.45])
    consistent = assembly.beam_mass(h, 1.35, lumped=False)
    lumped = assembly.beam_mass(h, 1.35, lumped=True)
    diagonal = np.einsum("eii->ei", consistent)
    scale = (1.35 * h) / (diagonal[:, 0] + diagonal[:, 2])
    assert np.allclose(lumped, np.einsum("ei,ij->eij", diagonal * scale[:, None], np.eye(4)), rtol=1e-13, atol=0)


def test_lumped_mass_catenary_has_the_same_mass_and_nearly_the_same_frequencies():
    p = catenary_defaults().with_overrides({"steady_arm.inclination_rad": 0.0, "solver.mass_matrix": "lumped"})
    consistent = build_structure(p.with_overrides({"solver.mass_matrix": "consistent"}))
    lumped = build_structure(p)
    lay = lumped.layout
    unit = np.zeros(lumped.n_dofs)
    unit[lay.dof(np.arange(2, lay.n_nodes - 2), 2)] = 1.0  # contact wire, away from the anchors
    assert unit @ (lumped.mass @ unit) == pytest.approx(unit @ (consistent.mass @ unit), rel=1e-3)
    off_diagonal = lumped.mass - lumped.mass.multiply(np.eye(lumped.n_dofs, dtype=bool))
    assert abs(off_diagonal).max() == pytest.approx(0.0, abs=1e-12)  # horizontal arms: diagonal
    model, independent = model_vertical_frequencies(p, 12), two_string_frequencies(p, 12)
    assert np.abs(model / independent - 1.0).max() < 0.01


def test_lumped_mass_newmark_conserves_energy(small_catenary_params):
    cat, run = free_vibration(small_catenary_params.with_overrides(
        {"solver.integrator": "newmark", "solver.mass_matrix": "lumped"}))
    energies = np.array([energy(cat.mass_times, cat.stiffness_times, d, v) for d, v in run])
    assert np.abs(energies - energies[0]).max() < 1e-9 * energies[0]


# -- Rayleigh damping ----------------------------------------------------------------------------

@pytest.mark.parametrize("mass_term, stiffness_term", [(0.5, 0.0), (0.0, 2e-4), (0.3, 1e-4)])
def test_rayleigh_damping_dissipates_exactly_the_work_of_alpha_m_plus_beta_k(small_catenary_params,
                                                                              mass_term, stiffness_term):
    """With Newmark (trapezoidal rule) the discrete energy balance of M a + C v + K d = F is exact:
    E₁ − E₀ = −h v̄ᵀ C v̄, v̄ the mean velocity of the step. C = a M + b K, both terms."""
    p = small_catenary_params.with_overrides({"solver.integrator": "newmark",
                                              "damping.rayleigh_mass_per_s": mass_term,
                                              "damping.rayleigh_stiffness_s": stiffness_term})
    cat, run = free_vibration(p, 200)
    m, k, h = cat.structure.mass, cat.structure.stiffness, cat.scheme.h
    damping = mass_term * m + stiffness_term * k
    energies = np.array([energy(cat.mass_times, cat.stiffness_times, d, v) for d, v in run])
    work = np.array([h * (0.5 * (v0 + v1)) @ (damping @ (0.5 * (v0 + v1))) for (_, v0), (_, v1) in zip(run, run[1:])])
    assert energies[-1] < 0.99 * energies[0]
    # (from the second step on: the kicked start is at rest in acceleration, not in equilibrium with C v₀)
    assert np.allclose((energies[:-1] - energies[1:])[1:], work[1:], rtol=1e-6, atol=1e-12 * energies[0])


# -- shape finding -------------------------------------------------------------------------------

def test_shape_finding_stops_at_its_iteration_limit_naming_the_tolerance(small_catenary_params):
    p = small_catenary_params.with_overrides({"solver.shape_tolerance_m": 1e-30, "solver.shape_max_iterations": 2})
    with pytest.raises(ShapeFindingError, match=r"did not reach 0\.00 mm in 2 iterations"):
        shape_from_parameters(build_structure(p), p)


def test_shape_finding_meets_a_looser_tolerance_in_one_iteration(small_catenary_params):
    p = small_catenary_params.with_overrides({"solver.shape_tolerance_m": 1e-3})
    shape = shape_from_parameters(build_structure(p), p)
    assert shape.iterations == 1 and shape.max_error_m < 1e-3


# -- the pantograph's start ------------------------------------------------------------------------

def test_start_under_a_given_contact_force_when_not_using_the_input(small_catenary_params):
    """initial.use_contact_force_input = false (the FMU's default, for importers that do not solve the
    initialization loop): the pantograph starts at rest under initial.contact_force_N whatever its input
    says, and the catenary in static contact with the head so placed gives the head's height against the
    wire's static compliance, not the given force. true: at rest under the input. The standalone solver
    solves the loop itself and starts in the exact static contact either way."""
    from catenary_fmu.model import CatenaryModel
    from pantograph_fmu.model import EXTERNAL_INPUTS, PantographModel

    given = 100.0
    pan = pantograph_defaults().with_overrides({"initial.use_contact_force_input": False,
                                                "initial.contact_force_N": given})
    inputs = {"contact_force_N": 130.0, **dict.fromkeys(EXTERNAL_INPUTS, 0.0)}
    head = PantographModel.from_parameters(pan, None).outputs(
        PantographModel.from_parameters(pan, None).initial_state(inputs, 0.0))["head_height_m"]
    model = LumpedPantograph.from_parameters(pan)
    assert head == pytest.approx(model.static_position(given)[0], abs=1e-15)
    using_input = pan.with_overrides({"initial.use_contact_force_input": True})
    assert PantographModel.from_parameters(using_input, None).outputs(PantographModel.from_parameters(
        using_input, None).initial_state(inputs, 0.0))["head_height_m"] == pytest.approx(
        model.static_position(130.0)[0], abs=1e-15)

    catenary = CatenaryModel.from_parameters(small_catenary_params, None)
    first = catenary.outputs(catenary.initial_state({"pantograph_position_m": 0.0, "head_height_m": head}, 0.0))
    coupled, _, _ = static_contact(catenary_fmu.build(small_catenary_params), model, 0.0)
    assert given < first["contact_force_N"] and abs(first["contact_force_N"] - coupled) > 1.0
    k_c = small_catenary_params["contact.penalty_stiffness_N_per_m"]
    assert first["contact_force_N"] == pytest.approx(k_c * (head - first["wire_height_m"]), rel=1e-9)
    standalone = simulate(small_catenary_params, pan).history.iloc[0]
    assert standalone["contact_force_N"] == pytest.approx(coupled, rel=1e-12)


def test_start_position_moves_the_run_and_outside_the_catenary_is_refused(small_catenary_params):
    later = simulate(small_catenary_params, pantograph_defaults().with_overrides({"run.start_position_m": 60.0}))
    assert later.history["position_m"].iloc[0] == 60.0 and later.history["position_m"].iloc[-1] == pytest.approx(
        240.0, abs=0.07)
    with pytest.raises(ValueError, match="run.start_position_m"):
        simulate(small_catenary_params, pantograph_defaults().with_overrides({"run.start_position_m": 240.0}))


# -- every parameter is exercised ------------------------------------------------------------------

# Parameters that no code reads yet: a test cannot catch them broken, so they are listed here.
READ_BY_NO_CODE = {"geometry.contact_wire_height_m"}  # the heights are reported relative to nominal


@pytest.mark.parametrize("load", [catenary_defaults, pantograph_defaults])
def test_every_parameter_is_named_by_some_test(load):
    """A parameter no test names is an option no test can catch broken."""
    text = "\n".join(path.read_text(encoding="utf-8") for path in sorted(TESTS.rglob("test_*.py")))
    unused = [name for name in load() if name not in READ_BY_NO_CODE and not re.search(re.escape(name) + r"\b", text)]
    assert not unused, f"no test names {unused}"
    code = "\n".join(path.read_text(encoding="utf-8") for path in sorted((TESTS.parent / "src").rglob("*.py")))
    assert not [name for name in READ_BY_NO_CODE if name in code], "READ_BY_NO_CODE lists a parameter now read"


def test_elements_per_span_sets_the_mesh_and_the_frequencies_converge():
    p = catenary_defaults().with_overrides({"steady_arm.inclination_rad": 0.0})
    coarse = p.with_overrides({"geometry.elements_per_span": 50})
    lay = build_structure(coarse).layout
    elements = np.count_nonzero((lay.x > 240.0) & (lay.x < 300.0)) + 1
    assert 50 <= elements <= 50 + 10  # at least 50, some more where dropper positions cut an element
    assert np.abs(model_vertical_frequencies(coarse, 12) / model_vertical_frequencies(p, 12) - 1).max() < 0.01


def test_the_pantograph_is_the_standards_two_mass_model_by_name():
    """en50318.md's reference pantograph, each value in the role its name gives it:
    M = diag(m1, m2), K = [[k1, −k1], [−k1, k1 + k2]], C likewise with c1, c2; F0 on the frame."""
    p = pantograph_defaults()
    m1, m2 = p["head.mass_kg"], p["frame.mass_kg"]
    k1, k2 = p["head.stiffness_N_per_m"], p["frame.stiffness_N_per_m"]
    c1, c2 = p["head.damping_Ns_per_m"], p["frame.damping_Ns_per_m"]
    assert (m1, m2, k1, k2, c1, c2, p["uplift.static_force_N"]) == (7.2, 15.0, 4200.0, 50.0, 10.0, 90.0, 120.0)
    m, c, k = LumpedPantograph.from_parameters(p).matrices()
    assert np.array_equal(m, np.diag([m1, m2]))
    assert np.array_equal(k, [[k1, -k1], [-k1, k1 + k2]]) and np.array_equal(c, [[c1, -c1], [-c1, c1 + c2]])
    assert np.array_equal(LumpedPantograph.from_parameters(p).load(100.0), [-100.0, p["uplift.static_force_N"]])


def test_pantograph_hht_alpha_is_used_by_the_standalone_run(small_catenary_params):
    base = pantograph_defaults().with_overrides({"solver.integrator": "hht"})
    mild = simulate(small_catenary_params, base).history["contact_force_N"]
    strong = simulate(small_catenary_params, base.with_overrides({"solver.hht_alpha": 0.3})).history["contact_force_N"]
    assert np.abs(mild - strong).max() > 0.01

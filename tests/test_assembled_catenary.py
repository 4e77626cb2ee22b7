"""The assembled catenary (wires, droppers, clamps, steady arms, supports) against estimates made
here without the model's assembly code: a finite-difference two-string model, string statics,
rigid-bar mechanics and plain sums of the parameter file's masses."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import catenary_fmu
from catenary_fmu.geometry import (CONTACT_V, CONTACT_W, CONTACT_WSLOPE, MESSENGER_W, MESSENGER_WSLOPE)
from catenary_fmu.parameters import default_parameters
from catenary_fmu.statics import shape_from_parameters
from catenary_fmu.structure import build_structure

G = 9.81  # m/s², as EN 50318 models use


# Other values of every steady-arm, support and clamp setting, so that no formula passes by
# the accident of a default (a length of 1 m, a support mass of 0, ...).
VARIED = {"steady_arm.mass_kg": 2.0, "steady_arm.length_m": 1.5, "steady_arm.inclination_rad": -0.2,
          "steady_arm.axial_stiffness_N_per_m": 5e6, "messenger_support.mass_kg": 0.5,
          "messenger_support.vertical_stiffness_N_per_m": 2e5, "contact_wire.bending_stiffness_Nm2": 150.0,
          "messenger_wire.bending_stiffness_Nm2": 130.0, "droppers.contact_clamp_mass_kg": 0.12,
          "droppers.mass_kg": 0.2}


@pytest.fixture(params=["reference", "varied"])
def full(request):
    """The EN 50318 reference catenary, or VARIED, on 6 spans (three interior supports):
    parameters, structure, static shape. Built per test, not per module, so that `make mutants`
    (which maps each function to the tests that run it) credits every test that uses it."""
    p = default_parameters().with_overrides({"geometry.n_spans": 6, **({} if request.param == "reference" else VARIED)})
    s = build_structure(p)
    return p, s, shape_from_parameters(s, p)


def kink_force(p, support_is_at_an_end=False):
    """Lateral pull-off P of the zig-zag contact wire at a support: T times the change of its
    slope, ±2a/L on either side of an interior support (the wire runs straight beyond the ends)."""
    change = 4.0 * p["geometry.stagger_m"] / p["geometry.span_length_m"]
    return p["contact_wire.tension_N"] * change * (0.5 if support_is_at_an_end else 1.0)


# -- natural frequencies ------------------------------------------------------------------------

def two_string_frequencies(p, count, spacing_m=0.5):
    """Lowest vertical natural frequencies [Hz] of a finite-difference model written from the
    parameter file alone: two tensioned strings on a uniform grid (lumped wire mass), droppers as
    springs with their clamp masses, messenger supports as springs, each steady arm a vertical
    spring P/L with the tip mass m/3 of a uniform bar hinged at its other end; pinned anchors."""
    span, n_spans = p["geometry.span_length_m"], p["geometry.n_spans"]
    end = p["geometry.termination_length_m"]
    x = np.arange(-end, n_spans * span + end + 1e-9, spacing_m)
    n = x.size
    at = lambda xs: np.rint((np.asarray(xs) + end) / spacing_m).astype(int)
    rows, cols, vals, mass = [], [], [], np.zeros(2 * n)

    def spring(a, b, k):
        rows.extend([a, b, a, b]); cols.extend([a, b, b, a]); vals.extend([k, k, -k, -k])

    for offset, wire in ((0, "messenger_wire"), (n, "contact_wire")):
        k = p[f"{wire}.tension_N"] / spacing_m
        for i in range(n - 1):
            spring(offset + i, offset + i + 1, k)
        mass[offset:offset + n] += p[f"{wire}.linear_mass_kg_per_m"] * spacing_m
        mass[[offset, offset + n - 1]] -= 0.5 * p[f"{wire}.linear_mass_kg_per_m"] * spacing_m
    droppers = at((span * np.arange(n_spans)[:, None] + np.array(p["geometry.dropper_positions_m"])).ravel())
    for j in droppers:
        spring(j, n + j, p["droppers.stiffness_N_per_m"])
    mass[droppers] += p["droppers.messenger_clamp_mass_kg"] + 0.5 * p["droppers.mass_kg"]
    mass[n + droppers] += p["droppers.contact_clamp_mass_kg"] + 0.5 * p["droppers.mass_kg"]
    supports = at(span * np.arange(n_spans + 1))
    for k, j in enumerate(supports):
        rows.append(j); cols.append(j); vals.append(p["messenger_support.vertical_stiffness_N_per_m"])
        mass[j] += p["messenger_support.mass_kg"]
        arm = kink_force(p, k in (0, n_spans)) / p["steady_arm.length_m"]
        rows.append(n + j); cols.append(n + j); vals.append(arm)
        mass[n + j] += p["steady_arm.mass_kg"] / 3.0
    free = np.setdiff1d(np.arange(2 * n), [0, n - 1, n, 2 * n - 1])
    k = sp.csr_matrix((vals, (rows, cols)), shape=(2 * n, 2 * n))[free][:, free]
    eig = spla.eigsh(k.tocsc(), k=count, M=sp.diags(mass[free]).tocsc(), sigma=0.0, return_eigenvectors=False)
    return np.sort(np.sqrt(eig)) / (2 * np.pi)


def model_vertical_frequencies(p, count):
    s = build_structure(p)
    vertical = np.isin(np.arange(s.n_dofs) % 8, [MESSENGER_W, MESSENGER_WSLOPE, CONTACT_W, CONTACT_WSLOPE]) & s.free
    k, m = s.stiffness[vertical][:, vertical], s.mass[vertical][:, vertical]
    eig = spla.eigsh(k.tocsc(), k=count, M=m.tocsc(), sigma=0.0, return_eigenvectors=False)
    return np.sort(np.sqrt(eig)) / (2 * np.pi)


def test_lowest_natural_frequencies_match_an_independent_two_string_model():
    """Horizontal steady arms, so that the vertical plane is on its own. The lowest band is one
    mode per span just below the string estimate √((T_c+T_m)/(ρ_c+ρ_m))/(2 L) ≈ 1.02 Hz, then a gap.
    The C¹ Hermite elements cannot bend sharply at a dropper clamp and make the structure up to
    0.6 % stiffer at 100 elements per span (0.2 % at 200): hence 1 %."""
    p = default_parameters().with_overrides({"steady_arm.inclination_rad": 0.0})
    model, independent = model_vertical_frequencies(p, 30), two_string_frequencies(p, 30)
    assert np.abs(model / independent - 1.0).max() < 0.01
    string = np.sqrt((p["contact_wire.tension_N"] + p["messenger_wire.tension_N"])
                     / (p["contact_wire.linear_mass_kg_per_m"] + p["messenger_wire.linear_mass_kg_per_m"])) / 120.0
    band = model[model < string]
    assert band.size == p["geometry.n_spans"] and band.min() > 0.8 * string
    assert model[band.size] > 1.4 * string  # the gap above the first band


def test_sloping_steady_arms_couple_the_planes():
    s = build_structure(default_parameters())
    vertical = np.isin(np.arange(s.n_dofs) % 8, [MESSENGER_W, MESSENGER_WSLOPE, CONTACT_W, CONTACT_WSLOPE])
    coupling = s.stiffness[vertical][:, ~vertical]
    assert coupling.nnz > 0 and abs(coupling).max() > 1e4  # k_ax sin β cos β ≈ 1.4e6 N/m


# -- wave speed -----------------------------------------------------------------------------------

def test_a_pulse_on_the_contact_wire_travels_at_the_wave_speed_of_the_clamp_loaded_wire():
    """A right-going pulse (Gaussian, 3 m) on the contact wire of the assembled catenary (Newmark,
    0.1 ms, no contact): its peak passes two points 30 m apart at √(T/ρ') with ρ' the wire's mass
    plus its clamps' and half its droppers' spread over the span (120.0 m/s; √(T/ρ) = 121.7 m/s),
    within 1.5 % (the clamps scatter part of the pulse back)."""
    p = default_parameters().with_overrides({"geometry.n_spans": 4, "solver.integrator": "newmark",
                                              "solver.time_step_s": 1e-4})
    cat = catenary_fmu.build(p)
    lay = cat.structure.layout
    loaded = p["contact_wire.linear_mass_kg_per_m"] + len(p["geometry.dropper_positions_m"]) * (
        p["droppers.contact_clamp_mass_kg"] + 0.5 * p["droppers.mass_kg"]) / p["geometry.span_length_m"]
    speed = np.sqrt(p["contact_wire.tension_N"] / loaded)
    state = cat.state_at_rest()
    nodes = np.arange(lay.n_nodes)
    pulse = 1e-3 * np.exp(-((lay.x - 100.0) / 3.0) ** 2)
    slope = -2.0 * (lay.x - 100.0) / 9.0 * pulse
    state.displacement[lay.dof(nodes, CONTACT_W)] += pulse
    state.displacement[lay.dof(nodes, CONTACT_WSLOPE)] += slope
    state.velocity[lay.dof(nodes, CONTACT_W)] = -speed * slope
    probes = lay.dof(np.searchsorted(lay.x, [120.0, 150.0]), CONTACT_W)
    static = cat.shape.displacement[probes]
    seen = []
    for _ in range(5000):
        state, _ = cat.step(state, 10.0, -1e3)  # head far below the wire
        seen.append(state.displacement[probes] - static)
    peak_times = 1e-4 * (1 + np.argmax(np.array(seen), axis=0))
    assert 30.0 / (peak_times[1] - peak_times[0]) == pytest.approx(speed, rel=0.015)


# -- steady arms ----------------------------------------------------------------------------------

def tensioned_wire_diagonal(p, wire, lengths):
    """Vertical (or lateral) displacement–displacement stiffness of a node of a tensioned beam
    between elements of the given lengths: 12 EI/h³ + 6 T/(5 h) per element (textbook Hermite)."""
    h = np.asarray(lengths)
    return float(np.sum(12.0 * p[f"{wire}.bending_stiffness_Nm2"] / h**3 + 1.2 * p[f"{wire}.tension_N"] / h))


def arm_block(full, which):
    """The steady arm's share of the (lateral, vertical) block of an interior registration node."""
    p, s, _ = full
    lay = s.layout
    node = lay.support_nodes[lay.n_spans // 2]
    dofs = [lay.dof(node, CONTACT_V), lay.dof(node, CONTACT_W)]
    lengths = lay.x[node + 1] - lay.x[node], lay.x[node] - lay.x[node - 1]
    if which == "stiffness":
        wire = tensioned_wire_diagonal(p, "contact_wire", lengths) * np.eye(2)
        return s.unconstrained_stiffness[dofs][:, dofs].toarray() - wire
    wire = p["contact_wire.linear_mass_kg_per_m"] * 156.0 / 420.0 * sum(lengths) * np.eye(2)
    return s.mass[dofs][:, dofs].toarray() - wire


def test_steady_arm_tip_stiffness_is_the_kink_force_over_its_length_across_a_stiff_axis(full):
    """A rigid arm hinged at the cantilever, pulled by the kink force P: transverse stiffness P/L
    (≈ 267 N/m), along the arm EA/L; the soft direction is tilted by the arm's slope from vertical."""
    p, _, _ = full
    (soft, stiff), vectors = np.linalg.eigh(arm_block(full, "stiffness"))
    assert soft == pytest.approx(kink_force(p) / p["steady_arm.length_m"], rel=1e-6)
    assert stiff == pytest.approx(p["steady_arm.axial_stiffness_N_per_m"], rel=1e-9)
    tilt = np.arctan2(abs(vectors[0, 0]), abs(vectors[1, 0]))
    assert tilt == pytest.approx(abs(p["steady_arm.inclination_rad"]), rel=1e-6)


def test_steady_arm_inertia_is_that_of_a_bar_about_its_hinge(full):
    """Uniform bar of mass m, length L, turning about one end: J = m L²/3, i.e. a mass m/3 at the
    tip moving across the arm, none along it."""
    p, _, _ = full
    (along, across), vectors = np.linalg.eigh(arm_block(full, "mass"))
    assert along == pytest.approx(0.0, abs=1e-12)
    assert across == pytest.approx(p["steady_arm.mass_kg"] / 3.0, rel=1e-9)
    assert np.arctan2(abs(vectors[0, 1]), abs(vectors[1, 1])) == pytest.approx(
        abs(p["steady_arm.inclination_rad"]), rel=1e-6)


def test_an_arm_offset_pushes_across_the_arm(full):
    """The force of a unit offset of an arm's force-free position is P/L along t, the unit vector
    across the arm (axis sloping down by β from the hinge, on the side away from the stagger):
    t = (−side·sin β, cos β) in (lateral, vertical)."""
    p, s, _ = full
    lay = s.layout
    beta = p["steady_arm.inclination_rad"]
    pattern = s.arm_pattern().toarray()
    for j, node in enumerate(lay.support_nodes):
        across = np.array([-lay.support_side[j] * np.sin(beta), np.cos(beta)])
        column = pattern[[lay.dof(node, CONTACT_V), lay.dof(node, CONTACT_W)], j]
        assert column == pytest.approx(s.arm_stiffness[j] * across, rel=1e-12, abs=1e-12)
        assert np.count_nonzero(pattern[:, j]) == 2


def test_steady_arm_length_sets_its_stiffness_and_an_end_support_pulls_half(full):
    p, s, _ = full
    longer = build_structure(p.with_overrides({"steady_arm.length_m": 2.0 * p["steady_arm.length_m"]}))
    assert longer.arm_stiffness[5] == pytest.approx(s.arm_stiffness[5] / 2.0, rel=1e-12)
    assert s.arm_stiffness[0] == pytest.approx(kink_force(p, True) / p["steady_arm.length_m"], rel=1e-6)
    assert s.arm_stiffness[-1] == pytest.approx(s.arm_stiffness[0], rel=1e-12)


# -- masses and weights --------------------------------------------------------------------------

WIRES = {"messenger": (MESSENGER_W, "messenger_wire", "droppers.messenger_clamp_mass_kg"),
         "contact": (CONTACT_W, "contact_wire", "droppers.contact_clamp_mass_kg")}


def wire_length_and_end_elements(s):
    lay = s.layout
    return lay.x[-1] - lay.x[0], lay.x[1] - lay.x[0], lay.x[-1] - lay.x[-2]


@pytest.mark.parametrize("wire", sorted(WIRES))
def test_total_mass_of_each_wire_with_its_clamps_droppers_and_arms(full, wire):
    """Kinetic energy of a unit vertical translation of one wire, 2 T = Σ masses moving with it:
    the wire (the two end elements only half-move, as their anchors are held: 156/420 of their mass),
    its clamps and half of each dropper, and for the contact wire each arm's tip mass m/3 cos²β."""
    p, s, _ = full
    component, name, clamp = WIRES[wire]
    lay = s.layout
    unit = np.zeros(s.n_dofs)
    unit[lay.dof(np.arange(1, lay.n_nodes - 1), component)] = 1.0
    length, first, last = wire_length_and_end_elements(s)
    rho = p[f"{name}.linear_mass_kg_per_m"]
    expected = rho * (length - first - last) + rho * (first + last) * 156.0 / 420.0
    expected += lay.dropper_nodes.size * (p[clamp] + 0.5 * p["droppers.mass_kg"])
    if wire == "contact":
        expected += lay.support_nodes.size * p["steady_arm.mass_kg"] / 3.0 * np.cos(p["steady_arm.inclination_rad"]) ** 2
    else:
        expected += lay.support_nodes.size * p["messenger_support.mass_kg"]
    assert unit @ (s.mass @ unit) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("wire", sorted(WIRES))
def test_weight_on_each_wire(full, wire):
    """Gravity on one wire's free nodes: its weight less the half end elements the anchors take,
    its clamps and half-droppers, and for the contact wire half of each steady arm."""
    p, s, _ = full
    component, name, clamp = WIRES[wire]
    length, first, last = wire_length_and_end_elements(s)
    lay = s.layout
    expected = p[f"{name}.linear_mass_kg_per_m"] * (length - 0.5 * (first + last))
    expected += lay.dropper_nodes.size * (p[clamp] + 0.5 * p["droppers.mass_kg"])
    if wire == "contact":
        expected += lay.support_nodes.size * 0.5 * p["steady_arm.mass_kg"]
    assert -s.gravity_load[lay.dof(np.arange(lay.n_nodes), component)].sum() == pytest.approx(G * expected, rel=1e-12)


# -- statics: support reactions and dropper forces ----------------------------------------------------

def reactions(full):
    """Vertical force each messenger support and each steady arm exerts on the wires [N]."""
    p, s, shape = full
    lay, d = s.layout, shape.displacement
    messenger = -p["messenger_support.vertical_stiffness_N_per_m"] * d[lay.dof(s.arm_nodes, MESSENGER_W)]
    tip = np.stack([d[lay.dof(s.arm_nodes, CONTACT_V)], d[lay.dof(s.arm_nodes, CONTACT_W)]], axis=1)
    across = s.arm_transverse
    along = np.stack([across[:, 1], -across[:, 0]], axis=1)
    arm = (s.arm_stiffness * (shape.arm_offset - np.einsum("ai,ai->a", across, tip)) * across[:, 1]
           - p["steady_arm.axial_stiffness_N_per_m"] * np.einsum("ai,ai->a", along, tip) * along[:, 1])
    return messenger, arm


def span_weight(p):
    per_span = len(p["geometry.dropper_positions_m"])
    return G * (p["geometry.span_length_m"] * (p["contact_wire.linear_mass_kg_per_m"]
                                                + p["messenger_wire.linear_mass_kg_per_m"])
                + per_span * (p["droppers.mass_kg"] + p["droppers.contact_clamp_mass_kg"]
                              + p["droppers.messenger_clamp_mass_kg"]))


def test_each_interior_support_carries_one_span_and_half_its_arm(full):
    """Away from the terminations the structure repeats span by span, so each support carries the
    weight of one span plus the half of its steady arm that hangs on the wire; mirror-symmetric."""
    p, s, _ = full
    messenger, arm = reactions(full)
    total = messenger + arm
    interior = slice(2, p["geometry.n_spans"] - 1)
    assert total[interior] == pytest.approx(span_weight(p) + 0.5 * G * p["steady_arm.mass_kg"], rel=1e-6)
    assert total == pytest.approx(total[::-1], rel=1e-9)


def test_steady_arm_carries_the_contact_wire_halfway_to_the_nearest_droppers(full):
    """A level string loaded uniformly and held at points carries at each point the weight of half
    of its neighbouring segments: the arm takes the contact wire from 55 m to 65 m, halved, plus half
    its own weight (EI shifts a few newtons-per-thousand)."""
    p, s, _ = full
    _, arm = reactions(full)
    positions = p["geometry.dropper_positions_m"]
    reach = 0.5 * (positions[0] + p["geometry.span_length_m"] - positions[-1])
    expected = G * (p["contact_wire.linear_mass_kg_per_m"] * reach + 0.5 * p["steady_arm.mass_kg"])
    assert arm[2:-2] == pytest.approx(expected, rel=3e-3)


def test_each_dropper_carries_its_share_of_the_contact_wire_and_its_clamp(full):
    """Likewise each dropper holds the contact wire halfway to its neighbours, its contact clamp and
    half its own mass (the other half hangs on the messenger)."""
    p, s, shape = full
    positions = np.array(p["geometry.dropper_positions_m"])
    neighbours = np.concatenate([[0.0], positions, [p["geometry.span_length_m"]]])
    reach = 0.5 * (neighbours[2:] - neighbours[:-2])
    expected = G * (p["contact_wire.linear_mass_kg_per_m"] * reach + p["droppers.contact_clamp_mass_kg"]
                    + 0.5 * p["droppers.mass_kg"])
    central_span = shape.dropper_tension.reshape(p["geometry.n_spans"], -1)[p["geometry.n_spans"] // 2]
    assert central_span == pytest.approx(expected, rel=2e-3)


def test_block_tridiagonal_solve_of_the_assembled_matrix_equals_a_sparse_lu(full):
    """The compiled block solve (numba, not mutated by make mutants) against SuperLU, on the
    catenary's own effective matrix with its plane-coupling steady arms."""
    from catenary_fmu.blocksolve import BlockTridiagonal
    _, s, _ = full
    k_eff = (4e6 * s.mass + s.stiffness).tocsc()
    rhs = np.random.default_rng(3).normal(size=(s.n_dofs, 2))
    assert np.allclose(BlockTridiagonal(k_eff).solve(rhs), spla.splu(k_eff).solve(rhs), rtol=1e-10, atol=1e-14)


def test_chain_storage_products_equal_scipys(full):
    """M x and K x of the assembled catenary (droppers and steady arms as point entries) in chain
    storage against scipy's CSR products, and the storage refuses what it cannot hold."""
    from catenary_fmu.chains import by_chains, multiply_into
    _, s, _ = full
    x = np.random.default_rng(5).normal(size=s.n_dofs)
    out, work = np.empty(s.n_dofs), np.empty((2, s.n_dofs + 16))
    for matrix in (s.mass, s.stiffness, (0.3 * s.mass + 1e-3 * s.stiffness).tocsr()):
        multiply_into(by_chains(matrix), x, work, out)
        expected = matrix @ x
        assert np.abs(out - expected).max() <= 1e-14 * np.abs(expected).max()
    stray = s.mass.tolil()
    stray[0, 10] = stray[10, 0] = 1.0  # messenger displacement to the next position's contact wire
    with pytest.raises(ValueError, match=r"entry \(0, 10\) couples different pairs"):
        by_chains(stray.tocsr())
    lopsided = s.mass.tolil()
    lopsided[80, 88] *= 1.5  # the messenger between two positions, not its transpose
    with pytest.raises(ValueError, match="symmetric matrices only"):
        by_chains(lopsided.tocsr())


def test_chain_products_add_each_rows_terms_in_column_order_around_point_entries():
    """out += A u in chain storage is, to the last bit, each row's terms added to out in ascending
    column order (scipy's CSR product of a matrix with sorted indices), where point entries sit at
    the first position, the last and two neighbouring ones (the vectorised runs between them
    empty, one position long, and whole)."""
    import scipy.sparse as sp
    from catenary_fmu.chains import accumulate, by_chains, clear_ends, spread_pair
    rng = np.random.default_rng(11)
    positions = 9
    n = 8 * positions
    pair = rng.uniform(0.5, 1.5, size=(2, 2))
    coupling = rng.uniform(0.1, 0.3, positions - 1)
    chain = sp.diags([coupling, rng.uniform(4, 5, positions), coupling], [-1, 0, 1])
    matrix = sp.kron(chain, sp.kron(sp.eye(4), pair + pair.T)).tolil()
    for position in (0, 3, 4, positions - 1):
        first = 8 * position
        for row, col in ((first, first + 2), (first + 1, first + 6), (first + 5, first + 3)):
            matrix[row, col] = matrix[col, row] = rng.uniform(-1, 1)
    matrix = sp.csr_matrix(matrix)
    matrix.sort_indices()
    # (magnitudes over twelve decades: any other order of a row's sum rounds differently)
    u = rng.standard_normal(n) * 10.0 ** rng.uniform(-6, 6, n)
    chains, start = by_chains(matrix), rng.standard_normal(n)
    work = np.empty((2, n + 16))
    clear_ends(work)
    for q in range(0, n, 2):
        spread_pair(work, q, u[q], u[q + 1])
    out = start.copy()
    accumulate(out, chains, work)
    expected = start.copy()
    for j in range(n):
        for k in range(matrix.indptr[j], matrix.indptr[j + 1]):
            expected[j] = expected[j] + matrix.data[k] * u[matrix.indices[k]]
    assert np.array_equal(out, expected)
    assert not np.array_equal(out, start + (matrix @ u))  # (the order matters: out first, then the terms)


def test_forward_then_backward_sweep_is_the_solve(full):
    """The step's split solve (forward sweep in place over the right-hand side, kept for a step
    repeated at frozen time; backward sweep into the displacement) gives the solve's numbers."""
    from catenary_fmu.blocksolve import BlockTridiagonal, backward_into, forward_into, solve_into
    _, s, _ = full
    factor = BlockTridiagonal((2e6 * s.mass + s.stiffness).tocsr())
    rhs = np.random.default_rng(9).normal(size=s.n_dofs)
    whole, split, y = np.empty(s.n_dofs), np.empty(s.n_dofs), rhs.copy()
    solve_into(*factor.factors, rhs, whole)
    forward_into(*factor.factors, y, y)
    backward_into(*factor.factors, y, split)
    assert np.array_equal(split, whole) and not np.array_equal(y, rhs)


def test_local_solve_of_a_point_load_equals_the_whole_solve(full):
    """solve_local_into: the response to unit loads (contact wire, messenger slope, a steady arm's
    lateral unknown, the first and last position) on a window of the line, equal to the whole solve
    to 1e-28 of its peak (the part cut off, below 1e-30 of it where cut, grows a little on the way
    back) and exactly zero outside the window."""
    from catenary_fmu.blocksolve import BlockTridiagonal, solve_local_into, solve_into
    _, s, _ = full
    factor = BlockTridiagonal((2e6 * s.mass + s.stiffness).tocsr())
    arm = int(s.arm_nodes[2])
    n = s.n_dofs
    for dof in (8 * 40 + CONTACT_W, 8 * 41 + MESSENGER_WSLOPE, 8 * arm + CONTACT_V, CONTACT_WSLOPE, n - 8 + CONTACT_W):
        unit, whole, local, window = np.zeros(n), np.empty(n), np.zeros(n), np.empty(2, np.int64)
        unit[dof] = 1.0
        solve_into(*factor.factors, unit, whole)
        solve_local_into(*factor.factors, unit, dof // 8, dof // 8, local, window)
        assert window[0] <= dof < window[1] and window[1] - window[0] < n // 4
        assert np.abs(local - whole).max() <= 1e-28 * np.abs(whole).max()
        assert not local[:window[0]].any() and not local[window[1]:].any()

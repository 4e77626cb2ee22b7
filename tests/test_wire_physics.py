"""A single tensioned wire against analytic solutions: wave speed, reflection, static sag."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from catenary_fmu import assembly
from modelkit.integrators import GeneralizedAlpha

TENSION_N, LINEAR_MASS = 20000.0, 1.35
LENGTH_M, ELEMENTS = 120.0, 600


def pinned_wire(bending_stiffness=0.0):
    """Stiffness and mass of a wire pinned at both ends (unknowns w, w' per node)."""
    h = np.full(ELEMENTS, LENGTH_M / ELEMENTS)
    n = 2 * (ELEMENTS + 1)
    dofs = assembly.element_dofs(2 * np.arange(ELEMENTS), 0, 1, 2)
    k = assembly.assemble(n, dofs, assembly.beam_stiffness(h, bending_stiffness, TENSION_N))
    m = assembly.assemble(n, dofs, assembly.beam_mass(h, LINEAR_MASS, lumped=False))
    fixed = np.array([0, n - 2])
    free = np.setdiff1d(np.arange(n), fixed)
    return k[free][:, free].tocsc(), m[free][:, free].tocsc(), dofs, h, free


def nodal_w(reduced: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Vertical displacement of every node, zeros at the pinned ends."""
    full = np.zeros(2 * (ELEMENTS + 1))
    full[free] = reduced
    return full[::2]


def integrate(k, m, d, v, scheme, n_steps, record):
    c_m, _, c_k = scheme.effective_coefficients()
    lu = spla.splu((c_m * m + c_k * k).tocsc())
    a = spla.spsolve(m, -k @ d)
    out = [record(d)]
    for _ in range(n_steps):
        dp, vp = scheme.predict(d, v, a)
        r = scheme.rhs(m.__matmul__, None, k.__matmul__, d, v, a, dp, vp, 0.0, 0.0)
        d_new = lu.solve(r)
        v, a = scheme.correct(d_new, dp, vp)
        d = d_new
        out.append(record(d))
    return np.array(out)


WAVE_SPEED = np.sqrt(TENSION_N / LINEAR_MASS)
NODES_X = np.linspace(0, LENGTH_M, ELEMENTS + 1)


def right_going_pulse(centre, free, width=1.5):
    """Gaussian pulse w(x, t) = f(x − ct) at t = 0: displacement and slope, and ẇ = −c f'."""
    shape = np.exp(-((NODES_X - centre) / width) ** 2)
    slope = -2 * (NODES_X - centre) / width**2 * shape
    d0 = np.column_stack([shape, slope]).ravel()[free]
    v0 = -WAVE_SPEED * np.column_stack([slope, np.zeros_like(slope)]).ravel()[free]
    return d0, v0


def test_wave_speed_within_one_percent_of_sqrt_tension_over_mass():
    k, m, _, h, free = pinned_wire()
    d0, v0 = right_going_pulse(30.0, free)
    dt = 2e-4
    history = integrate(k, m, d0, v0, GeneralizedAlpha.named("newmark", dt), 400, lambda d: nodal_w(d, free))
    x, c = NODES_X, WAVE_SPEED
    peaks = x[np.argmax(history, axis=1)]
    times = dt * np.arange(history.shape[0])
    speed = np.polyfit(times, peaks, 1)[0]
    assert speed == pytest.approx(c, rel=0.01)


def test_pulse_reflects_inverted_at_a_fixed_end():
    k, m, _, h, free = pinned_wire()
    centre = 100.0
    d0, v0 = right_going_pulse(centre, free)
    x, dt = NODES_X, 2e-4
    travel = 2 * (LENGTH_M - centre) / WAVE_SPEED   # to the end and back to the start point
    history = integrate(k, m, d0, v0, GeneralizedAlpha.named("newmark", dt), int(round(travel / dt)),
                        lambda d: nodal_w(d, free))
    final = history[-1]
    assert final.min() == pytest.approx(-1.0, abs=0.1)     # inverted, amplitude kept
    assert x[np.argmin(final)] == pytest.approx(centre, abs=1.0)
    assert final.max() < 0.1


@pytest.mark.parametrize("bending", [0.0, 195.0])
def test_static_sag_under_gravity_matches_the_parabola(bending):
    k, _, dofs, h, free = pinned_wire(bending)
    q = -LINEAR_MASS * 9.81
    load = assembly.assemble_vector(2 * (ELEMENTS + 1), dofs, assembly.beam_uniform_load(h, q))[free]
    w = spla.spsolve(k, load)
    x = np.linspace(0, LENGTH_M, ELEMENTS + 1)
    w_nodes = nodal_w(w, free)
    analytic = q * x * (LENGTH_M - x) / (2 * TENSION_N)
    # EI/T ≈ 1e-2 m²: bending changes the sag only within ~0.1 m of the pinned ends.
    tolerance = 1e-9 if bending == 0 else 2e-3 * abs(analytic).max()
    assert np.abs(w_nodes - analytic).max() < tolerance


def test_element_stiffness_transmits_no_force_under_rigid_translation():
    k = assembly.beam_stiffness(np.array([0.6, 0.45]), 195.0, 20000.0)
    assert np.allclose(k @ np.array([1.0, 0.0, 1.0, 0.0]), 0.0, atol=1e-9)

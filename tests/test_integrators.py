"""Time integrators: accuracy order, energy conservation and dissipation, compiled kernels."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import catenary_fmu
from catenary_fmu import chains, kernels
from modelkit.integrators import GeneralizedAlpha, energy, sdof_response


def trajectory_error(name, h, periods=3.0):
    omega = 2 * np.pi
    n = int(round(periods / h))
    numeric = sdof_response(GeneralizedAlpha.named(name, h), omega, 1.0, 0.0, n)
    return np.abs(numeric - np.cos(omega * h * np.arange(n + 1))).max()


@pytest.mark.parametrize("name", ["newmark", "hht", "houbolt"])
def test_second_order_convergence_in_the_time_step(name):
    errors = [trajectory_error(name, h) for h in (0.01, 0.005, 0.0025)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 1.9) and np.all(orders < 2.2)


def test_houbolt_parameters_give_houbolts_characteristic_polynomial():
    # Houbolt's three-step method on ẍ + ω²x = 0: (2 + Ω²) λ³ − 5 λ² + 4 λ − 1 = 0, Ω = ωh.
    s = GeneralizedAlpha.named("houbolt", 0.01)
    omega = 30.0
    big = (omega * s.h) ** 2
    c_m, _, c_k = s.effective_coefficients()
    step = np.empty((3, 3))
    for j, e in enumerate(np.eye(3)):
        d, v, a = e
        dp, vp = s.predict(d, v, a)
        d1 = s.rhs(lambda x: x, None, lambda x: omega**2 * x, d, v, a, dp, vp, 0.0, 0.0) / (c_m + c_k * omega**2)
        v1, a1 = s.correct(d1, dp, vp)
        step[:, j] = d1, v1, a1
    assert np.allclose(np.poly(step), np.array([2 + big, -5, 4, -1]) / (2 + big), atol=1e-12)


def small_catenary(small_catenary_params, integrator, **changes):
    p = small_catenary_params.with_overrides({"solver.integrator": integrator, "droppers.linear": True, **changes})
    return catenary_fmu.build(p)


def energy_history(cat, n_steps=400):
    """Energy about the static shape of a free vibration started by a velocity kick (no contact)."""
    state = cat.state_at_rest()
    state.velocity[cat.structure.dropper_bottom[len(cat.structure.dropper_bottom) // 2]] = 0.5
    static = cat.shape.displacement
    far_away = -1e3  # head far below the wire: no contact
    out = []
    for _ in range(n_steps):
        out.append(energy(cat.mass_times, cat.stiffness_times, state.displacement - static, state.velocity))
        state, _ = cat.step(state, 100.0, far_away)
    return np.array(out)


def test_newmark_conserves_the_energy_of_the_undamped_linear_catenary(small_catenary_params):
    e = energy_history(small_catenary(small_catenary_params, "newmark"))
    assert np.abs(e - e[0]).max() < 1e-9 * e[0]


@pytest.mark.parametrize("integrator", ["hht", "houbolt"])
def test_dissipative_schemes_never_gain_and_finally_lose_energy(small_catenary_params, integrator):
    # The physical energy of HHT-α may wobble from step to step; it never exceeds the start.
    e = energy_history(small_catenary(small_catenary_params, integrator))
    assert e.max() <= e[0] * (1 + 1e-12)
    assert e[-1] < 0.99 * e[0]


def test_houbolt_dissipates_more_than_hht(small_catenary_params):
    hht = energy_history(small_catenary(small_catenary_params, "hht"))
    houbolt = energy_history(small_catenary(small_catenary_params, "houbolt"))
    assert houbolt[-1] < hht[-1]


def test_rayleigh_damping_dissipates_with_newmark(small_catenary_params):
    e = energy_history(small_catenary(small_catenary_params, "newmark", **{"damping.rayleigh_mass_per_s": 0.5}))
    assert e[-1] < 0.95 * e[0]


def chain_matrix(rng, n_positions, points):
    """A random symmetric matrix in the catenary's chain structure (:mod:`catenary_fmu.chains`):
    2×2 pairs coupled to the same pair of the neighbouring positions, plus ``points`` entries
    joining different pairs of one position."""
    n = 8 * n_positions
    dense = np.zeros((n, n))
    for j in range(n):
        for col in range(max(0, (j & ~1) - 8), min(n, (j & ~1) + 10)):
            if (col % 8) // 2 == (j % 8) // 2:
                dense[j, col] = rng.uniform(-1, 1)
    for _ in range(points):
        i, r, c = rng.integers(n_positions), rng.integers(8), rng.integers(8)
        if r // 2 != c // 2:
            dense[8 * i + r, 8 * i + c] = rng.uniform(-1, 1)
    dense = dense + dense.T + 20 * np.eye(n)
    return sp.csr_matrix(dense)


@pytest.mark.parametrize("name,damping", [("hht", (0.3, 0.01)), ("houbolt", (0.0, 0.0)), ("newmark", (0.5, 0.0)),
                                          ("newmark", (0.0, 0.02))])
def test_compiled_step_algebra_matches_the_reference_integrator(name, damping):
    """predict_rhs (the Rayleigh damping folded into the products of M and K) and correct against
    GeneralizedAlpha's rhs and correct with scipy's products and C = a M + b K."""
    rng = np.random.default_rng(7)
    n = 40
    stiffness, mass = chain_matrix(rng, n // 8, 6), chain_matrix(rng, n // 8, 3)
    a_r, b_r = damping
    damped = a_r != 0 or b_r != 0
    damping_matrix = (a_r * mass + b_r * stiffness).tocsr()
    s = GeneralizedAlpha.named(name, 1e-3)
    d, v, a, f1, f0 = (rng.normal(size=n) for _ in range(5))
    dp, vp = s.predict(d, v, a)
    expected = s.rhs(mass.__matmul__, damping_matrix.__matmul__ if damped else None, stiffness.__matmul__,
                     d, v, a, dp, vp, f1, f0)
    c_m, c_c, c_k = s.effective_coefficients()
    coefficients = np.array([s.h, s.beta, s.gamma, s.alpha_m, s.alpha_f, c_m, c_c, c_k, a_r, b_r])
    rhs = np.empty(n)
    kernels.predict_rhs(d, v, a, f1, f0, coefficients, chains.by_chains(mass), chains.by_chains(stiffness),
                        np.empty((4, n + 16)), rhs)
    assert np.allclose(rhs, expected, rtol=1e-12, atol=1e-9 * np.abs(expected).max())
    d1 = d + rng.normal(size=n) * 1e-3
    v1, a1 = np.empty(n), np.empty(n)
    kernels.correct(d1, d, v, a, s.beta, s.gamma, s.h, v1, a1)
    ref_v, ref_a = s.correct(d1, dp, vp)
    assert np.allclose(v1, ref_v, rtol=1e-12) and np.allclose(a1, ref_a, rtol=1e-12)


def test_unknown_integrator_is_refused():
    with pytest.raises(ValueError, match="unknown integrator"):
        GeneralizedAlpha.named("euler", 1e-3)

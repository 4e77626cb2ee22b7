"""The Biot–Savart kernel of em_fmu against independent answers: the angle form of the finite
segment, a numerical quadrature of the Biot–Savart integral, the infinite wire, the force
between parallel wires, the discretisation's order and Newton's third law."""
import numpy as np
from scipy.integrate import quad

from em_fmu.biot_savart import MU0_H_PER_M, flux_density_T, segment_forces_N

RNG = np.random.default_rng(12)


def test_finite_segment_against_its_angle_form():
    """Segment on the z axis from z1 to z2, points at (ρ, 0, z): B = μ0 I/(4πρ)(sin β2 − sin β1) along +y."""
    z1, z2, current = -0.3, 0.7, 250.0
    rho = np.array([0.05, 0.2, 1.0, 3.0, 0.4])
    z = np.array([0.0, -1.0, 0.7, 2.0, 0.35])
    expected = MU0_H_PER_M * current / (4 * np.pi * rho) * (
        (z2 - z) / np.hypot(rho, z2 - z) - (z1 - z) / np.hypot(rho, z1 - z))
    points = np.column_stack([rho, np.zeros_like(rho), z])
    b = flux_density_T([[0, 0, z1]], [[0, 0, z2]], [current], points)
    np.testing.assert_allclose(b[:, 1], expected, rtol=1e-12)
    np.testing.assert_allclose(b[:, [0, 2]], 0.0, atol=1e-15)


def test_oblique_segments_against_quadrature_of_the_biot_savart_integral():
    """Two skew segments at random points: every component against ∫ μ0 I/(4π) dl × (p − l)/|p − l|³ (scipy quad)."""
    starts = np.array([[0.1, -0.2, 0.3], [-1.0, 0.5, 0.0]])
    ends = np.array([[1.3, 0.4, -0.2], [0.2, -0.7, 1.1]])
    currents = np.array([80.0, -35.0])
    points = RNG.uniform(-1.5, 1.5, size=(6, 3))

    def integrand(s, a, d, i, p, k):
        r = p - (a + s * d)
        return MU0_H_PER_M * i / (4 * np.pi) * np.cross(d, r)[k] / np.linalg.norm(r) ** 3

    expected = np.array([[sum(quad(integrand, 0.0, 1.0, args=(a, b - a, i, p, k), epsabs=0, epsrel=1e-12, limit=200)[0]
                              for a, b, i in zip(starts, ends, currents)) for k in range(3)] for p in points])
    np.testing.assert_allclose(flux_density_T(starts, ends, currents, points), expected, rtol=1e-9, atol=1e-16)


def test_long_segment_is_the_infinite_wire():
    """10 km wire, 1 m away at its middle, off the coordinate axes: μ0 I/(2π r) to 1e-6 (the finite length is 2e-8)."""
    direction = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    normal = np.cross(direction, [0.0, 0.0, 1.0])
    normal /= np.linalg.norm(normal)
    current_A, r_m = 1000.0, 1.0
    b = flux_density_T([-5000 * direction], [5000 * direction], [current_A], [r_m * normal])[0]
    infinite = MU0_H_PER_M * current_A / (2 * np.pi * r_m)
    assert abs(np.linalg.norm(b) / infinite - 1) < 1e-6
    np.testing.assert_allclose(b / np.linalg.norm(b), np.cross(direction, normal), atol=1e-12)


def test_force_between_parallel_segments():
    """ℓ = 1 km, d = 0.1 m, antiparallel currents repel with μ0 I1 I2 ℓ/(2π d) up to the end effect d/ℓ,
    and match the exact finite formula μ0 I1 I2 (√(ℓ²+d²) − d)/(2π d) to 1e-5."""
    length_m, gap_m, i1, i2 = 1000.0, 0.1, 1200.0, 800.0
    source = lambda p: flux_density_T([[-500, 0, 0]], [[500.0, 0, 0]], [i1], p)
    force = segment_forces_N([[500, 0, gap_m]], [[-500.0, 0, gap_m]], [i2], 20000, source)[0]
    long_limit = MU0_H_PER_M * i1 * i2 * length_m / (2 * np.pi * gap_m)
    exact = MU0_H_PER_M * i1 * i2 * (np.hypot(length_m, gap_m) - gap_m) / (2 * np.pi * gap_m)
    assert force[2] > 0                                   # antiparallel: repulsion, upwards
    assert abs(force[2] / long_limit - 1) < 2 * gap_m / length_m
    assert abs(force[2] / exact - 1) < 1e-5          # midpoint rule, 5 cm pieces near the ends
    np.testing.assert_allclose(force[:2], 0.0, atol=1e-9 * long_limit)


def _perpendicular_pair_force(pieces):
    """Force on a segment along y from the field of one along x that it does not touch."""
    source = lambda p: flux_density_T([[-0.5, 0, 0]], [[0.7, 0, 0]], [1.0], p)
    return segment_forces_N([[0.2, 0.1, 0.15]], [[0.4, 0.9, 0.25]], [1.0], pieces, source)[0]


def test_discretisation_converges_at_second_order():
    """Midpoint rule: the error against an adaptive quadrature of the same integral falls as n⁻²."""
    source = lambda p: flux_density_T([[-0.5, 0, 0]], [[0.7, 0, 0]], [1.0], p)
    a, b = np.array([0.2, 0.1, 0.15]), np.array([0.4, 0.9, 0.25])
    reference = np.array([quad(lambda s: np.cross(b - a, source([a + s * (b - a)])[0])[k], 0, 1,
                               epsabs=0, epsrel=1e-13)[0] for k in range(3)])
    pieces = np.array([2, 4, 8, 16, 32, 64])
    errors = [np.linalg.norm(_perpendicular_pair_force(n) - reference) for n in pieces]
    order = -np.polyfit(np.log(pieces), np.log(errors), 1)[0]
    assert 1.9 < order < 2.1, (order, errors)
    assert errors[-1] < 1e-4 * np.linalg.norm(reference)


def test_newtons_third_law_for_parallel_segments():
    """Parallel segments of different lengths, offset along and across: F12 = −F21."""
    a1, b1, a2, b2 = [0, 0, 0], [1.0, 0, 0], [0.3, 0.2, -0.1], [1.8, 0.2, -0.1]
    f_on_2 = segment_forces_N([a2], [b2], [3.0], 4000, lambda p: flux_density_T([a1], [b1], [2.0], p))[0]
    f_on_1 = segment_forces_N([a1], [b1], [2.0], 4000, lambda p: flux_density_T([a2], [b2], [3.0], p))[0]
    np.testing.assert_allclose(f_on_1, -f_on_2, rtol=1e-5, atol=1e-6 * np.linalg.norm(f_on_2))


def _square(centre, size, normal_axis):
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * size / 2
    points = np.insert(corners, normal_axis, 0.0, axis=1) + centre
    return points, np.roll(points, -1, axis=0)


def test_newtons_third_law_holds_for_closed_loops_not_for_open_skew_segments():
    """The force between current elements (Biot–Savart–Lorentz) obeys the third law only between
    closed circuits: two skew square loops do, two perpendicular open segments do not. This is
    why the pantograph's force is computed on the head in the field of the whole path."""
    s1, e1 = _square([0, 0, 0], 1.0, 2)
    s2, e2 = _square([0.3, 0.2, 0.6], 0.8, 0)
    on_2 = segment_forces_N(s2, e2, np.full(4, 5.0), 2000, lambda p: flux_density_T(s1, e1, np.full(4, 7.0), p)).sum(0)
    on_1 = segment_forces_N(s1, e1, np.full(4, 7.0), 2000, lambda p: flux_density_T(s2, e2, np.full(4, 5.0), p)).sum(0)
    np.testing.assert_allclose(on_1, -on_2, atol=1e-5 * np.linalg.norm(on_2))
    a = _perpendicular_pair_force(2000)
    b = segment_forces_N([[-0.5, 0, 0]], [[0.7, 0, 0]], [1.0], 2000,
                         lambda p: flux_density_T([[0.2, 0.1, 0.15]], [[0.4, 0.9, 0.25]], [1.0], p))[0]
    assert np.linalg.norm(a + b) > 0.1 * np.linalg.norm(a)


def test_core_radius_bounds_the_field_on_the_axis():
    """With a core radius r the field near the filament is μ0 I ρ/(2π(ρ² + r²)): zero on the axis, the
    infinite wire outside."""
    rho = np.array([0.0, 0.005, 0.01, 1.0])
    b = flux_density_T([[0, 0, -1e4]], [[0, 0, 1e4]], [1.0], np.column_stack([rho, 0 * rho, 0 * rho]), core_radius_m=0.01)
    np.testing.assert_allclose(b[:, 1], MU0_H_PER_M * rho / (2 * np.pi * (rho ** 2 + 0.01 ** 2)), rtol=1e-7, atol=1e-20)


def test_a_point_on_an_end_point_adds_nothing():
    b = flux_density_T([[0, 0, 0], [0, 0, 0]], [[1.0, 0, 0], [0, 1.0, 0]], [1.0, 1.0], [[1.0, 0, 0]])
    expected = flux_density_T([[0, 0, 0]], [[0, 1.0, 0]], [1.0], [[1.0, 0, 0]])
    np.testing.assert_array_equal(b, expected)

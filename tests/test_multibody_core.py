"""Multibody core against closed-form answers: pendulum, four-bar, statics, order, drift, state."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

from multibody_mechanisms import (
    CRANK_M, ROCKER_M, ROD_LENGTH_M, ROD_MASS_KG, four_bar, four_bar_angles,
    four_bar_points, four_bar_potential_J, pendulum, pendulum_angle_rad, pendulum_period_s)
from pantograph_fmu.multibody.integrator import Stepper, scheme_parameters, static_equilibrium
from pantograph_fmu.multibody.model import (
    GRAVITY_M_PER_S2, Body, RevoluteJoint, applied_force, compile_system, constraint_residual)

NO_INPUT = np.zeros(0)


def swing(system, scheme, h, t_end, v0=None):
    """States every step from rest (or ``v0``) at the reference configuration, inputs at zero."""
    inputs = np.zeros(len(system.input_names))
    stepper = Stepper(system, scheme)
    state = stepper.initial_state(system.reference_q, np.zeros(system.coordinate_count) if v0 is None else v0,
                                  inputs)
    states = [state]
    for _ in range(int(round(t_end / h))):
        state = stepper.step(state, h, inputs)
        states.append(state)
    return states


def measured_period_s(states, h):
    """Mean time between upward zero crossings of the pendulum angle (linear interpolation)."""
    return measured_period_from_angles(np.array([pendulum_angle_rad(s.q) for s in states]), h)


def measured_period_from_angles(angle, h):
    t = h * np.arange(len(angle))
    i = np.nonzero((angle[:-1] < 0) & (angle[1:] >= 0))[0]
    crossings = t[i] - angle[i] / (angle[i + 1] - angle[i]) * h
    return float(np.diff(crossings).mean())


@pytest.mark.parametrize("amplitude_deg, tolerance", [(2.0, 2e-5), (90.0, 2e-5)])
def test_pendulum_period_matches_elliptic_integral(amplitude_deg, tolerance):
    amplitude = np.radians(amplitude_deg)
    h = 1e-3
    states = swing(pendulum(amplitude), scheme_parameters("generalized-alpha", rho_infinity=0.95), h, 4.0)
    exact = pendulum_period_s(amplitude)
    assert abs(measured_period_s(states, h) / exact - 1) < tolerance
    if amplitude_deg > 45:     # the large swing is far from the small-amplitude period
        assert pendulum_period_s(amplitude) / pendulum_period_s(1e-6) > 1.18


def test_second_order_convergence_in_the_time_step():
    amplitude = np.radians(90.0)
    d = ROD_LENGTH_M / 2
    coefficient = ROD_MASS_KG * GRAVITY_M_PER_S2 * d / (ROD_MASS_KG * (ROD_LENGTH_M ** 2 / 12 + d * d))
    exact = solve_ivp(lambda t, y: [y[1], -coefficient * np.sin(y[0])], (0, 1.0), [amplitude, 0.0],
                      method="DOP853", rtol=1e-13, atol=1e-13).y[0, -1]
    errors = []
    for h in (4e-3, 2e-3, 1e-3):
        states = swing(pendulum(amplitude), scheme_parameters("generalized-alpha", rho_infinity=0.8), h, 1.0)
        errors.append(abs(pendulum_angle_rad(states[-1].q) - exact))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 2.0) < 0.15), orders


def test_four_bar_transmission_ratio_and_energy_without_damping():
    system = four_bar(np.radians(60.0))
    v0 = np.zeros(system.coordinate_count)
    # crank spinning at 8 rad/s: velocities of the linkage from the transmission ratios
    crank_rate = 8.0
    eps = 1e-6
    coupler_rate, rocker_rate = (np.subtract(four_bar_angles(np.radians(60.0) + eps),
                                             four_bar_angles(np.radians(60.0) - eps)) / (2 * eps) * crank_rate)
    _, b, c, d, _, _ = four_bar_points(np.radians(60.0))
    for body, rate, pivot in ((0, crank_rate, np.zeros(2)), (2, rocker_rate, d)):
        centre = system.reference_q[3 * body:3 * body + 2]
        v0[3 * body:3 * body + 3] = [-rate * (centre - pivot)[1], rate * (centre - pivot)[0], rate]
    centre = system.reference_q[3:5]
    v_b = crank_rate * np.array([-b[1], b[0]])
    v0[3:6] = [v_b[0] - coupler_rate * (centre - b)[1], v_b[1] + coupler_rate * (centre - b)[0], coupler_rate]
    h = 1e-3
    states = swing(system, scheme_parameters("generalized-alpha", rho_infinity=0.95), h, 2.0, v0=v0)
    # transmission ratio rocker/crank from the loop closure: a sin(φ − β) / (c sin(ψ − β)); index 3
    # keeps positions exact, velocities to O(h²)
    error, peak = 0.0, 0.0
    for s in states:
        crank, coupler, rocker = s.q[2], s.q[5], s.q[8]
        ratio = CRANK_M * np.sin(crank - coupler) / (ROCKER_M * np.sin(rocker - coupler))
        error = max(error, abs(s.v[8] - ratio * s.v[2]))
        peak = max(peak, abs(s.v[8]))
    assert error / peak < 2e-3
    # energy: kinetic plus gravity. ρ∞ = 0.95 dissipates next to nothing at ωh ≈ 0.01; the velocities'
    # O(h²) error makes the kinetic energy wobble, but it does not drift
    energy = np.array([0.5 * s.v @ (system.mass_diagonal * s.v) - s.q @ system.gravity_force for s in states])
    assert np.ptp(energy) / energy[0] < 5e-4
    assert abs(energy[-1] - energy[0]) / energy[0] < 1e-5
    assert abs(states[-1].q[2] - states[0].q[2]) > 2 * np.pi     # the crank went round


def test_static_equilibrium_of_a_loaded_linkage_by_virtual_work():
    k, torque = 400.0, 3.0
    system = four_bar(np.radians(250.0), spring_stiffness_N_per_m=k)
    inputs = np.array([0.0, torque])
    q, _ = static_equilibrium(system, system.reference_q, inputs)
    best = minimize_scalar(lambda phi: four_bar_potential_J(phi, torque, k), bounds=(np.radians(200.0), np.radians(330.0)), method="bounded",
                           options={"xatol": 1e-12})
    assert abs(q[2] - best.x) < 1e-6
    eps = 1e-6
    slope = (four_bar_potential_J(q[2] + eps, torque, k) - four_bar_potential_J(q[2] - eps, torque, k)) / (2 * eps)
    assert abs(slope) < 1e-6        # δW = 0 at the solver's configuration
    assert np.abs(constraint_residual(system, q)).max() < 1e-12


def test_driver_force_is_the_virtual_work_balance():
    torque = 12.0
    system = four_bar(np.radians(60.0), with_driver=True)
    target = float(system.reference_q[4]) - 0.02       # the coupler middle held 2 cm lower
    q, lam = static_equilibrium(system, system.reference_q, np.array([0.0, torque]), np.array([target]))

    def middle_height(phi):
        _, b, c, _, _, _ = four_bar_points(phi)
        return (b + c)[1] / 2

    phi = brentq(lambda p: middle_height(p) - target, np.radians(30.0), np.radians(75.0), xtol=1e-14)
    eps = 1e-6
    d_potential = (four_bar_potential_J(phi + eps, torque, 0.0) - four_bar_potential_J(phi - eps, torque, 0.0)) / (2 * eps)
    d_height = (middle_height(phi + eps) - middle_height(phi - eps)) / (2 * eps)
    assert abs(q[2] - phi) < 1e-9
    assert abs(lam[-1] - (-d_potential / d_height)) < 1e-6 * abs(lam[-1])


def test_constraint_drift_over_15_seconds():
    system = four_bar(np.radians(60.0))
    stepper = Stepper(system, scheme_parameters("hht", hht_alpha=0.05))
    v0 = np.zeros(system.coordinate_count)
    state = stepper.initial_state(system.reference_q, v0, np.zeros(2))
    worst = 0.0
    for _ in range(15000):
        state = stepper.step(state, 1e-3, np.zeros(2))
        worst = max(worst, np.abs(constraint_residual(system, state.q)).max())
    assert state.time_s == pytest.approx(15.0)
    assert worst <= 1e-9
    assert abs(state.q[2] - system.reference_q[2]) > 0.1   # it moved


def test_state_save_and_restore_is_bit_identical():
    system = four_bar(np.radians(60.0))
    stepper = Stepper(system, scheme_parameters("generalized-alpha", rho_infinity=0.8))
    inputs = np.array([5.0, 2.0])
    state = stepper.initial_state(system.reference_q, np.zeros(9), inputs)
    for _ in range(50):
        state = stepper.step(state, 1e-3, inputs)
    saved = state.copy()
    for _ in range(50):
        state = stepper.step(state, 1e-3, inputs)
    fresh = Stepper(system, scheme_parameters("generalized-alpha", rho_infinity=0.8))   # a new instance
    again = saved.copy()
    for _ in range(50):
        again = fresh.step(again, 1e-3, inputs)
    for field in ("q", "v", "acceleration", "algorithmic_acceleration", "multipliers_N"):
        assert np.array_equal(getattr(state, field), getattr(again, field)), field
    assert again.time_s == state.time_s


def test_non_physical_input_is_refused_with_the_parameter_name():
    with pytest.raises(ValueError, match="mass_kg"):
        compile_system([Body("rod", 0.0, 1.0, (0.0, 0.0))], [])
    with pytest.raises(ValueError, match="inertia_kgm2"):
        compile_system([Body("rod", 1.0, -1.0, (0.0, 0.0))], [])
    with pytest.raises(ValueError, match="unknown body 'arm'"):
        compile_system([Body("rod", 1.0, 1.0, (0.0, 0.0))], [RevoluteJoint("pin", None, "arm", (0.0, 0.0))])
    with pytest.raises(ValueError, match="friction_torque_Nm"):
        compile_system([Body("rod", 1.0, 1.0, (0.0, 0.0))], [RevoluteJoint("pin", None, "rod", (0.0, 0.0), -1.0)])


def test_gravity_acts_on_every_body():
    system = four_bar(np.radians(60.0))
    f = applied_force(system, system.reference_q, np.zeros(9), np.zeros(2))
    assert f[1::3].sum() == pytest.approx(-GRAVITY_M_PER_S2 * 4.5)


def test_docstring_examples():
    import doctest

    from pantograph_fmu import track, vehicle
    from pantograph_fmu.multibody import integrator, linear, model, pantograph
    for module in (model, integrator, pantograph, linear, track, vehicle):
        failures, tried = doctest.testmod(module)
        assert tried > 0 and failures == 0, module.__name__


def test_pendulum_on_an_accelerating_base_swings_with_the_apparent_gravity():
    """The base rises with a = 3 m/s²: in its frame gravity is g + a, and the period follows."""
    amplitude, lift = np.radians(40.0), 3.0
    system = pendulum(amplitude)
    stepper = Stepper(system, scheme_parameters("generalized-alpha", rho_infinity=0.95))
    h = 1e-3
    state = stepper.initial_state(system.reference_q, np.zeros(3), NO_INPUT, base_acceleration=[0.0, lift, 0.0])
    angles = [pendulum_angle_rad(state.q)]
    for i in range(1, 4001):
        t = i * h
        state = stepper.step(state, h, NO_INPUT, base_pose=[0.0, 0.5 * lift * t * t, 0.0],
                             base_velocity=[0.0, lift * t, 0.0])
        angles.append(pendulum_angle_rad(state.q))
    assert np.abs(constraint_residual(system, state.q, base_pose=[0.0, 0.5 * lift * 16.0, 0.0])).max() < 1e-9
    period = measured_period_from_angles(np.array(angles), h)
    expected = pendulum_period_s(amplitude) * np.sqrt(GRAVITY_M_PER_S2 / (GRAVITY_M_PER_S2 + lift))
    assert period == pytest.approx(expected, rel=2e-5)


def test_a_base_moving_at_constant_velocity_changes_nothing_relative_to_it():
    system = pendulum(np.radians(40.0))
    stepper = Stepper(system, scheme_parameters("generalized-alpha", rho_infinity=0.95))
    still = stepper.initial_state(system.reference_q, np.zeros(3), NO_INPUT)
    speed = np.array([12.0, -0.5, 0.0])
    moving = stepper.initial_state(system.reference_q, np.array([12.0, -0.5, 0.0]), NO_INPUT, base_velocity=speed)
    for i in range(1, 1001):
        still = stepper.step(still, 1e-3, NO_INPUT)
        moving = stepper.step(moving, 1e-3, NO_INPUT, base_pose=speed * i * 1e-3, base_velocity=speed)
    offset = speed * 1.0
    assert np.abs(moving.q - still.q - offset).max() < 1e-9

"""Joint dry friction: a stuck joint stays put below breakaway, a slow sweep shows the predicted hysteresis."""
import numpy as np
import pytest

from multibody_mechanisms import ROD_LENGTH_M, ROD_MASS_KG, pendulum, pendulum_angle_rad
from pantograph_fmu.multibody.integrator import Stepper, scheme_parameters
from pantograph_fmu.multibody.model import GRAVITY_M_PER_S2, Body, PointForce, RevoluteJoint, SpringDamper, compile_system

SCHEME = scheme_parameters("generalized-alpha", rho_infinity=0.8)
NO_INPUT = np.zeros(0)


def tip_speeds_after(system, t_end_s, h=1e-3, friction=True):
    """Largest tip speed [m/s] over the last half of a run from rest, and the angle moved [rad]."""
    stepper = Stepper(system, SCHEME, friction=friction)
    state = stepper.initial_state(system.reference_q, np.zeros(3), NO_INPUT)
    speeds = []
    for _ in range(int(round(t_end_s / h))):
        state = stepper.step(state, h, NO_INPUT)
        speeds.append(abs(state.v[2]) * ROD_LENGTH_M)
    moved = pendulum_angle_rad(state.q) - pendulum_angle_rad(system.reference_q)
    return max(speeds[len(speeds) // 2:]), abs(moved)


def test_a_joint_below_its_breakaway_torque_stays_put():
    angle = np.radians(30.0)
    gravity_torque = ROD_MASS_KG * GRAVITY_M_PER_S2 * ROD_LENGTH_M / 2 * np.sin(angle)     # 2.45 N·m
    creep, moved = tip_speeds_after(pendulum(angle, friction_torque_Nm=1.2 * gravity_torque), 1.0)
    assert creep <= 1e-4 and moved * ROD_LENGTH_M <= 1e-4      # ≤ 0.1 mm/s, ≤ 0.1 mm in 1 s
    _, moved = tip_speeds_after(pendulum(angle, friction_torque_Nm=0.8 * gravity_torque), 1.0)
    assert moved > 0.1                                          # above breakaway it swings
    _, moved = tip_speeds_after(pendulum(angle, friction_torque_Nm=1.2 * gravity_torque), 1.0, friction=False)
    assert moved > 0.1                                          # the switch turns friction off


@pytest.mark.parametrize("angle_deg, sticks", [(0.6, True), (0.8, False)])
def test_coulomb_pin_friction_breaks_away_at_the_reaction_times_mu_r(angle_deg, sticks):
    # at rest the reaction is the weight, so the pin holds while m g d sin θ ≤ μ r m g: θ ≤ asin(μ r / d) = 0.69°
    system = pendulum(np.radians(angle_deg), friction_coefficient=0.3, pin_radius_m=0.02)
    creep, moved = tip_speeds_after(system, 0.5)
    if sticks:
        assert creep <= 1e-4 and moved <= 1e-6
    else:
        assert moved > 1e-3


def lever(friction_torque_Nm):
    """A horizontal rod on a pin at the origin, held by a vertical spring at its tip; a vertical force input at the tip."""
    rod = Body("rod", ROD_MASS_KG, ROD_MASS_KG * ROD_LENGTH_M ** 2 / 12, (ROD_LENGTH_M / 2, 0.0))
    pin = RevoluteJoint("pin", None, "rod", (0.0, 0.0), friction_torque_Nm=friction_torque_Nm)
    tip = (ROD_LENGTH_M, 0.0)
    weight_at_tip_N = ROD_MASS_KG * GRAVITY_M_PER_S2 / 2
    spring = SpringDamper("spring", None, (ROD_LENGTH_M, -1.0), "rod", tip, 2000.0, 20.0,
                          free_length_m=1.0 + weight_at_tip_N / 2000.0)
    return compile_system([rod], [pin], [spring], [PointForce("push", "rod", tip, (0.0, 1.0))])


def sweep(friction_torque_Nm, friction=True, h=2e-3, rate_N_per_s=10.0, amplitude_N=15.0):
    """Tip force and rod angle over a slow triangle 0 → +A → −A → 0 of the tip force."""
    system = lever(friction_torque_Nm)
    stepper = Stepper(system, SCHEME, friction=friction)
    state = stepper.initial_state(system.reference_q, np.zeros(3), np.zeros(1))
    period = 4 * amplitude_N / rate_N_per_s
    t = np.arange(1, int(round(period / h)) + 1) * h
    force = amplitude_N * (1 - np.abs(((t / period + 0.75) % 1.0) * 4 - 2))     # triangle starting at 0, rising
    angle = np.empty_like(t)
    for i, f in enumerate(force):
        state = stepper.step(state, h, np.array([f]))
        angle[i] = state.q[2]
    return t, force, angle


def hysteresis_width_N(force, angle, rising):
    """Mean force difference rising − falling at equal angles, where both branches slip.

    The rising branch starts from rest at 0 N and sticks until the friction torque
    is overcome (2 N here), so it is taken from 3 N on.
    """
    up = rising & (force > 3.0) & (force < 10.0)
    down = ~rising & (np.abs(force) < 10.0)
    order = np.argsort(angle[down])
    at_same_angle = np.interp(angle[up], angle[down][order], force[down][order])
    return float(np.mean(force[up] - at_same_angle))


def test_slow_sweep_shows_the_hysteresis_the_friction_torque_predicts():
    torque = 2.0
    t, force, angle = sweep(torque)
    rising = np.gradient(force) > 0
    predicted = 2 * torque / ROD_LENGTH_M          # a vertical tip force on an (almost) horizontal rod
    assert hysteresis_width_N(force, angle, rising) == pytest.approx(predicted, rel=0.03)
    _, force, angle = sweep(torque, friction=False)
    assert abs(hysteresis_width_N(force, angle, rising)) < 0.05 * predicted

"""The single-arm pantograph on the multibody core: statics by virtual work, kinematics, friction."""
import numpy as np
import pytest

from modelkit.parameters import ParameterError
from pantograph_fmu.multibody.integrator import Stepper, scheme_parameters, static_equilibrium
from pantograph_fmu.multibody.model import GRAVITY_M_PER_S2, constraint_residual
from pantograph_fmu.multibody.pantograph import (
    JOINTS, build, configuration, default_parameters, head_pitch_rad, joint_angles_rad, joint_rates_per_m,
    lower_arm_angle_for_height, static_characteristic, working_height_m)

SCHEME = scheme_parameters("hht", hht_alpha=0.05)


@pytest.fixture(scope="module")
def pantograph():
    return build(default_parameters())


def held_at(pantograph, heights):
    """Frictionless static states of the pantograph held by a rigid wire at each height."""
    held, q = pantograph.held_system, pantograph.held_system.reference_q
    out = []
    for height in heights:
        q, lam = static_equilibrium(held, q, pantograph.inputs(0.0), np.array([height]))
        out.append((q, lam))
    return out


def slow_sweep(pantograph):
    """The head held by the wire moving 1.65 -> 1.75 -> 1.65 m at 10 mm/s (2 ms steps, friction on):
    the wire's height and force at every step, and the masks of the raising and lowering passes
    through 1.66-1.74 m."""
    held = pantograph.held_system
    stepper = Stepper(held, SCHEME, friction=True)
    h, speed, duration = 2e-3, 0.01, 20.0
    t = np.arange(1, int(round(duration / h)) + 1) * h
    target = 1.65 + speed * np.minimum(t, duration - t)
    (q0, _), = held_at(pantograph, [1.65])
    state = stepper.initial_state(q0, np.zeros(held.coordinate_count), pantograph.inputs(0.0),
                                  driver_acceleration=np.zeros(1))
    force = np.empty_like(t)
    for i, z in enumerate(target):
        state = stepper.step(state, h, pantograph.inputs(0.0), np.array([z]))
        force[i] = state.multipliers_N[-1]
    window = np.abs(target - 1.7) < 0.04
    raising, lowering = window & (t < duration / 2), window & (t > duration / 2)
    return target, force, raising, lowering


def test_drive_torque_gives_the_static_contact_force_at_the_nominal_height(pantograph):
    p = pantograph.parameters
    (q, lam), = held_at(pantograph, [p["drive.nominal_working_height_m"]])
    assert lam[-1] == pytest.approx(p["drive.static_contact_force_N"], abs=1e-6)
    # the springs' static length puts the head where the pantograph was built
    assert np.abs(q - pantograph.held_system.reference_q).max() < 1e-9


@pytest.mark.parametrize("height_m", [1.0, 1.7, 2.4])
def test_static_force_is_the_virtual_work_balance_of_drive_and_weights(pantograph, height_m):
    (q, lam), = held_at(pantograph, [height_m])
    # δW = T δφ − Σ m g δz − F δW_contact = 0 with the head suspension frozen, at the solved lower-arm angle
    assert lam[-1] == pytest.approx(virtual_work_force_N(pantograph, q[2]), rel=2e-4)


def test_static_force_falls_with_the_quasi_static_stiffness_at_the_nominal_height(pantograph):
    p = pantograph.parameters
    nominal = p["drive.nominal_working_height_m"]
    force, _ = static_characteristic(pantograph, [nominal - 0.01, nominal + 0.01])
    assert (force[1] - force[0]) / 0.02 == pytest.approx(-p["drive.quasi_static_stiffness_N_per_m"], rel=0.01)


def test_head_stays_level_and_moves_near_vertically_over_the_working_range(pantograph):
    p = pantograph.parameters
    heights = np.linspace(p["working_range.lowest_m"], p["working_range.highest_m"], 15)
    states = held_at(pantograph, heights)
    pitch = np.degrees([head_pitch_rad(pantograph, q) for q, _ in states])
    contact_x = [q[3 * pantograph.system.body("head")] for q, _ in states]
    assert np.abs(pitch).max() <= 1.0
    assert np.ptp(contact_x) <= 0.01
    assert all(np.abs(constraint_residual(pantograph.held_system, q, [h])).max() < 1e-12
               for (q, _), h in zip(states, heights))


def test_slow_raising_and_lowering_shows_the_predicted_hysteresis(pantograph):
    """The wire moves the head 1.65 → 1.75 → 1.65 m at 10 mm/s; the contact force is the wire's multiplier.

    Starting and reversing make the linkage ring on the head suspension (about 2 Hz,
    a few newtons, barely damped: C = 0.5 N·s/m); averages over 1.66-1.74 m span
    many periods.
    """
    target, force, raising, lowering = slow_sweep(pantograph)
    grid = np.linspace(1.66, 1.74, 9)
    frictionless, half_width = static_characteristic(pantograph, grid)
    predicted_raising = np.interp(target[raising], grid, frictionless - half_width)
    predicted_lowering = np.interp(target[lowering], grid, frictionless + half_width)
    assert np.mean(force[raising]) == pytest.approx(np.mean(predicted_raising), abs=0.3)
    assert np.mean(force[lowering]) == pytest.approx(np.mean(predicted_lowering), abs=0.3)
    assert 2 * half_width.mean() > 9.0         # the hysteresis these bounds resolve: about 10 N


def free_run(pantograph, contact_force_N, friction, t_end_s=1.0, h=1e-3):
    """Head-pivot displacement [m] and largest head-pivot speed over the last half [m/s], from the
    nominal static state under a constant contact force."""
    system = pantograph.system
    stepper = Stepper(system, SCHEME, friction=friction)
    u = pantograph.inputs(contact_force_N)
    state = stepper.initial_state(system.reference_q, np.zeros(system.coordinate_count), u)
    support = 3 * system.body("head_support") + 1
    speeds = []
    for _ in range(int(round(t_end_s / h))):
        state = stepper.step(state, h, u)
        speeds.append(abs(state.v[support]))
    return abs(state.q[support] - system.reference_q[support]), max(speeds[len(speeds) // 2:])


def test_a_stuck_pantograph_stays_put_below_breakaway(pantograph):
    p = pantograph.parameters
    _, half_width = static_characteristic(pantograph, [p["drive.nominal_working_height_m"]])
    nominal = p["drive.static_contact_force_N"]
    # a step of the contact force makes the head ring on its suspension and the support feel up to
    # twice the step: 0.3 of the half-width keeps the peak below breakaway
    moved, creep = free_run(pantograph, nominal + 0.3 * half_width[0], friction=True)
    assert creep <= 1e-4 and moved <= 1e-4                   # ≤ 0.1 mm/s at the head's support
    moved, _ = free_run(pantograph, nominal + 1.5 * half_width[0], friction=True)
    assert moved > 1e-3
    moved, _ = free_run(pantograph, nominal + 0.3 * half_width[0], friction=False)
    assert moved > 1e-3


def test_friction_switch_and_half_width(pantograph):
    p = pantograph.parameters
    off = build(p.with_overrides({"friction.enabled": False}))
    assert not off.friction and static_characteristic(off, [1.7])[1][0] == 0.0
    torques = np.array([p[f"friction.{name}_Nm"] for name in JOINTS])
    rates = joint_rates_per_m(p, 1.7)
    assert static_characteristic(pantograph, [1.7])[1][0] == pytest.approx(torques @ np.abs(rates))
    # rates by finite differences of the joint angles against the working height
    phi = lower_arm_angle_for_height(p, 1.7)
    dphi = lower_arm_angle_for_height(p, 1.7001) - lower_arm_angle_for_height(p, 1.6999)
    assert rates == pytest.approx((joint_angles_rad(p, phi + dphi / 2) - joint_angles_rad(p, phi - dphi / 2)) / 2e-4,
                                  rel=1e-5)


def test_working_height_of_the_built_pantograph(pantograph):
    assert working_height_m(pantograph, pantograph.system.reference_q) == pytest.approx(1.7, abs=1e-12)


@pytest.mark.parametrize("name, value, message", [
    ("lower_guide_rod.length_m", 1.2, "lower_guide_rod.length_m"),
    ("upper_guide_rod.length_m", 3.5, "upper_guide_rod.length_m"),
    ("drive.nominal_working_height_m", 2.6, "drive.nominal_working_height_m"),
    ("working_range.highest_m", 3.0, "cannot be reached"),
    ("base.pivot_height_m", 0.9, "working height 1.0 m cannot be reached"),
])
def test_a_geometry_that_cannot_close_or_reach_is_refused(name, value, message):
    with pytest.raises(ValueError, match=message.replace(".", r"\.")):
        build(default_parameters().with_overrides({name: value}))


def test_non_positive_mass_is_refused_with_its_name():
    with pytest.raises(ParameterError, match="head.mass_kg"):
        default_parameters().override("head.mass_kg", 0.0)


def test_save_and_restore_through_stick_slip_is_bit_identical(pantograph):
    """A contact force swinging ±8 N at 1 Hz makes the linkage stick and slip; a restored copy continues exactly."""
    system = pantograph.system
    stepper = Stepper(system, SCHEME, friction=True)

    def force(t):
        return pantograph.inputs(110.0 + 8.0 * np.sin(2 * np.pi * t))

    state = stepper.initial_state(system.reference_q, np.zeros(system.coordinate_count), force(0.0))
    pivot_limit_Nm = pantograph.parameters["friction.lower_arm_pivot_Nm"]
    sticking_steps = 0
    for i in range(1, 1501):
        state = stepper.step(state, 1e-3, force(i * 1e-3))
        sticking_steps += abs(state.friction_torque_Nm[0]) < pivot_limit_Nm - 1e-9
        if i == 700:
            saved = state.copy()
    again = saved
    for i in range(701, 1501):
        again = stepper.step(again, 1e-3, force(i * 1e-3))
    assert 0 < sticking_steps < 1500                     # both regimes occurred
    for name in ("q", "v", "acceleration", "algorithmic_acceleration", "multipliers_N", "friction_torque_Nm"):
        assert np.array_equal(getattr(state, name), getattr(again, name)), name



def virtual_work_force_N(pantograph, phi, extra_work=0.0):
    """The wire's force by virtual work at lower-arm angle ``phi`` (head suspension frozen):
    (drive torque − Σ m g dz/dφ + extra_work) / (dW/dφ), ``extra_work`` being further generalized force along φ."""
    p = pantograph.parameters
    eps = 1e-6
    up, down = configuration(p, phi + eps), configuration(p, phi - eps)
    lift = sum(p[f"{k}.mass_kg"] * GRAVITY_M_PER_S2 * (up["centre"][k][1] - down["centre"][k][1])
               for k in up["centre"]) / (2 * eps)
    d_height = (up["points"]["contact"][1] - down["points"]["contact"][1]) / (2 * eps)
    nominal = lower_arm_angle_for_height(p, p["drive.nominal_working_height_m"])
    torque = pantograph.drive_torque_Nm - pantograph.drive_slope_Nm_per_rad * (phi - nominal)
    return (torque - lift + extra_work) / d_height


@pytest.mark.parametrize("name", ["head_force_z_N", "head_force_x_N", "upper_arm_force_z_N", "upper_arm_force_x_N",
                                  "lower_arm_force_z_N", "lower_arm_moment_Nm", "upper_arm_moment_Nm"])
def test_external_inputs_enter_the_static_force_by_their_virtual_work(pantograph, name):
    """10 N (or N·m) on a body, held at the nominal height: the wire's force against virtual work."""
    p, held = pantograph.parameters, pantograph.held_system
    height = p["drive.nominal_working_height_m"]
    q, lam = static_equilibrium(held, held.reference_q, pantograph.inputs(0.0, **{name: 10.0}), np.array([height]))
    body = name.split("_force_")[0].split("_moment_")[0]
    phi = q[2]
    eps = 1e-6
    up, down = configuration(p, phi + eps), configuration(p, phi - eps)
    if "_moment_" in name:
        rate = (up["angle"][body] - down["angle"][body]) / (2 * eps)
    else:
        axis = 0 if name.endswith("_x_N") else 1
        rate = (up["centre"][body][axis] - down["centre"][body][axis]) / (2 * eps)
    assert abs(lam[-1] - p["drive.static_contact_force_N"]) > 0.02     # the input matters (head x: little, the track is vertical)
    assert lam[-1] == pytest.approx(virtual_work_force_N(pantograph, phi, 10.0 * rate), abs=2e-3)


@pytest.mark.parametrize("name, point", [("head_electromagnetic_force_N", ("centre", "head")),
                                         ("frame_electromagnetic_force_N", ("points", "head_pivot"))])
def test_electromagnetic_inputs_enter_the_static_force_by_their_virtual_work(pantograph, name, point):
    """10 N up on the head (its centre of mass) or at the head support (the upper arm's head pivot E),
    held at the nominal height: the wire's force against virtual work; the head's is the aerodynamic
    head_force_z_N's, which acts at the same point."""
    p, held = pantograph.parameters, pantograph.held_system
    height = np.array([p["drive.nominal_working_height_m"]])
    q, lam = static_equilibrium(held, held.reference_q, pantograph.inputs(0.0, **{name: 10.0}), height)
    phi, eps = q[2], 1e-6
    up, down = configuration(p, phi + eps), configuration(p, phi - eps)
    rate = (up[point[0]][point[1]][1] - down[point[0]][point[1]][1]) / (2 * eps)
    assert lam[-1] - p["drive.static_contact_force_N"] > 5.0        # an uplift at the head adds nearly all of it
    assert lam[-1] == pytest.approx(virtual_work_force_N(pantograph, phi, 10.0 * rate), abs=2e-3)
    if name.startswith("head_"):
        _, aerodynamic = static_equilibrium(held, held.reference_q, pantograph.inputs(0.0, head_force_z_N=10.0), height)
        assert lam[-1] == pytest.approx(aerodynamic[-1], abs=1e-9)


def test_constraint_drift_of_the_pantograph_over_15_seconds_with_friction(pantograph):
    system = pantograph.system
    stepper = Stepper(system, SCHEME, friction=True)
    state = stepper.initial_state(system.reference_q, np.zeros(system.coordinate_count), pantograph.inputs(110.0))
    worst, lowest, highest = 0.0, np.inf, -np.inf
    for i in range(1, 15001):
        t = i * 1e-3
        state = stepper.step(state, 1e-3, pantograph.inputs(110.0 + 20.0 * np.sin(2 * np.pi * 0.5 * t)
                                                            + 5.0 * np.sin(2 * np.pi * 6.0 * t)))
        worst = max(worst, np.abs(constraint_residual(system, state.q)).max())
        height = working_height_m(pantograph, state.q)
        lowest, highest = min(lowest, height), max(highest, height)
    assert worst <= 1e-9
    assert highest - lowest > 0.05            # the linkage moved (±20 N against 50 N/m and friction)


def test_coulomb_pin_friction_of_the_linkage_follows_its_reactions():
    """Friction from μ r |reaction| only: the slow sweep's branches against the half-width from static reactions."""
    p = default_parameters().with_overrides(
        {**{f"friction.{name}_Nm": 0.0 for name in JOINTS}, "friction.pin_friction_coefficient": 0.15})
    pantograph = build(p)
    _, half_width = static_characteristic(pantograph, [1.7])
    assert 1.0 < half_width[0] < 20.0
    target, force, raising, lowering = slow_sweep(pantograph)
    width = np.mean(force[lowering]) - np.mean(force[raising])
    grid = np.linspace(1.66, 1.74, 9)
    frictionless, half_widths = static_characteristic(pantograph, grid)
    expected = (np.mean(np.interp(target[lowering], grid, frictionless + half_widths))
                - np.mean(np.interp(target[raising], grid, frictionless - half_widths)))
    assert width == pytest.approx(expected, rel=0.1)

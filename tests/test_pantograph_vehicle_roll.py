"""The head's roll on its left and right springs, and the pantograph's load on the car body, in the
pantograph–vehicle model (``pantograph_fmu.vehicle_model``, ``pantograph_fmu.head_roll``)."""
import math

import numpy as np
import pytest

from fmuruntime.fmustate import state_from_bytes, state_to_bytes
from pantograph_fmu.multibody.model import GRAVITY_M_PER_S2
from pantograph_fmu.multibody.pantograph import configuration, default_parameters
from pantograph_fmu.vehicle_model import INPUTS, PantographVehicleModel

H = 1e-3
HEAD_MASS_KG = 7.0


def model_with(**overrides):
    p = default_parameters().with_overrides({k.replace("__", "."): v for k, v in overrides.items()})
    return PantographVehicleModel.from_parameters(p, log=None)


def inputs(force_N=110.0, **extra):
    return {**dict.fromkeys(INPUTS, 0.0), "contact_force_N": force_N, **extra}


@pytest.fixture(scope="module")
def smooth_fixed():
    return model_with(track__smooth=True, vehicle__enabled=False, initial__use_contact_force_input=True)


def roll_history(model, state, steps, **load):
    angles = []
    for i in range(steps):
        state = model.step(state, inputs(**load), state.time_s, H)
        angles.append(model.outputs(state)["head_roll_rad"])
    return state, np.array(angles)


@pytest.mark.parametrize("lateral_m", [-0.3, 0.1, 0.25])
def test_a_lateral_contact_force_is_shared_by_the_springs_by_the_lever_rule(smooth_fixed, lateral_m):
    model, force = smooth_fixed, 110.0
    b = model.p["head.suspension_half_spacing_m"]
    state = model.initial_state(inputs(force, lateral_position_m=lateral_m), 0.0)
    for _ in range(200):                                        # and it is a state of rest
        state = model.step(state, inputs(force, lateral_position_m=lateral_m), state.time_s, H)
    out = model.outputs(state)
    weight_share = HEAD_MASS_KG * GRAVITY_M_PER_S2 / 2           # the head's own weight, central
    assert out["suspension_force_left_N"] - weight_share == pytest.approx(force * (b + lateral_m) / (2 * b), abs=1e-3)
    assert out["suspension_force_right_N"] - weight_share == pytest.approx(force * (b - lateral_m) / (2 * b),
                                                                          abs=1e-3)
    # the strip under the wire is lower on the side the force is on: y times the roll angle
    k_roll = model.p["head.suspension_stiffness_N_per_m"] * b * b
    assert out["head_roll_rad"] == pytest.approx(-lateral_m * force / k_roll, rel=1e-9)
    central = model.outputs(model.initial_state(inputs(force), 0.0))
    assert out["head_height_m"] - central["head_height_m"] == pytest.approx(-lateral_m ** 2 * force / k_roll,
                                                                           rel=1e-6)


def test_roll_natural_frequency_is_the_analytic_one_of_the_spring_pair(smooth_fixed):
    """Released from the static roll under an offset contact (the force moved to the centre): the period
    of J φ̈ + C b² φ̇ + K b² φ = 0, from the parameters."""
    model, p = smooth_fixed, smooth_fixed.p
    b, k, c, j = (p["head.suspension_half_spacing_m"], p["head.suspension_stiffness_N_per_m"],
                  p["head.suspension_damping_Ns_per_m"], p["head.roll_inertia_kgm2"])
    omega = math.sqrt(k * b * b / j)
    zeta = c * b * b / (2 * j * omega)
    expected_Hz = omega * math.sqrt(1 - zeta ** 2) / (2 * math.pi)
    state = model.initial_state(inputs(110.0, lateral_position_m=0.2), 0.0)
    _, angle = roll_history(model, state, 3000)
    up = np.nonzero((angle[:-1] < 0) & (angle[1:] >= 0))[0]
    crossings = up - angle[up] / (angle[up + 1] - angle[up])    # interpolated upward zero crossings [steps]
    measured_Hz = (len(crossings) - 1) / ((crossings[-1] - crossings[0]) * H)
    assert len(crossings) >= 10
    assert measured_Hz == pytest.approx(expected_Hz, rel=1e-3)
    assert expected_Hz == pytest.approx(3.88, abs=0.01)


def test_a_central_contact_does_not_roll_the_head():
    fixed = model_with(track__smooth=True, vehicle__enabled=False)
    state = fixed.initial_state(inputs(), 0.0)
    for i in range(300):
        state = fixed.step(state, inputs(110.0 + 8.0 * np.sin(0.05 * i)), state.time_s, H)
        out = fixed.outputs(state)
        assert out["head_roll_rad"] == 0.0 and out["suspension_force_left_N"] == out["suspension_force_right_N"]
    # on the irregular track the car body rolls and drags the head's inertia (a little relative roll), but
    # at a central contact the catenary sees the planar chain's strip height exactly
    model = model_with()
    state = model.initial_state(inputs(), 0.0)
    for i in range(300):
        state = model.step(state, inputs(110.0 + 8.0 * np.sin(0.05 * i)), state.time_s, H)
        (_, z), dz = model._contact_point(state.pantograph.q, state.pantograph.v)
        out = model.outputs(state)
        assert out["head_height_m"] == z - model.nominal_height_m and out["head_velocity_m_per_s"] == dz
    assert 0.0 < abs(out["head_roll_rad"]) < 1e-3


def test_a_rolling_moment_turns_the_head_by_its_static_angle(smooth_fixed):
    model, moment = smooth_fixed, 6.0
    k_roll = model.roll.stiffness_Nm_per_rad
    # at rest under the moment
    state = model.initial_state(inputs(head_rolling_moment_Nm=moment), 0.0)
    _, angle = roll_history(model, state, 100, head_rolling_moment_Nm=moment)
    assert np.abs(angle - moment / k_roll).max() < 1e-12
    # applied to the level head: it swings about the static angle (lightly damped: C b² is 0.15 % of critical)
    state = model.initial_state(inputs(), 0.0)
    _, angle = roll_history(model, state, 2000, head_rolling_moment_Nm=moment)
    period_steps = 1 / (model.roll.natural_frequency_Hz * H)
    whole = int(round(int(len(angle) / period_steps) * period_steps))
    assert angle[:whole].mean() == pytest.approx(moment / k_roll, rel=5e-3)
    assert angle.max() == pytest.approx(2 * moment / k_roll, rel=0.02)     # a step's overshoot


def test_the_state_with_roll_saved_and_restored_continues_bit_for_bit():
    model = model_with()                                        # everything on: friction, vehicle, track
    stagger = 0.2 * np.sin(np.arange(300) * 0.01)
    state = model.initial_state(inputs(lateral_position_m=stagger[0]), 0.0)
    for y in stagger[:100]:
        state = model.step(state, inputs(lateral_position_m=y, head_rolling_moment_Nm=2 * y), state.time_s, H)
    assert state.head_roll[0] != 0.0

    def continue_from(start):
        s, heights = start, []
        for i, y in enumerate(stagger[100:]):
            s = model.step(s, inputs(110.0 + 5 * np.sin(0.1 * i), lateral_position_m=y), s.time_s, H)
            heights.append((model.outputs(s)["head_height_m"], model.outputs(s)["head_roll_rad"]))
        return heights

    first = continue_from(state)
    assert first == continue_from(state)
    assert first == continue_from(model.state_from_fields(state_from_bytes(state_to_bytes(state))))
    assert first == continue_from(model_with().state_from_fields(state_from_bytes(state_to_bytes(state))))


# -- the pantograph's load on the car body ---------------------------------------------------------

def test_the_load_on_the_base_at_rest_is_weight_and_contact_force_with_their_moment(smooth_fixed):
    model, force = smooth_fixed, 110.0
    p = model.p
    out = model.outputs(model.initial_state(inputs(force), 0.0))
    bodies = ("lower_arm", "upper_arm", "lower_guide_rod", "upper_guide_rod", "head_support", "head")
    weight = sum(p[f"{body}.mass_kg"] for body in bodies) * GRAVITY_M_PER_S2
    assert out["base_vertical_load_N"] == pytest.approx(weight + force, rel=1e-12)
    # at the nominal height (110 N): the moment of the weights at their centres and of the force at the strip
    config = configuration(p, out["lower_arm_angle_rad"])
    moment = -sum(p[f"{body}.mass_kg"] * GRAVITY_M_PER_S2 * config["centre"][body][0] for body in bodies) \
        - force * config["points"]["contact"][0]
    assert out["base_pitching_moment_Nm"] == pytest.approx(moment, abs=2e-3)


def test_a_contact_force_change_sinks_the_car_body_by_its_static_compliance():
    """Smooth track: the contact force raised 4 N over 1 s (the head follows quasi-statically, the
    linkage stuck by friction: below its 5 N half-width), then held: the roof settles where the
    vehicle's linear stiffness puts it under the pantograph's extra load (4 N down at the strip, with
    its moment), computed by linear algebra. Without the reaction the roof stays put."""
    rise_N, ramp, hold = 4.0, 1000, 5000
    sunk = {}
    for reaction in (True, False):
        model = model_with(track__smooth=True, vehicle__pantograph_reaction=reaction,
                           initial__use_contact_force_input=True)
        state = model.initial_state(inputs(110.0), 0.0)
        heights = []
        for i in range(ramp + hold):
            state = model.step(state, inputs(110.0 + rise_N * min(1.0, (i + 1) / ramp)), state.time_s, H)
            heights.append(model.outputs(state)["base_height_m"])
        sunk[reaction] = np.mean(heights[-1000:])
        # the load on the roof is an output either way: 4 N more than at the start
        start = model.outputs(model.initial_state(inputs(110.0), 0.0))["base_vertical_load_N"]
        assert model.outputs(state)["base_vertical_load_N"] - start == pytest.approx(rise_N, abs=0.5)
    vehicle = model.vehicle
    out = model.outputs(state)
    strip_x = configuration(model.p, out["lower_arm_angle_rad"])["points"]["contact"][0]
    load = vehicle.base_load_N(np.array([0.0, -rise_N, -rise_N * strip_x, 0.0]))
    expected = vehicle.roof_row @ np.linalg.solve(vehicle.linear_stiffness_N_per_m(), load)
    assert expected < -1e-6
    assert abs(out["lower_arm_angle_rad"] - model.outputs(model.initial_state(inputs(110.0), 0.0))[
        "lower_arm_angle_rad"]) < 1e-5                           # the linkage stuck
    assert sunk[True] == pytest.approx(expected, rel=5e-3)
    assert abs(sunk[False]) < 1e-12


def test_the_head_velocity_is_the_rate_of_the_head_height_under_a_moving_stagger(smooth_fixed):
    """The contact point sweeping the rolled strip at 0.3 m/s (0.4 m of stagger over a 60 m span at
    160 km/h): the height's difference quotient against the mean of the velocities at both ends."""
    model = smooth_fixed
    t = np.arange(1, 1201) * H
    stagger = 0.2 * np.sin(2 * np.pi * 0.37 * t)               # 0.46 m/s peak
    force = 110.0 + 10.0 * np.sin(2 * np.pi * 1.3 * t)
    state = model.initial_state(inputs(force[0], lateral_position_m=0.0), 0.0)
    heights, velocities = [], []
    for f, y in zip(force, stagger):
        state = model.step(state, inputs(f, lateral_position_m=y), state.time_s, H)
        out = model.outputs(state)
        heights.append(out["head_height_m"])
        velocities.append(out["head_velocity_m_per_s"])
    heights, velocities = np.array(heights), np.array(velocities)
    quotient, mean = np.diff(heights) / H, (velocities[1:] + velocities[:-1]) / 2
    # 1e-4 of the peak velocity (without the sliding term, the contact point's lateral rate times the
    # strip's tilt, 5e-2)
    assert np.abs(quotient - mean).max() < 1e-3 * np.abs(velocities).max()

"""The pantograph–vehicle model (``pantograph_fmu.vehicle_model``) without FMI: statics, state values,
the ablation switches, and the smooth-track fixed-base case against the multibody pantograph alone."""
import numpy as np
import pytest

from modelkit.errors import ModelError
from fmuruntime.fmustate import state_from_bytes, state_to_bytes
from pantograph_fmu.multibody.integrator import Stepper, scheme_parameters
from pantograph_fmu.multibody.pantograph import default_parameters, static_characteristic
from pantograph_fmu.vehicle_model import INPUTS, PantographVehicleModel

H = 1e-3


def model_with(**overrides):
    p = default_parameters().with_overrides({k.replace("__", "."): v for k, v in overrides.items()})
    return PantographVehicleModel.from_parameters(p, log=None)


def inputs(force_N=110.0, **extra):
    return {**dict.fromkeys(INPUTS, 0.0), "contact_force_N": force_N, **extra}


def run(model, state, steps, force_N=110.0, t0=0.0):
    """The states after each step under a constant contact force, and the outputs of each."""
    out = []
    for i in range(steps):
        state = model.step(state, inputs(force_N), t0 + i * H, H)
        out.append(model.outputs(state))
    return state, out


@pytest.fixture(scope="module")
def smooth_fixed():
    return model_with(track__smooth=True, vehicle__enabled=False)


@pytest.mark.parametrize("force_N", [104.0, 110.0, 118.0])
def test_initial_state_is_the_static_equilibrium_under_the_contact_force(smooth_fixed, force_N):
    model = model_with(track__smooth=True, vehicle__enabled=False, initial__use_contact_force_input=True)
    state = model.initial_state(inputs(force_N), t=0.0)
    start = model.outputs(state)
    # the rigid-wire characteristic at that working height gives the same force
    held_force, _ = static_characteristic(model.pantograph, [start["working_height_m"]])
    assert held_force[0] == pytest.approx(force_N, abs=1e-6)
    # 110 N at the nominal working height, the nominal contact-wire height; the slope there is -50 N/m
    # (the drive's design) in series with the head suspension
    assert start["head_height_m"] == pytest.approx(start["working_height_m"] - 1.7, abs=1e-12)
    assert start["head_height_m"] == pytest.approx((110.0 - force_N) / (1 / (1 / 50.0 + 1 / 3930.0)),
                                                   rel=0.1, abs=1e-9)
    _, out = run(model, state, 300, force_N)
    assert max(abs(o["head_height_m"] - start["head_height_m"]) for o in out) < 1e-9
    assert max(abs(o["head_velocity_m_per_s"]) for o in out) < 1e-8


def test_initial_state_under_the_parameter_unless_told_to_use_the_input():
    model = model_with(track__smooth=True, vehicle__enabled=False)      # use_contact_force_input false
    state = model.initial_state(inputs(0.0), t=0.0)                     # an importer's unsolved 0 N
    assert state.contact_force_N == model.p["initial.contact_force_N"]
    held_force, _ = static_characteristic(model.pantograph, [model.outputs(state)["working_height_m"]])
    assert held_force[0] == pytest.approx(model.p["initial.contact_force_N"], abs=1e-6)


def test_smooth_track_and_fixed_base_is_the_multibody_pantograph_alone(smooth_fixed):
    model = smooth_fixed
    state = model.initial_state(inputs(), t=0.0)
    pantograph = model.pantograph
    stepper = Stepper(pantograph.system, scheme_parameters("hht", hht_alpha=model.p["solver.hht_alpha"]),
                      friction=pantograph.friction)
    alone = state.pantograph
    for i in range(400):
        force = 110.0 + 8.0 * np.sin(2 * np.pi * 3.0 * (i + 1) * H)
        state = model.step(state, inputs(force), i * H, H)
        alone = stepper.step(alone, H, pantograph.inputs(force))
        assert np.array_equal(state.pantograph.q, alone.q) and np.array_equal(state.pantograph.v, alone.v)
    assert model.outputs(state)["base_height_m"] == 0.0


def test_a_step_makes_a_new_state_and_a_saved_one_continues_bit_for_bit():
    model = model_with()                                    # everything on: friction, vehicle, irregular track
    state, _ = run(model, model.initial_state(inputs(), 0.0), 50)
    saved = state
    copies = [a.copy() for a in (saved.pantograph.q, saved.pantograph.v, saved.vehicle.q, saved.vehicle.v)]
    forces = 110.0 + 10.0 * np.sin(np.arange(100) * 0.05)

    def continue_from(start):
        s, heights = start, []
        for i, f in enumerate(forces):
            s = model.step(s, inputs(f), (50 + i) * H, H)
            heights.append(model.outputs(s)["head_height_m"])
        return s, heights

    end, first = continue_from(saved)
    for a, b in zip(copies, (saved.pantograph.q, saved.pantograph.v, saved.vehicle.q, saved.vehicle.v)):
        assert np.array_equal(a, b)                          # the saved state was not written into
    again, second = continue_from(saved)
    assert first == second
    restored = model.state_from_fields(state_from_bytes(state_to_bytes(saved)))
    _, third = continue_from(restored)
    assert first == third
    fresh = model_with()                                     # another instance of the same parameters
    _, fourth = continue_from(fresh.state_from_fields(state_from_bytes(state_to_bytes(saved))))
    assert first == fourth
    assert np.array_equal(end.pantograph.q, again.pantograph.q)


def test_friction_switch_holds_or_frees_the_linkage_under_a_small_force_change():
    """A 2 N step (4 N at the head's overshoot, the head being nearly undamped) is below the friction
    half-width (5.0 N at the nominal height): with friction the linkage sticks and only the head
    suspension gives, on average 2 N / 3930 N/m; without, the linkage gives way (towards 2 N / 50 N/m)."""
    drops, arm = {}, {}
    for friction in (True, False):
        model = model_with(track__smooth=True, vehicle__enabled=False, friction__enabled=friction,
                           initial__use_contact_force_input=True)
        state = model.initial_state(inputs(110.0), 0.0)                 # at the nominal height
        start = model.outputs(state)["lower_arm_angle_rad"]
        _, out = run(model, state, 1500, force_N=112.0)
        drops[friction] = 1.7 - np.mean([o["working_height_m"] for o in out[500:]])   # ~ 4 head periods
        arm[friction] = max(abs(o["lower_arm_angle_rad"] - start) for o in out)
    assert drops[True] == pytest.approx(2.0 / 3930.0, rel=0.05)
    assert arm[True] < 1e-6
    assert drops[False] > 20 * drops[True] and arm[False] > 1e-2


def test_vehicle_and_track_switches_move_the_base_or_not():
    def base(**overrides):
        model = model_with(**overrides)
        _, out = run(model, model.initial_state(inputs(), 0.0), 1000)
        return np.array([o["base_height_m"] for o in out]), out

    irregular, out = base()
    assert irregular.std() > 1e-4                            # the roof moves on a medium-quality track
    wheels = np.array([o["wheel_rail_force_N"] for o in out])
    assert wheels.shape == (1000, 8) and wheels.std(axis=0).min() > 100.0
    assert wheels.mean() == pytest.approx(54527.0, rel=0.01)  # the static wheel load on average
    smooth, _ = base(track__smooth=True, vehicle__pantograph_reaction=False)
    assert np.abs(smooth).max() < 1e-12                      # at rest on a flat track
    loaded, _ = base(track__smooth=True)                     # 110 N against the 107.93 N it started under
    assert 1e-7 < np.abs(loaded).max() < 1e-5
    fixed, out = base(vehicle__enabled=False)
    assert not fixed.any() and all(o["base_pitch_rad"] == 0.0 for o in out)
    other_seed, _ = base(track__seed=2)
    assert not np.allclose(other_seed, irregular)
    same_seed, _ = base()
    assert np.array_equal(same_seed, irregular)


def test_roll_inputs_leave_the_planar_chain_alone_and_inputs_are_checked(smooth_fixed):
    model = smooth_fixed
    state = model.initial_state(inputs(), 0.0)
    plain = model.step(state, inputs(), 0.0, H)
    offset = model.step(state, inputs(lateral_position_m=0.2, head_rolling_moment_Nm=5.0), 0.0, H)
    assert np.array_equal(plain.pantograph.q, offset.pantograph.q)      # heave and roll decouple
    assert offset.head_roll[0] != plain.head_roll[0] == 0.0
    lifted = model.step(state, inputs(head_force_z_N=20.0), 0.0, H)     # an aerodynamic uplift on the head
    assert model.outputs(lifted)["head_velocity_m_per_s"] > model.outputs(plain)["head_velocity_m_per_s"]
    with pytest.raises(ModelError, match="lateral_position_m"):
        model.step(state, inputs(lateral_position_m=float("nan")), 0.0, H)
    with pytest.raises(ModelError, match="frame_electromagnetic_force_N"):
        model.step(state, inputs(frame_electromagnetic_force_N=float("nan")), 0.0, H)
    with pytest.raises(ModelError, match="contact_force_N"):
        model.step(state, inputs(float("inf")), 0.0, H)


def test_bad_parameters_are_refused_with_their_names():
    with pytest.raises(ModelError, match="working height"):
        model_with(lower_arm__length_m=0.6)
    with pytest.raises(ModelError, match="vehicle.wheelbase_m"):
        model_with(vehicle__wheelbase_m=25.0)


def test_a_force_outside_the_working_range_continues_the_heights_and_cannot_start():
    """What an initialization loop may try: heights monotone and continuous through the range's ends."""
    model = model_with(track__smooth=True, vehicle__enabled=False, initial__use_contact_force_input=True)
    (top_N, bottom_N), _ = model.working_range_forces(model._pantograph_inputs(inputs(0.0), 0.0)[0])
    heights = [model.outputs(model.initial_state(inputs(f), 0.0))["head_height_m"]
               for f in (0.0, top_N - 1e-6, top_N + 1e-6, bottom_N - 1e-6, bottom_N + 1e-6, 300.0)]
    assert heights[1] == pytest.approx(heights[2], abs=1e-7) and heights[3] == pytest.approx(heights[4], abs=1e-7)
    assert heights == sorted(heights, reverse=True)
    assert heights[2] == pytest.approx(2.4 - 1.7, abs=1e-6) and heights[3] == pytest.approx(1.0 - 1.7, abs=1e-6)
    with pytest.raises(ModelError, match="above its working range"):
        model.step(model.initial_state(inputs(0.0), 0.0), inputs(0.0), 0.0, H)


def test_the_working_range_moves_with_the_external_loads():
    """The air's lift on the head (some 25 N at 160 km/h) raises the force the range's ends hold by
    as much: a master's initialization loop then finds the equilibrium under the loads, inside the range."""
    model = model_with(track__smooth=True, vehicle__enabled=False, initial__use_contact_force_input=True)
    lift = 25.0
    unloaded = model.working_range_forces(model._pantograph_inputs(inputs(0.0), 0.0)[0])
    loaded = model.working_range_forces(model._pantograph_inputs(inputs(0.0, head_force_z_N=lift), 0.0)[0])
    assert np.allclose(np.subtract(loaded[0], unloaded[0]), lift, atol=1e-3)   # at the head: virtual work 1:1
    assert np.allclose(loaded[1], unloaded[1], rtol=1e-3)      # the stiffness is the linkage's
    at_nominal = model.outputs(model.initial_state(inputs(110.0 + lift, head_force_z_N=lift), 0.0))
    assert at_nominal["working_height_m"] == pytest.approx(1.7, abs=1e-6)
    # beyond the loaded range's top the heights continue from its end (2.4 m), and a step is refused
    above = model.outputs(model.initial_state(inputs(loaded[0][0] - 1.0, head_force_z_N=lift), 0.0))
    assert above["working_height_m"] > 2.4


def test_an_initialization_loops_trials_give_a_fresh_models_states_bit_for_bit():
    """A model asked for many initial states (a master's initialization loop: forces inside and outside the
    working range, loads, times) keeps the working ranges it found and the vehicle at rest for a time:
    each state is a fresh model's, bit for bit."""
    loop = model_with(initial__use_contact_force_input=True)
    lift = 25.0
    (top_N, bottom_N), _ = loop.working_range_forces(loop._pantograph_inputs(inputs(0.0, head_force_z_N=lift),
                                                                             0.0)[0])
    trials = [(0.0, 0.0, 0.0), (151.5, lift, 0.0), (135.0, lift, 0.0), (135.0, lift + 1e-6, 0.0),
              (132.0, lift - 2e-6, 0.0), (top_N + 1e-6, lift, 0.0), (top_N + 1e-3, lift, 0.0),
              (bottom_N - 1e-3, lift, 0.0), (bottom_N + 1e-6, lift, 0.0), (4650.0, lift, 0.0),
              (120.0, 0.0, 0.0), (135.0, lift, 0.5), (133.0, lift, 0.5)]
    for force_N, load_N, t in trials:
        got = loop.initial_state(inputs(force_N, head_force_z_N=load_N), t)
        fresh = model_with(initial__use_contact_force_input=True).initial_state(
            inputs(force_N, head_force_z_N=load_N), t)
        assert np.array_equal(got.values, fresh.values), (force_N, load_N, t)
        assert (got.beyond_range_m, got.time_s) == (fresh.beyond_range_m, fresh.time_s)


def test_a_force_beyond_the_range_is_held_at_its_end_where_the_characteristic_has_a_maximum():
    """With a weak drive the static force rises to a maximum inside the working range (at 5 N/m: 111.40 N
    at 1.2 m against 111.17 N at its lowest, 1.0 m), so a force above the lowest end's has an equilibrium
    inside the range although the range does not hold it: it is held at the range's end all the same,
    after a trial under other loads too (a shortcut that tried the equilibrium under the force first
    kept it, found in review)."""
    weak = dict(initial__use_contact_force_input=True, drive__quasi_static_stiffness_N_per_m=5.0)
    loop = model_with(**weak)
    loop.initial_state(inputs(106.0), 0.0)
    got = loop.initial_state(inputs(111.0, head_force_z_N=-0.2), 0.0)
    fresh = model_with(**weak).initial_state(inputs(111.0, head_force_z_N=-0.2), 0.0)
    assert np.array_equal(got.values, fresh.values)
    assert got.beyond_range_m == fresh.beyond_range_m > 0.0


def test_the_vehicle_starts_moving_with_the_track_without_an_impact():
    """At rest on rails that rise under the running wheels at up to ~0.1 m/s, the wheelsets would be
    struck (wheels lifting, 240 kN peaks); started quasi-statically they stay near the static load."""
    model = model_with()
    state = model.initial_state(inputs(), 0.0)
    start = model.outputs(state)
    _, out = run(model, state, 300)
    wheels = np.array([o["wheel_rail_force_N"] for o in out])
    static = model.vehicle.static_wheel_load_N
    assert 0.75 * static < wheels.min() and wheels.max() < 1.25 * static
    # the base moves on at the quasi-static rate it started with (the first step's mean velocity)
    first = (out[0]["base_height_m"] - start["base_height_m"]) / H
    assert start["base_velocity_m_per_s"] != 0.0
    assert first == pytest.approx(start["base_velocity_m_per_s"], rel=0.05)

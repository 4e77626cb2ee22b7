"""PantographVehicle.fmu through fmpy: model description, FMU state, bad parameters, variable step size."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from pantograph_fmu.multibody.pantograph import default_parameters
from pantograph_fmu.vehicle_model import INPUTS, PantographVehicleModel
from test_fmus import FMI_ERROR, Instance

MODEL = "PantographVehicle"
H = 1e-3


@pytest.fixture(scope="module")
def fmus(built_fmus):
    path = built_fmus[MODEL]
    return {MODEL: (path, extract(str(path)), read_model_description(str(path)))}


def force_at(t: float) -> float:
    """A contact force that keeps the pantograph moving: 110 N with 2 and 7 Hz parts."""
    return 110.0 + 8.0 * np.sin(2 * np.pi * 2.0 * t) + 3.0 * np.sin(2 * np.pi * 7.0 * t)


def drive(inst: Instance, steps, h: float = H) -> list[np.ndarray]:
    record = []
    for _ in range(steps):
        inst.set({"contact_force_N": force_at(inst.t + h)})
        inst.step(h)
        record.append(inst.outputs())
    return record


@pytest.fixture
def running(fmus):
    inst = Instance(fmus, MODEL)
    inst.initialize({})
    inst.fmu.exitInitializationMode()
    yield inst
    inst.close()


def test_model_description(fmus):
    path, _, md = fmus[MODEL]
    assert validate_fmu(str(path)) == []
    assert md.coSimulation.modelIdentifier == MODEL
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    v = {x.name: x for x in md.modelVariables}
    # the catenary side of the EN 50318 Pantograph FMU, and the lateral position
    for name, causality, unit in [("contact_force_N", "input", "N"), ("lateral_position_m", "input", "m"),
                                  ("head_height_m", "output", "m"), ("head_velocity_m_per_s", "output", "m/s"),
                                  ("pantograph_position_m", "output", "m"), ("speed_m_per_s", "output", "m/s"),
                                  ("head_moment_Nm", "input", "N.m"), ("wheel_rail_force_N[8]", "output", "N"),
                                  ("working_height_m", "output", "m"), ("base_pitch_rad", "output", "rad"),
                                  ("head_electromagnetic_force_N", "input", "N"),
                                  ("frame_electromagnetic_force_N", "input", "N"),
                                  ("head_rolling_moment_Nm", "input", "N.m"), ("head_roll_rad", "output", "rad"),
                                  ("suspension_force_left_N", "output", "N"), ("base_vertical_load_N", "output", "N"),
                                  ("base_pitching_moment_Nm", "output", "N.m")]:
        assert v[name].causality == causality and v[name].unit == unit, name
    for body in ("head", "upper_arm", "lower_arm"):
        assert all(f"{body}_{kind}" in v for kind in ("force_x_N", "force_z_N", "moment_Nm"))
    # every entry of the parameter file, the switches with their types
    assert all(name in v and v[name].causality == "parameter" for name in default_parameters())
    assert v["friction.enabled"].type == v["vehicle.enabled"].type == v["track.smooth"].type == "Boolean"
    assert v["vehicle.pantograph_reaction"].type == "Boolean"
    assert v["track.seed"].type == "Integer" and v["run.speed_kmh"].unit == "km/h"
    assert float(v["contact_force_N"].start) == default_parameters()["initial.contact_force_N"]


def test_starts_at_rest_under_the_initial_force_whatever_the_input(fmus):
    inst = Instance(fmus, MODEL)
    inst.initialize({"contact_force_N": 0.0, "track.smooth": True})    # an importer's unsolved loop
    # under initial.contact_force_N, the static contact at the EN 50318 catenary's first support: ~ 4 cm up
    assert inst.get("head_height_m") == pytest.approx(0.041, abs=1e-3)
    inst.set({"initial.use_contact_force_input": True, "contact_force_N": 110.0})
    assert abs(inst.get("head_height_m")) < 1e-9                       # the nominal force at the nominal height
    inst.set({"contact_force_N": 120.0})
    assert inst.get("head_height_m") < -0.1                            # pushed down 10 N at ~ 50 N/m
    inst.close()


@pytest.mark.parametrize("serialized", [False, True])
def test_fmu_state_round_trip_is_bit_identical(running, serialized):
    inst = running
    drive(inst, 60)
    state = inst.fmu.getFMUstate()
    if serialized:
        blob = inst.fmu.serializeFMUstate(state)
        inst.fmu.freeFMUstate(state)
        state = inst.fmu.deSerializeFMUstate(blob)
    t = inst.t
    first = drive(inst, 60)
    for _ in range(2):   # restoring twice: continuing does not change the saved state
        inst.fmu.setFMUstate(state)
        inst.t = t
        assert np.array_equal(np.array(drive(inst, 60)), np.array(first))
    inst.fmu.freeFMUstate(state)
    assert np.std([o[0] for o in first]) > 0          # it moved (the head height is the first output)


@pytest.mark.parametrize("name, value, words", [
    ("head.mass_kg", 0.0, "parameter 'head.mass_kg' must be positive"),
    ("vehicle.primary_stiffness_N_per_m", -1.0, "parameter 'vehicle.primary_stiffness_N_per_m' must be positive"),
    ("track.seed", -3, "parameter 'track.seed' must be >= 0"),
    ("lower_arm.length_m", 0.6, "working height"),
])
def test_bad_parameter_is_refused_with_its_name(fmus, name, value, words):
    inst = Instance(fmus, MODEL)
    inst.initialize({name: value})
    with pytest.raises(FMICallException) as err:
        inst.fmu.exitInitializationMode()
    assert err.value.status >= FMI_ERROR
    assert any(words in m for m in inst.errors()), inst.messages
    inst.close()


def test_variable_step_size_matches_the_model_stepped_alike(running):
    inst = running
    steps = [H, H / 2, H / 2, 2 * H, H, H / 4]
    model = PantographVehicleModel.from_parameters(default_parameters(), log=None)
    state = model.initial_state({**dict.fromkeys(INPUTS, 0.0), "contact_force_N": 110.0}, 0.0)
    t = 0.0
    for h in steps:
        force = force_at(t + h)
        inst.set({"contact_force_N": force})
        inst.step(h)
        state = model.step(state, {**dict.fromkeys(INPUTS, 0.0), "contact_force_N": force}, t, h)
        t += h
    assert inst.get("pantograph_position_m") == pytest.approx(160 / 3.6 * sum(steps), rel=1e-12)
    expected = model.outputs(state)
    for name in ("head_height_m", "head_velocity_m_per_s", "base_height_m", "working_height_m"):
        assert inst.get(name) == expected[name], name     # the bundled copy of the same code, bit for bit
    assert inst.errors() == []


# -- the scenario ------------------------------------------------------------------------------------
SCENARIO = "multibody_160kmh.ssd"


def test_scenario_runs_from_static_contact(project_tree, tmp_path):
    """Two seconds of the scenario on a 4-span catenary (the fast suite's share of the 600 m run): the
    master's initialization loop finds the static contact, and the force stays sound."""
    from pantocat.cosim import run_scenario

    report = run_scenario(project_tree / "scenarios" / SCENARIO, tmp_path, stop_time=2.0, progress=False,
                          overrides={"Catenary.geometry.n_spans": 4})
    assert report["complete"] and report["rejected_steps"] == 0 and report["speed_kmh"] == 160.0
    assert report["iterations_per_step"]["max"] <= 5
    run = pd.read_csv(tmp_path / "results.csv")
    force, head = run["Catenary.contact_force_N"].to_numpy(), run["PantographVehicle.head_height_m"].to_numpy()
    # static contact at the first support: the wire is ~2.6 kN/m stiff there, the pantograph ~50 N/m, so
    # the head stands ~ 4 cm up, a few N below the 110 N it has at the nominal height
    assert 100.0 < force[0] < 110.0 and 0.03 < head[0] < 0.05
    assert run["PantographVehicle.pantograph_position_m"].iloc[-1] == pytest.approx(2.0 * 160 / 3.6, rel=1e-9)
    assert force.min() > 0.0 and 90.0 < force.mean() < 125.0


@pytest.mark.slow
@pytest.mark.parametrize("smooth", [False, True])
def test_scenario_600_m_statistics_are_physically_sound(project_tree, tmp_path, smooth):
    """The whole run (13.5 s, a few minutes): mean near the static force, no contact loss on a smooth track."""
    from pantocat.cosim import run_scenario

    overrides = {"PantographVehicle.track.smooth": True} if smooth else {}
    report = run_scenario(project_tree / "scenarios" / SCENARIO, tmp_path, progress=False, overrides=overrides)
    stats = report["en50318"]["statistics"]
    assert report["complete"] and stats["mean_N"] == pytest.approx(110.0, abs=8.0)
    assert 5.0 < stats["std_N"] < 40.0
    if smooth:
        assert stats["contact_loss_percent"] == 0.0

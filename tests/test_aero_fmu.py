"""Aerodynamics.fmu through fmpy: model description (direct feedthrough, units, the table inside), the loads
of the model, inputs read at the same instant, FMU state, variable step size, refused parameters and tables."""
from __future__ import annotations

import os
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from aero_fmu.model import INPUTS, AerodynamicModel
from aero_fmu.parameters import default_parameters
from aero_fmu.parts import LOADS
from pantograph_fmu.vehicle_model import INPUTS as PANTOGRAPH_VEHICLE_INPUTS
from test_fmus import FMI_ERROR, Instance

MODEL = "Aerodynamics"
TABLE = "resources/python-bundle/aero_fmu/aerodynamics_table.csv"
H = 1e-3


@pytest.fixture(scope="module")
def fmu_path(built_fmus):
    return built_fmus[MODEL]


@pytest.fixture(scope="module")
def fmus(fmu_path):
    return {MODEL: (fmu_path, extract(str(fmu_path)), read_model_description(str(fmu_path)))}


@pytest.fixture(scope="module")
def model(fmu_path, tmp_path_factory):
    """The working tree's model on the FMU's own table."""
    folder = tmp_path_factory.mktemp("aero_table")
    with zipfile.ZipFile(fmu_path) as zf:
        (folder / "table.csv").write_bytes(zf.read(TABLE))
    return AerodynamicModel.from_parameters(default_parameters(), None, folder / "table.csv")


@pytest.fixture
def running(fmus):
    inst = Instance(fmus, MODEL)
    inst.initialize({"speed_m_per_s": 40.0, "working_height_m": 1.6})
    inst.fmu.exitInitializationMode()
    yield inst
    inst.close()


def inputs(speed, wind=0.0, height=1.7):
    return dict(zip(INPUTS, (speed, wind, height)))


def test_model_description(fmus):
    path, _, md = fmus[MODEL]
    assert validate_fmu(str(path)) == []
    cosim = md.coSimulation
    assert cosim.modelIdentifier == MODEL and cosim.canGetAndSetFMUstate and cosim.canSerializeFMUstate
    assert cosim.canHandleVariableCommunicationStepSize
    v = {x.name: x for x in md.modelVariables}
    assert [x.name for x in md.modelVariables if x.causality == "input"] == list(INPUTS)
    assert [x.name for x in md.modelVariables if x.causality == "output"] == list(LOADS)
    for name in INPUTS:
        assert v[name].unit == "m/s" if name.endswith("per_s") else v[name].unit == "m"
    for name in LOADS:
        assert v[name].unit == ("N.m" if name.endswith("Nm") else "N") and v[name].description
    # every parameter of the file, with its source as description
    assert {x.name for x in md.modelVariables if x.causality == "parameter"} == {
        n if not isinstance(default_parameters()[n], list) else f"{n}[1]" for n in default_parameters()} | {
        f"calibration.{n}[{i}]" for n in ("speeds_kmh", "contact_forces_N") for i in (2, 3)}
    assert v["operation.air_density_kg_per_m3"].unit == "kg/m3" and "ISA" in v["operation.air_density_kg_per_m3"].description
    assert v["operation.knee_leading"].type == "Boolean"
    # direct feedthrough: each output depends on the three inputs
    for unknown in md.outputs:
        assert sorted(d.name for d in unknown.dependencies) == sorted(INPUTS), unknown.variable.name


def test_the_outputs_connect_name_to_name_to_the_pantograph_vehicle():
    assert set(LOADS) <= set(PANTOGRAPH_VEHICLE_INPUTS)


def test_the_table_travels_inside(fmu_path):
    with zipfile.ZipFile(fmu_path) as zf:
        text = zf.read(TABLE).decode()
        assert TABLE.replace("resources/", "") in zf.read("resources/python-bundle/BUNDLE.json").decode() or \
            "aero_fmu/aerodynamics_table.csv" in zf.read("resources/python-bundle/BUNDLE.json").decode()
    assert text.startswith("# aero_fmu force table") and "residual" in text


def test_the_fmu_gives_the_models_loads_and_follows_its_inputs_at_once(running, model):
    """Direct feedthrough: after setReal, getReal gives the loads for the new inputs without a doStep."""
    expected = model.outputs(model.initial_state(inputs(40.0, height=1.6), 0.0))
    assert running.outputs().tolist() == [expected[n] for n in LOADS]
    running.set({"speed_m_per_s": 160 / 3.6, "head_wind_speed_m_per_s": 2.0, "working_height_m": 1.85})
    at_once = model.outputs(model.initial_state(inputs(160 / 3.6, 2.0, 1.85), 0.0))
    assert running.outputs().tolist() == [at_once[n] for n in LOADS]
    running.step()
    assert running.outputs().tolist() == [at_once[n] for n in LOADS]      # the same inputs at the step's end


def test_fmu_state_round_trip_is_bit_identical(running):
    def drive(steps):
        record = []
        for k in range(steps):
            running.set({"speed_m_per_s": 30.0 + k, "working_height_m": 1.5 + 0.01 * k})
            running.step()
            record.append(running.outputs())
        return np.array(record)

    drive(3)
    running.set({"speed_m_per_s": 55.0})           # an input set after the step: the saved state has it
    saved = running.fmu.getFMUstate()
    blob = running.fmu.serializeFMUstate(saved)
    t, now = running.t, running.outputs()
    first = drive(4)
    for state in (saved, running.fmu.deSerializeFMUstate(blob)):
        running.fmu.setFMUstate(state)
        running.t = t
        assert np.array_equal(running.outputs(), now)
        assert np.array_equal(drive(4), first)
    running.fmu.freeFMUstate(saved)


def test_variable_step_size(running, model):
    for h in (H, H / 2, 5 * H, 0.1):
        running.set({"speed_m_per_s": 20.0 / h ** 0.1})
        running.step(h)
        expected = model.outputs(model.initial_state(inputs(20.0 / h ** 0.1, height=1.6), 0.0))
        assert running.outputs().tolist() == [expected[n] for n in LOADS]
    assert running.errors() == []


def test_beyond_the_table_a_warning_is_logged_once(running):
    for k in range(3):
        running.set({"speed_m_per_s": 90.0 + k})
        running.step()
    warnings = [m for s, _, m in running.messages if "beyond the force table" in m]
    assert len(warnings) == 1 and "v^2 law" in warnings[0]


@pytest.mark.parametrize("name, value, words", [
    ("operation.air_density_kg_per_m3", -1.0, "parameter 'operation.air_density_kg_per_m3' must be positive"),
    ("operation.lift_factor", -0.5, "parameter 'operation.lift_factor' must be >= 0"),
    ("head.drag_coefficient", 1.0, "the force table was built from other parameters"),
])
def test_bad_parameter_is_refused_with_its_name(fmus, name, value, words):
    inst = Instance(fmus, MODEL)
    inst.initialize({name: value})
    with pytest.raises(FMICallException) as err:
        inst.fmu.exitInitializationMode()
    assert err.value.status >= FMI_ERROR
    assert any(words in m and m.startswith("aerodynamics: exitInitializationMode") for m in inst.errors()), \
        inst.messages
    inst.close()


def test_a_non_finite_input_is_refused_with_its_name(running):
    running.set({"working_height_m": float("nan")})
    with pytest.raises(FMICallException):
        running.step()
    assert any("working_height_m = nan is not a finite number" in m for m in running.errors())


# What a host without pantocat sees: the FMU run by fmpy in a fresh interpreter in which the project's
# other model packages cannot be imported (the FMU carries aero_fmu, modelkit and fmuruntime only).
ISOLATED_RUN = """
import sys
for name in ("pantograph_fmu", "catenary_fmu", "em_fmu", "aero_fmu", "pantocat"):
    sys.modules[name] = None
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException
messages = []
def logger(env, instance, status, category, message):
    messages.append(message.decode())
try:
    result = simulate_fmu(sys.argv[1], stop_time=0.003, step_size=0.001, output_interval=0.001, logger=logger,
                          debug_logging=True, start_values={"speed_m_per_s": 44.0, "working_height_m": 1.7})
    print("head_force_z_N", result["head_force_z_N"][-1])
except FMICallException as err:
    print("refused", err.status)
print("\\n".join(messages))
"""


def run_isolated(fmu_or_folder) -> str:
    run = subprocess.run([sys.executable, "-c", ISOLATED_RUN, str(fmu_or_folder)], capture_output=True, text=True,
                         env={**os.environ, "PANTOCAT_FMU_CACHE": "off"})
    return run.stdout + run.stderr


def test_the_fmu_runs_without_the_projects_other_packages(fmu_path, model):
    out = run_isolated(fmu_path)
    expected = model.outputs(model.initial_state(inputs(44.0), 0.0))["head_force_z_N"]
    assert f"head_force_z_N {expected!r}" in out, out


def test_a_table_that_does_not_parse_is_refused_with_file_and_row(fmu_path, tmp_path):
    """The FMU, its table damaged in row 60 (repacked), in a fresh host: the log names the file and the row."""
    damaged = tmp_path / "Aerodynamics.fmu"
    with zipfile.ZipFile(fmu_path) as zin, zipfile.ZipFile(damaged, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == TABLE:
                lines = data.decode().splitlines()
                fields = lines[59].split(",")
                lines[59] = ",".join([fields[0], "oops", *fields[2:]])
                data = ("\n".join(lines) + "\n").encode()
            zout.writestr(item, data)
    out = run_isolated(damaged)
    assert "refused" in out, out
    assert "aerodynamics_table.csv, row 60: not a number in '0,oops" in out, out

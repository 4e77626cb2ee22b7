"""Electromagnetics.fmu through fmpy: model description, direct feedthrough, FMU state, variable step size,
its force table inside, bad parameters and bad tables refused naming the parameter, the file and the row."""
from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from em_fmu.model import INPUTS, OUTPUTS, ElectromagneticModel
from em_fmu.parameters import default_parameters
from pantocat import fmubuild
from test_fmus import FMI_ERROR, Instance

MODEL = "Electromagnetics"
TABLE = "resources/python-bundle/em_fmu/force_table.csv"
H = 1e-3


@pytest.fixture(scope="module")
def fmus(built_fmus):
    path = built_fmus[MODEL]
    return {MODEL: (path, extract(str(path)), read_model_description(str(path)))}


@pytest.fixture(scope="module")
def table_file(fmus, tmp_path_factory):
    """The table the FMU carries, as a file of its own."""
    file = tmp_path_factory.mktemp("em_table") / "force_table.csv"
    with zipfile.ZipFile(fmus[MODEL][0]) as zf:
        file.write_bytes(zf.read(TABLE))
    return file


class Log:
    def info(self, message):
        pass

    def warn_once(self, key, message):
        pass


def host_model(table_file, **overrides):
    """The model outside the FMU, on the FMU's own table."""
    return ElectromagneticModel.from_parameters(default_parameters().with_overrides(overrides), Log(), table_file)


def load(model, height, lateral, current=0.0):
    state = model.initial_state({"working_height_m": height, "lateral_position_m": lateral,
                                 "train_current_A": current}, t=0.0)
    return [model.outputs(state)[name] for name in OUTPUTS]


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
    cosim = md.coSimulation
    assert cosim.canGetAndSetFMUstate and cosim.canSerializeFMUstate and cosim.canHandleVariableCommunicationStepSize
    v = {x.name: x for x in md.modelVariables}
    for name, causality, unit in [("working_height_m", "input", "m"), ("lateral_position_m", "input", "m"),
                                  ("train_current_A", "input", "A"), ("head_force_N", "output", "N"),
                                  ("head_rolling_moment_Nm", "output", "N.m"), ("frame_force_N", "output", "N"),
                                  ("current.rated_current_A", "parameter", "A"),
                                  ("head.strip_resistance_ohm_per_m", "parameter", "Ohm/m")]:
        assert v[name].causality == causality and v[name].unit == unit, name
    assert all(name in v and v[name].causality == "parameter" for name in default_parameters())
    assert all(x.description for x in md.modelVariables)
    assert float(v["train_current_A"].start) == default_parameters()["current.rated_current_A"]
    # direct feedthrough: every output on the three inputs of the same instant
    assert {u.variable.name: [d.name for d in u.dependencies] for u in md.outputs} == \
        {name: list(INPUTS) for name in OUTPUTS}
    assert all(set(INPUTS) <= {d.name for d in u.dependencies} for u in md.initialUnknowns)


def test_the_fmu_carries_its_table_and_no_other_model(fmus, table_file):
    with zipfile.ZipFile(fmus[MODEL][0]) as zf:
        info = json.loads(zf.read("resources/python-bundle/BUNDLE.json"))
        assert {"documentation/index.html", "resources/requirements.txt", f"binaries/linux64/{MODEL}.so"} <= \
            set(zf.namelist())
    assert info["packages"] == ["em_fmu", "modelkit", "fmuruntime"] and "em_fmu/force_table.csv" in info["manifest"]
    text = table_file.read_text()
    assert "# parameter head.strip_count = 2" in text and "[N/A^2]" in text


def test_outputs_are_the_table_times_the_current_squared(fmus, table_file):
    model = host_model(table_file)
    inst = Instance(fmus, MODEL)
    inst.initialize({"working_height_m": 1.63, "lateral_position_m": 0.17})
    fmu_load = [inst.get(name) for name in OUTPUTS]
    assert fmu_load == load(model, 1.63, 0.17)         # the same table, the same interpolation
    assert fmu_load[0] == pytest.approx(0.12, abs=0.01)  # ~ +0.12 N at 1 kA (the em_fmu README's table)
    # the mirror image: the same force, the moment reversed (but for the contact wire's slope, a
    # per-mille effect on the head; the frame's arms are not symmetric)
    inst.set({"lateral_position_m": -0.17})
    mirrored = [inst.get(name) for name in OUTPUTS]
    assert mirrored[0] == pytest.approx(fmu_load[0], rel=1e-3)
    assert mirrored[1] == pytest.approx(-fmu_load[1], rel=1e-3) and fmu_load[1] > 0
    inst.set({"lateral_position_m": 0.0})
    assert abs(inst.get("head_rolling_moment_Nm")) < 1e-3 * abs(fmu_load[1])   # no moment for a central contact
    inst.set({"current.use_current_input": True, "train_current_A": 3000.0, "lateral_position_m": 0.17})
    tripled = [inst.get(name) for name in OUTPUTS]
    assert np.allclose(tripled, 9 * np.array(fmu_load), rtol=1e-12, atol=0)
    inst.close()


def test_an_input_set_while_stepping_reaches_the_outputs_at_once(running, table_file):
    model = host_model(table_file)
    inst = running
    inst.set({"working_height_m": 1.4, "lateral_position_m": 0.3})
    inst.step()
    assert [inst.get(name) for name in OUTPUTS] == load(model, 1.4, 0.3)
    inst.set({"working_height_m": 2.1, "lateral_position_m": -0.25})   # no doStep
    assert [inst.get(name) for name in OUTPUTS] == load(model, 2.1, -0.25)


def drive(inst, steps, h=H):
    record = []
    for _ in range(steps):
        t = inst.t + h
        inst.set({"working_height_m": 1.7 + 0.2 * math.sin(9.0 * t), "lateral_position_m": 0.3 * math.sin(20.0 * t)})
        inst.step(h)
        record.append(inst.outputs())
    return np.array(record)


@pytest.mark.parametrize("serialized", [False, True])
def test_fmu_state_round_trip_is_bit_identical(running, serialized):
    inst = running
    drive(inst, 20)
    inst.set({"lateral_position_m": 0.05})   # an input set, the outputs not read yet: saved so
    state = inst.fmu.getFMUstate()
    if serialized:
        blob = inst.fmu.serializeFMUstate(state)
        inst.fmu.freeFMUstate(state)
        state = inst.fmu.deSerializeFMUstate(blob)
    t = inst.t
    first = np.concatenate([[inst.outputs()], drive(inst, 20)])
    for _ in range(2):
        inst.set({"lateral_position_m": -0.4})
        inst.fmu.setFMUstate(state)
        inst.t = t
        assert np.array_equal(np.concatenate([[inst.outputs()], drive(inst, 20)]), first)
    inst.fmu.freeFMUstate(state)
    assert np.std(first[:, 1]) > 0   # the moment moved


def test_variable_step_size(running, table_file):
    model = host_model(table_file)
    inst = running
    for h in (H, H / 2, 3 * H, H / 7):
        inst.set({"working_height_m": 1.2 + 100 * h, "lateral_position_m": -0.1})
        inst.step(h)
        assert [inst.get(name) for name in OUTPUTS] == load(model, 1.2 + 100 * h, -0.1)
    assert inst.t == pytest.approx(H * (1 + 0.5 + 3 + 1 / 7))


@pytest.mark.parametrize("name, value, words", [
    ("current.rated_current_A", -5.0, "parameter 'current.rated_current_A' must be >= 0"),
    ("current.fraction_from_behind", 1.5, "parameter 'current.fraction_from_behind' must be <= 1"),
    ("head.strip_count", 1, "force_table.csv, row {row}: the force table was built with head.strip_count = 2, "
                            "the parameters give 1: rebuild it"),
])
def test_bad_parameter_is_refused_with_its_name(fmus, table_file, name, value, words):
    rows = table_file.read_text().splitlines()
    row = 1 + next(k for k, line in enumerate(rows) if line.startswith("# parameter head.strip_count = "))
    inst = Instance(fmus, MODEL)
    inst.initialize({name: value})
    with pytest.raises(FMICallException) as err:
        inst.fmu.exitInitializationMode()
    assert err.value.status >= FMI_ERROR
    assert any(words.format(row=row) in m for m in inst.errors()), inst.messages
    inst.close()


def test_a_non_finite_input_is_refused_with_its_name(running):
    running.set({"lateral_position_m": math.nan})
    with pytest.raises(FMICallException):
        running.step()
    assert any("lateral_position_m = nan is not a finite number" in m for m in running.errors()), running.messages


# An FMU whose table does not parse: built like the real one, with a table one row of which is broken.
BROKEN_ROW = 40


def write_broken_table(file) -> None:
    from em_fmu.table import write_default_table

    write_default_table(file)
    lines = Path(file).read_text().splitlines()
    lines[BROKEN_ROW - 1] = lines[BROKEN_ROW - 1].replace(",", ",x", 1)
    Path(file).write_text("\n".join(lines) + "\n")


def test_a_table_that_does_not_parse_is_refused_naming_file_and_row(tmp_path):
    spec = fmubuild.MODELS[MODEL]
    # built without numba among the modules it requires: the build would run the FMU to ship its
    # compiled kernels, which the broken table stops (numba compiles them at the first step instead)
    broken = fmubuild.ModelSpec(**{**vars(spec), "requires": tuple(m for m in spec.requires if m != "numba"),
                                   "generated": (("em_fmu/force_table.csv", "test_em_fmu:write_broken_table"),)})
    path = fmubuild.build(broken, tmp_path)
    inst = Instance({MODEL: (path, extract(str(path)), read_model_description(str(path)))}, MODEL, name="broken")
    inst.initialize({})
    with pytest.raises(FMICallException):
        inst.fmu.exitInitializationMode()
    assert any(f"force_table.csv, row {BROKEN_ROW}: not a number in" in m for m in inst.errors()), inst.messages
    inst.close()

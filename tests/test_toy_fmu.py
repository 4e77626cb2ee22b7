"""A new FMU is a model package, its parameter file and a variable table: the toy ``Lag`` shows it.

``tests/toy_models/lag_fmu`` holds a first-order lag x' = (u - x)/tau (``model.py``, the
``modelkit.model`` protocol in a dozen lines), its ``parameters.toml`` and its slave script
``fmu/lag_slave.py`` (two table rows). ``pantocat.fmubuild`` builds it like the project's own
FMUs; everything an FMU needs beyond that (parameters, errors, states, bundling) comes from
the runtime.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi1 import FMICallException

from pantocat import fmubuild
from test_fmus import Instance

TOY = Path(__file__).parent / "toy_models"
SPEC = fmubuild.ModelSpec("Lag", "lag_fmu/fmu/lag_slave.py", ("lag_fmu",), (), (),
                          "lag_fmu/fmu/README.md", root=TOY)


@pytest.fixture(scope="module")
def lag(tmp_path_factory):
    return fmubuild.build(SPEC, tmp_path_factory.mktemp("toy"))


def test_the_toy_builds_validates_and_declares_its_table(lag):
    assert fmubuild.validate(lag) == []
    md = read_model_description(str(lag))
    variables = {v.name: v for v in md.modelVariables}
    assert [v.name for v in md.modelVariables][:2] == ["target_m", "value_m"]
    assert {"lag.time_constant_s", "initial.value_m"} <= set(variables)
    assert variables["lag.time_constant_s"].unit == "s" and variables["value_m"].unit == "m"
    assert md.coSimulation.canGetAndSetFMUstate


def test_the_toy_runs_its_analytic_solution(lag):
    result = simulate_fmu(str(lag), stop_time=1.0, step_size=0.1, output_interval=0.1,
                          start_values={"target_m": 0.0, "lag.time_constant_s": 0.25})
    assert np.allclose(result["value_m"], np.exp(-result["time"] / 0.25), rtol=1e-12, atol=0)


def _instance(lag, name="lag"):
    md = read_model_description(str(lag))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(lag)), modelIdentifier="Lag", instanceName=name)
    fmu.instantiate()
    refs = {v.name: v.valueReference for v in md.modelVariables}
    return fmu, refs


def test_the_toy_continues_identically_from_a_saved_state(lag):
    fmu, refs = _instance(lag)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    t = 0.0
    for target in (2.0, -1.0, 3.0):
        fmu.setReal([refs["target_m"]], [target])
        fmu.doStep(t, 0.1, noSetFMUStatePriorToCurrentPoint=False)
        t += 0.1
    saved = fmu.getFMUstate()
    serialized = fmu.serializeFMUstate(saved)

    def continuation():
        values = []
        for k, target in enumerate((0.5, 4.0)):
            fmu.setReal([refs["target_m"]], [target])
            fmu.doStep(t + 0.1 * k, 0.1, noSetFMUStatePriorToCurrentPoint=False)
            values += fmu.getReal([refs["value_m"]])
        return values

    first = continuation()
    fmu.setFMUstate(saved)
    assert continuation() == first
    fmu.setFMUstate(fmu.deSerializeFMUstate(serialized))
    assert continuation() == first
    fmu.freeFMUstate(saved)
    fmu.terminate()
    fmu.freeInstance()


def test_the_toy_refuses_bad_values_with_their_names(lag):
    """The runtime checks the parameter file's bounds, and the model's own ModelError is reported by its
    message: both reach the host's log as the reason of the failure."""
    fmus = {"Lag": (lag, extract(str(lag)), read_model_description(str(lag)))}
    bad = Instance(fmus, "Lag", name="bad")
    bad.initialize({"lag.time_constant_s": -1.0})
    with pytest.raises(FMICallException):
        bad.fmu.exitInitializationMode()
    assert any("parameter 'lag.time_constant_s' must be positive" in m for m in bad.errors()), bad.messages
    bad.close()

    unfinished = Instance(fmus, "Lag", name="nan")
    unfinished.initialize({})
    unfinished.fmu.exitInitializationMode()
    unfinished.set({"target_m": math.nan})
    with pytest.raises(FMICallException):
        unfinished.step(0.1)
    assert any(m.endswith("doStep: target_m = nan is not a finite number") for m in unfinished.errors()), \
        unfinished.messages
    unfinished.close()


# -- direct feedthrough: the Gain toy, y = k u + b ----------------------------------------------------
GAIN = fmubuild.ModelSpec("Gain", "gain_fmu/fmu/gain_slave.py", ("gain_fmu",), (), (),
                          "gain_fmu/fmu/README.md", root=TOY)


@pytest.fixture(scope="module")
def gain(tmp_path_factory):
    return fmubuild.build(GAIN, tmp_path_factory.mktemp("toy_gain"))


def test_the_gain_declares_its_direct_feedthrough(gain, lag):
    assert fmubuild.validate(gain) == []
    md = read_model_description(str(gain))
    (output,) = md.outputs
    assert output.variable.name == "output_m"
    assert [v.name for v in output.dependencies] == ["input_m"]
    initial = {u.variable.name: {v.name for v in u.dependencies} for u in md.initialUnknowns}
    assert initial["output_m"] == {"input_m", "gain.factor", "gain.offset_m"}
    (lag_output,) = read_model_description(str(lag)).outputs
    assert lag_output.dependencies == []  # no feedthrough: changes in doStep only


def _gain_instance(gain, name="gain"):
    md = read_model_description(str(gain))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(gain)), modelIdentifier="Gain", instanceName=name)
    fmu.instantiate()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


def test_the_gain_output_follows_a_set_input_without_a_step(gain):
    fmu, refs = _gain_instance(gain)
    u, y = refs["input_m"], refs["output_m"]
    fmu.setReal([refs["gain.factor"], refs["gain.offset_m"]], [3.0, 0.25])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([u], [2.0])
    assert fmu.getReal([y]) == [3.0 * 2.0 + 0.25]
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 0.1, noSetFMUStatePriorToCurrentPoint=False)
    assert fmu.getReal([y]) == [6.25]
    fmu.setReal([u], [-1.0])  # at t = 0.1, no doStep: the output is already the new input's
    assert fmu.getReal([y]) == [3.0 * -1.0 + 0.25]
    fmu.setReal([u], [5.0])
    saved = fmu.getFMUstate()   # taken with an input set and the output not yet read
    serialized = fmu.serializeFMUstate(saved)
    first = fmu.getReal([y])
    assert first == [15.25]
    for restored in (saved, fmu.deSerializeFMUstate(serialized)):
        fmu.setReal([u], [100.0])
        fmu.setFMUstate(restored)
        assert fmu.getReal([y]) == first and fmu.getReal([u]) == [5.0]
        fmu.doStep(0.1, 0.1, noSetFMUStatePriorToCurrentPoint=False)
        assert fmu.getReal([y]) == first
    fmu.freeFMUstate(saved)
    fmu.terminate()
    fmu.freeInstance()


def test_a_parameter_set_in_initialization_mode_reaches_the_outputs_read_before_it(gain):
    """A slave builds its parameter set once for the values at hand (a master's initialization loop reads
    the outputs a hundred times) and anew when a parameter is set: the outputs follow either change."""
    fmu, refs = _gain_instance(gain, "gain-parameters")
    u, y, factor = refs["input_m"], refs["output_m"], refs["gain.factor"]
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([u, factor, refs["gain.offset_m"]], [2.0, 3.0, 0.25])
    assert fmu.getReal([y]) == [3.0 * 2.0 + 0.25]
    fmu.setReal([factor], [-2.0])
    assert fmu.getReal([y]) == [-2.0 * 2.0 + 0.25]
    fmu.setReal([u], [1.0])
    assert fmu.getReal([y]) == [-2.0 * 1.0 + 0.25]
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 0.1, noSetFMUStatePriorToCurrentPoint=False)
    assert fmu.getReal([y]) == [-1.75]
    fmu.terminate()
    fmu.freeInstance()


def test_a_table_that_feeds_through_from_no_input_is_refused(gain):
    import fmuruntime.fmislave as fmislave

    class Broken(fmislave.ModelSlave):
        PARAMETER_FILE = "gain_fmu/parameters.toml"
        VARIABLES = (fmislave.Input("input_m", 0.0, "u"),
                     fmislave.Output("output_m", "y", feedthrough=("input_n",)))

    with pytest.raises(fmislave.SlaveError, match="output 'output_m' declares direct feedthrough from "
                                                  "input_n, which is not an input"):
        Broken._declare(Broken.__new__(Broken), Broken.VARIABLES)

"""Property: every invalid scenario, value or setting ends with exit 2 and one clear line, never a
traceback. Hypothesis mutates the shipped scenario, the --set values and the --setting values at
random (several hundred cases); each mutation is invalid by construction, and is refused before an
FMU is loaded, so a case costs milliseconds."""
from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from master.settings import SETTINGS_ATTRIBUTES
from master.ssp import NS
from pantocat.cli import main

from conftest import ROOT

SCENARIO = ROOT / "scenarios" / "en50318_250kmh.ssd"
CASES = settings(max_examples=100, deadline=None, database=None,
                 suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

# values no master setting of each kind accepts
BAD_SETTING = {
    "positive": ["0", "-1", "-1e-3", "nan", "inf", "-inf", "1e999", "abc", "", "0x10", "1,5"],
    "nonnegative": ["-1", "-1e-12", "nan", "inf", "abc", ""],
    "count": ["0", "-1", "1.5", "abc", "nan", "", "1e3x"],
    "degree": ["-1", "4", "1.5", "abc", "nan", ""],
    "choice": ["nonsense", "", "iterated;", "jacobi gauss-seidel"],
    "growth": ["0", "0.5", "-2", "nan", "inf", "abc", ""],
    "names": None,  # most name lists select by pattern; order is checked below
}
SETTINGS = {attr: BAD_SETTING[kind] for attr, (_field, kind) in SETTINGS_ATTRIBUTES.items()
            if BAD_SETTING[kind] is not None} | {"order": ["Nobody", "Catenary Nobody", "Catenary Catenary"]}
GARBAGE = st.sampled_from(["", " ", "nan", "-inf", "abc", "1e999", "\u00e9\u00e8", "x" * 300, "../../etc/passwd",
                           "file:///nonexistent", "{}", "<"])


@pytest.fixture(scope="module")
def tree(built_fmus, tmp_path_factory):
    """scenarios/ beside an fmus/ folder of the project's FMUs (modelDescription only is read)."""
    root = tmp_path_factory.mktemp("property_tree")
    (root / "scenarios").mkdir()
    shutil.copy(SCENARIO, root / "scenarios" / SCENARIO.name)
    (root / "fmus").mkdir()
    for path in built_fmus.values():
        shutil.copy(path, root / "fmus" / path.name)
    return root


def refused(argv, capsys) -> str:
    code = main(argv)
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err, err
    assert len(err.splitlines()) == 1, err
    assert code == 2, (code, err)
    assert err.startswith("pantocat: error: ")
    return err


def run_argv(tree, scenario, *extra):
    return ["run", str(scenario), "--stop-time", "0.001", "--no-progress", "--overwrite", "--out", str(tree / "out"),
            *extra]


def mutate(root: ET.Element, kind: str, draw) -> str:
    """Apply an invalid mutation of ``kind`` to the SSD tree; return a name the message must mention."""
    system = root.find("ssd:System", NS)
    if kind == "setting":
        master_element = system.find("ssd:Annotations/ssc:Annotation/*", NS)
        attr = draw(st.sampled_from(sorted(SETTINGS)))
        master_element.set(attr, draw(st.sampled_from(SETTINGS[attr])))
        return attr
    if kind == "unknown setting":
        master_element = system.find("ssd:Annotations/ssc:Annotation/*", NS)
        attr = draw(st.sampled_from(["stepsize", "tolerance", "algorithmX", "max_iterations"]))
        master_element.set(attr, "1")
        return attr
    if kind == "connection end":
        connection = draw(st.sampled_from(system.findall("ssd:Connections/ssd:Connection", NS)))
        attr = draw(st.sampled_from(["startElement", "endElement", "startConnector", "endConnector"]))
        value = draw(st.sampled_from(["Nobody", "contact_force", "Catenary.x", ""]))
        connection.set(attr, value)
        return "ssd:Connection"
    if kind == "connector":
        connector = draw(st.sampled_from(system.findall("ssd:Elements/ssd:Component/ssd:Connectors/ssd:Connector",
                                                        NS)))
        attr = draw(st.sampled_from(["name", "kind"]))
        value = draw(st.sampled_from(["no_such_variable", "", "inputs", "parameter_"]))
        connector.set(attr, value)
        return "ssd:Connector" if attr == "kind" else value or "ssd:Connector"
    if kind == "component source":
        component = draw(st.sampled_from(system.findall("ssd:Elements/ssd:Component", NS)))
        component.set("source", draw(st.sampled_from(["../fmus/Nothing.fmu", "../fmus", "", "../scenarios/x.ssd",
                                                      "http://example.com/x.fmu"])))
        return component.get("name")
    if kind == "parameter":
        parameter = system.find(".//ssv:Parameter", NS)
        if draw(st.booleans()):
            parameter.set("name", draw(st.sampled_from(["run.speed", "nope", "", "run.speed_kmh.x"])))
            return "ssv:Parameter" if not parameter.get("name") else parameter.get("name")
        parameter.find("ssv:Real", NS).set("value", draw(st.sampled_from(["abc", "", "1,5", "nan?", "--1"])))
        return "run.speed_kmh"
    if kind == "experiment":
        experiment = root.find("ssd:DefaultExperiment", NS)
        experiment.set(draw(st.sampled_from(["startTime", "stopTime"])), draw(GARBAGE))
        return "ssd:DefaultExperiment"
    raise AssertionError(kind)


MUTATIONS = ["setting", "unknown setting", "connection end", "connector", "component source", "parameter",
             "experiment"]


@CASES
@given(data=st.data())
def test_a_mutated_scenario_is_refused_with_one_line_naming_it(tree, capsys, data):
    for prefix, uri in (("ssd", NS["ssd"]), ("ssc", NS["ssc"]), ("ssv", NS["ssv"])):
        ET.register_namespace(prefix, uri)
    root = ET.parse(SCENARIO).getroot()
    kind = data.draw(st.sampled_from(MUTATIONS))
    mutate(root, kind, data.draw)
    path = tree / "scenarios" / "mutated.ssd"
    ET.ElementTree(root).write(path, xml_declaration=True, encoding="UTF-8")
    err = refused(run_argv(tree, path), capsys)
    assert "mutated.ssd" in err or "master settings" in err, err


@CASES
@given(cut=st.floats(0.0, 0.97), flips=st.lists(st.integers(0, 10 ** 6), max_size=3))
def test_a_truncated_or_damaged_scenario_file_is_refused(tree, capsys, cut, flips):
    text = bytearray(SCENARIO.read_bytes())
    text = text[:int(cut * len(text))]
    for at in flips:
        if text:
            text[at % len(text)] = ord("<")
    path = tree / "scenarios" / "damaged.ssd"
    path.write_bytes(bytes(text))
    assert "damaged.ssd" in refused(run_argv(tree, path), capsys)


@CASES
@given(attr=st.sampled_from(sorted(SETTINGS)), data=st.data())
def test_an_invalid_setting_is_refused_naming_it(tree, capsys, attr, data):
    value = data.draw(st.sampled_from(SETTINGS[attr]))
    err = refused(run_argv(tree, tree / "scenarios" / SCENARIO.name, "--setting", f"{attr}={value}"), capsys)
    assert attr in err, err


NON_NUMBERS = ["abc", "", "[1,", "\"x\"", "True2", "1e3x"]
POSITIVE = ["-1", "0", "-1e-9", "nan", "inf", "-inf", "1e999"] + NON_NUMBERS
# parameters of each model, with values their types and bounds (parameters.toml) refuse
INVALID_VALUES = {
    "catenary": {
        "contact_wire.tension_N": POSITIVE,
        "geometry.span_length_m": POSITIVE,
        "geometry.n_spans": ["0", "-1", "2.5", "nan", "1e999"] + NON_NUMBERS,
        "droppers.linear": ["2", "-1", "yes please", "nan", ""],
        "solver.integrator": ["foo", "", "1", "Houbolt2"],
        "solver.time_step_s": ["0.5", "0", "-1", "nan", "inf"] + NON_NUMBERS,
        "geometry.dropper_positions_m": ["[-5.0, 70.0]", "[]", "[nan]", "abc", "[1,", "5"],
        "damping.rayleigh_mass_per_s": ["-1", "nan", "inf", "-inf"] + NON_NUMBERS,
        "steady_arm.inclination_rad": ["0.6", "-0.6", "nan"] + NON_NUMBERS,
    },
    "pantograph": {
        "uplift.static_force_N": ["nan", "inf", "-inf"] + NON_NUMBERS,
        "head.mass_kg": POSITIVE,
        "run.start_position_m": ["nan", "inf"] + NON_NUMBERS,
        "nope": ["1"],
    },
}


@settings(max_examples=200, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(model=st.sampled_from(sorted(INVALID_VALUES)), data=st.data())
def test_an_invalid_value_is_refused_naming_it(capsys, model, data):
    """Checked against the parameter files' types and bounds before any run (validate, presag)."""
    name = data.draw(st.sampled_from(sorted(INVALID_VALUES[model])))
    value = data.draw(st.sampled_from(INVALID_VALUES[model][name]))
    command = data.draw(st.sampled_from([["catenary", "presag"], ["validate", "en50318", "--no-progress"]]))
    err = refused(command + ["--set", f"{model}.{name}={value}"], capsys)
    assert name in err, err


@CASES
@given(data=st.data())
def test_an_unknown_component_parameter_or_a_wrong_type_for_run_is_refused(tree, capsys, data):
    component = data.draw(st.sampled_from(["Catenary", "Pantograph", "Nobody", "catenary"]))
    name = data.draw(st.sampled_from(["nope", "contact_wire.tension", "run.speed_kmh", "geometry.n_spans",
                                      "contact_force_N"]))
    value = data.draw(st.sampled_from(["abc", "1.5x", "", "[1]", "true?"]))
    err = refused(run_argv(tree, tree / "scenarios" / SCENARIO.name, "--set", f"{component}.{name}={value}"), capsys)
    assert component in err or name in err, err

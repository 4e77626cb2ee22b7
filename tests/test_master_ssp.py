"""The master's SSP reading: parameter bindings, packed .ssp, system connectors, and
every error path naming the file, element, component, connector or variable."""
from __future__ import annotations

import shutil
import zipfile

import pytest

import master
from master import archive
from master.errors import (InvalidScenarioError, MissingFileError, NotXMLError,
                           ScenarioError, SettingsError, TypeMismatchError,
                           UnknownComponentError, UnknownConnectorError, UnknownParameterError,
                           UnknownVariableError, UnsafeArchiveError)
from master_fmus import (LIMITER, OSC_A, OSC_B, build_fmus, oscillator_ssd, rel, write_ssd,
                         write_ssv)


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    return build_fmus(tmp_path_factory.mktemp("master_fmus_ssp"))


def components(fmus, folder, **bindings):
    return [
        {"name": "A", "source": rel(fmus["PcmOscillatorA"], folder), "connectors": OSC_A,
         "bindings": bindings.get("A", [])},
        {"name": "B", "source": rel(fmus["PcmOscillatorB"], folder), "connectors": OSC_B,
         "bindings": bindings.get("B", [])},
    ]


CONNECTIONS = [("A.x", "B.x_in"), ("B.F", "A.F")]


# --------------------------------------------------------------------------- reading

def test_reads_the_system(fmus, tmp_path):
    path = oscillator_ssd(tmp_path, fmus, settings={"stepSize": "0.01", "algorithm": "iterated",
                                                     "order": "B A", "relaxation": "constant",
                                                     "relaxationFactor": "0.7",
                                                     "convergenceVariables": "A.F"})
    with master.read_scenario(path) as sc:
        assert list(sc.components) == ["A", "B"]
        assert sc.components["A"].path.resolve() == fmus["PcmOscillatorA"].resolve()
        assert sc.components["B"].connectors["F"].kind == "output"
        assert [str(c) for c in sc.connections] == ["A.x -> B.x_in", "B.F -> A.F"]
        assert sc.default_experiment.stop_time == 1.0
        s = sc.settings
        assert (s.step_size, s.algorithm, s.order, s.relaxation, s.relaxation_factor) == \
            (0.01, "iterated", ("B", "A"), "constant", 0.7)
        assert s.convergence_variables == ("A.F",)
        assert sc.connected_inputs() == ["B.x_in", "A.F"]


def test_ssv_file_and_inline_bindings_are_both_applied(fmus, tmp_path):
    """System level: an .ssv file (A.k, B.m) and an inline set with prefix 'A.' (x0);
    component level: B inline (kc, m). System level takes precedence (B.m)."""
    write_ssv(tmp_path / "system.ssv", {"A.k": ("Real", "20"), "B.m": ("Real", "2")})
    comps = components(fmus, tmp_path, B=[{"values": {"kc": ("Real", 7.0),
                                                      "m": ("Real", 3.0)}}])
    path = write_ssd(tmp_path / "bound.ssd", comps, CONNECTIONS,
                     system_bindings=[{"source": "system.ssv"},
                                      {"prefix": "A.", "values": {"x0": ("Real", 0.2)}}],
                     settings={"outputs": "A.k A.x0 B.kc B.m A.x"})
    with master.read_scenario(path) as sc:
        assert {k: b.value for k, b in sc.components["A"].parameters.items()} == \
            {"k": 20.0, "x0": 0.2}
        assert {k: b.value for k, b in sc.components["B"].parameters.items()} == \
            {"kc": 7.0, "m": 2.0}
        assert "system.ssv" in sc.components["A"].parameters["k"].origin
        summary = master.simulate(sc, stop_time=0.05)
    first = dict(zip(summary.results.columns, summary.results.rows[0]))
    # the values reached the FMUs: read back from them after initialization
    assert first == {"time": 0.0, "A.k": 20.0, "A.x0": 0.2, "B.kc": 7.0, "B.m": 2.0, "A.x": 0.2}


def test_later_binding_wins_at_the_same_level(fmus, tmp_path):
    comps = components(fmus, tmp_path, A=[{"values": {"k": ("Real", 1.0)}},
                                          {"values": {"k": ("Integer", 3)}}])
    path = write_ssd(tmp_path / "s.ssd", comps, CONNECTIONS)
    with master.read_scenario(path) as sc:
        assert sc.components["A"].parameters["k"].value == 3.0  # Integer value for a Real


def test_values_in_the_master_annotation_are_applied_last(fmus, tmp_path):
    """An ssv:ParameterSet inside the settings element: values only this master applies (importers
    that do not read the annotation keep the SSD's bindings), after the SSD's bindings."""
    comps = components(fmus, tmp_path, A=[{"values": {"k": ("Real", 20.0)}}])
    path = write_ssd(tmp_path / "s.ssd", comps, CONNECTIONS, settings={"outputs": "A.k B.m"},
                     system_bindings=[{"values": {"B.m": ("Real", 2.0)}}],
                     master_values={"A.k": ("Real", 30.0)})
    with master.read_scenario(path) as sc:
        assert sc.components["A"].parameters["k"].value == 30.0
        assert sc.components["B"].parameters["m"].value == 2.0
        summary = master.simulate(sc, stop_time=0.01)
    assert dict(zip(summary.results.columns, summary.results.rows[0]))["A.k"] == 30.0  # reached the FMU


def test_values_in_the_master_annotation_are_checked(fmus, tmp_path):
    path = write_ssd(tmp_path / "s.ssd", components(fmus, tmp_path), CONNECTIONS, settings={},
                     master_values={"A.nope": ("Real", 1.0)})
    with pytest.raises(UnknownParameterError, match="nope") as err:
        master.read_scenario(path)
    assert err.value.file is not None
    path.write_text(path.read_text().replace("ParameterSet", "ParameterSets"))
    with pytest.raises(SettingsError, match="only ssv:ParameterSet"):
        master.read_scenario(path)


def test_pack_puts_the_ssd_and_its_files_in_an_ssp(fmus, tmp_path):
    """archive.pack: SystemStructure.ssd with every FMU and .ssv under resources/; it runs as the SSD."""
    write_ssv(tmp_path / "p.ssv", {"B.kc": ("Real", "6")})
    ssd = write_ssd(tmp_path / "loose.ssd", components(fmus, tmp_path), CONNECTIONS,
                    system_bindings=[{"source": "p.ssv"}],
                    settings={"stepSize": "0.01", "algorithm": "gauss-seidel"}, stop=0.3)
    ssp = archive.pack(ssd, tmp_path / "out" / "packed.ssp")
    with zipfile.ZipFile(ssp) as zf:
        assert sorted(zf.namelist()) == ["SystemStructure.ssd", "resources/PcmOscillatorA.fmu",
                                         "resources/PcmOscillatorB.fmu", "resources/p.ssv"]
    assert master.simulate(ssp).results.rows == master.simulate(ssd).results.rows
    (tmp_path / "p.ssv").unlink()
    with pytest.raises(MissingFileError, match="p.ssv"):
        archive.pack(ssd, tmp_path / "again.ssp")
    assert not (tmp_path / "again.ssp").exists()


def test_packed_ssp_runs_like_the_ssd(fmus, tmp_path):
    folder = tmp_path / "unpacked"
    (folder / "resources").mkdir(parents=True)
    for name in ("PcmOscillatorA", "PcmOscillatorB"):
        shutil.copy(fmus[name], folder / "resources" / f"{name}.fmu")
    write_ssv(folder / "resources" / "p.ssv", {"B.kc": ("Real", "6")})
    comps = [
        {"name": "A", "source": "resources/PcmOscillatorA.fmu", "connectors": OSC_A},
        {"name": "B", "source": "resources/PcmOscillatorB.fmu", "connectors": OSC_B},
    ]
    ssd = write_ssd(folder / "SystemStructure.ssd", comps, CONNECTIONS,
                    system_bindings=[{"source": "resources/p.ssv"}],
                    settings={"stepSize": "0.01", "algorithm": "gauss-seidel"}, stop=0.3)
    ssp = tmp_path / "oscillator.ssp"
    with zipfile.ZipFile(ssp, "w") as zf:
        for f in folder.rglob("*"):
            zf.write(f, f.relative_to(folder).as_posix())
    packed = master.simulate(ssp)
    unpacked = master.simulate(ssd)
    assert packed.complete and packed.scenario == str(ssp)
    assert packed.results.rows == unpacked.results.rows
    with master.read_scenario(ssp) as sc:
        extracted = sc.ssd_path.parent
        assert extracted.is_dir()
    assert not extracted.exists()  # the extracted folder is removed with the scenario


def test_system_connectors_and_linear_transformation(fmus, tmp_path):
    """A bound system input feeds L.u through a transformation; a system output records
    A.x transformed; another L fed by A.x with factor and offset."""
    comps = components(fmus, tmp_path) + [
        {"name": "L", "source": rel(fmus["PcmStepLimiter"], tmp_path), "connectors": LIMITER},
        {"name": "L2", "source": rel(fmus["PcmStepLimiter"], tmp_path), "connectors": LIMITER},
    ]
    connections = CONNECTIONS + [("speed", "L.u", (2.0, 0.5)), ("A.x", "L2.u", (2.0, 1.0)),
                                 ("A.x", "x_mm", (1000.0, 0.0))]
    path = write_ssd(tmp_path / "sys.ssd", comps, connections,
                     system_connectors=[("speed", "input", "Real"), ("x_mm", "output", "Real")],
                     system_bindings=[{"values": {"speed": ("Real", 1.5)}}],
                     settings={"stepSize": "0.1", "outputs": "A.x L.u L.y L2.u x_mm"})
    summary = master.simulate(path)
    r = summary.results
    assert r.columns == ["time", "A.x", "L.u", "L.y", "L2.u", "x_mm"]
    assert set(r.column("L.u")) == {3.5}
    assert r.column("L.y")[-1] == pytest.approx(3.5)
    for x, u2, xmm in zip(r.column("A.x"), r.column("L2.u"), r.column("x_mm")):
        assert u2 == pytest.approx(2 * x + 1) and xmm == pytest.approx(1000 * x)
    # an override of the system connector
    again = master.simulate(path, parameter_overrides={"speed": 0.25})
    assert set(again.results.column("L.u")) == {1.0}


def test_settings_argument_overrides_the_annotation(fmus, tmp_path):
    path = oscillator_ssd(tmp_path, fmus, settings={"stepSize": "0.1", "algorithm": "iterated"})
    with master.read_scenario(path) as sc:
        s = master.simulate(sc, settings={"stepSize": 0.25, "algorithm": "jacobi"})
        assert s.steps == 4 and s.algorithm == "jacobi"
        with pytest.raises(SettingsError, match="unknown setting 'stepsize'"):
            master.simulate(sc, settings={"stepsize": 0.1})
        with pytest.raises(SettingsError, match="algorithm='newton'"):
            master.simulate(sc, settings={"algorithm": "newton"})
        with pytest.raises(SettingsError, match="minStepSize"):
            master.simulate(sc, settings={"min_step_size": 1.0})


# --------------------------------------------------------------------------- errors

def test_not_xml(tmp_path):
    bad = tmp_path / "broken.ssd"
    bad.write_text("this is not XML <")
    with pytest.raises(NotXMLError, match="broken.ssd: not well-formed XML"):
        master.read_scenario(bad)
    other = tmp_path / "other.ssd"
    other.write_text("<html/>")
    with pytest.raises(NotXMLError, match="other.ssd: root element is 'html'"):
        master.read_scenario(other)


def test_missing_files(fmus, tmp_path):
    with pytest.raises(MissingFileError, match="nowhere.ssd: file not found"):
        master.read_scenario(tmp_path / "nowhere.ssd")
    comps = components(fmus, tmp_path)
    comps[1]["source"] = "fmus/missing.fmu"
    path = write_ssd(tmp_path / "m.ssd", comps, CONNECTIONS)
    with pytest.raises(MissingFileError) as info:
        master.read_scenario(path)
    message = str(info.value)
    assert "m.ssd" in message and "ssd:Component 'B'" in message and "fmus/missing.fmu" in message
    comps = components(fmus, tmp_path)
    path = write_ssd(tmp_path / "n.ssd", comps, CONNECTIONS,
                     system_bindings=[{"source": "gone.ssv"}])
    with pytest.raises(MissingFileError, match="parameter file 'gone.ssv' not found"):
        master.read_scenario(path)


def test_unknown_component_in_a_connection(fmus, tmp_path):
    path = write_ssd(tmp_path / "c.ssd", components(fmus, tmp_path),
                     [("C.x", "B.x_in"), ("B.F", "A.F")])
    with pytest.raises(UnknownComponentError) as info:
        master.read_scenario(path)
    assert info.value.name == "C"
    assert "c.ssd: ssd:Connection 'C.x -> B.x_in': unknown component 'C' (components: A, B)" \
        in str(info.value)


def test_unknown_connector(fmus, tmp_path):
    path = write_ssd(tmp_path / "u.ssd", components(fmus, tmp_path),
                     [("A.position", "B.x_in"), ("B.F", "A.F")])
    with pytest.raises(UnknownConnectorError, match="component 'A' has no connector 'position'"):
        master.read_scenario(path)
    comps = components(fmus, tmp_path)
    comps[0]["connectors"] = OSC_A + [("speed", "output", "Real")]
    path = write_ssd(tmp_path / "v.ssd", comps, CONNECTIONS)
    with pytest.raises(UnknownConnectorError) as info:
        master.read_scenario(path)
    assert info.value.name == "A.speed" and "has no variable 'speed'" in str(info.value)
    path = write_ssd(tmp_path / "w.ssd", components(fmus, tmp_path),
                     CONNECTIONS + [("A.x", "nowhere")])
    with pytest.raises(UnknownConnectorError, match="'nowhere' is not a connector of the system"):
        master.read_scenario(path)


def test_unknown_parameter_in_a_binding(fmus, tmp_path):
    comps = components(fmus, tmp_path, A=[{"values": {"stiffness": ("Real", 1.0)}}])
    path = write_ssd(tmp_path / "p.ssd", comps, CONNECTIONS)
    with pytest.raises(UnknownParameterError) as info:
        master.read_scenario(path)
    assert "component 'A'" in str(info.value) and "no variable 'stiffness'" in str(info.value)
    assert "ssv:Parameter 'stiffness'" in str(info.value)
    write_ssv(tmp_path / "bad.ssv", {"B.damping": ("Real", "1")})
    path = write_ssd(tmp_path / "q.ssd", components(fmus, tmp_path), CONNECTIONS,
                     system_bindings=[{"source": "bad.ssv"}])
    with pytest.raises(UnknownParameterError) as info:
        master.read_scenario(path)
    assert "bad.ssv" in str(info.value) and info.value.name == "B.damping"
    write_ssv(tmp_path / "worse.ssv", {"Z.k": ("Real", "1")})
    path = write_ssd(tmp_path / "r.ssd", components(fmus, tmp_path), CONNECTIONS,
                     system_bindings=[{"source": "worse.ssv"}])
    with pytest.raises(UnknownParameterError, match="'Z.k' names neither a system connector"):
        master.read_scenario(path)


def test_binding_type_and_settability(fmus, tmp_path):
    comps = components(fmus, tmp_path, A=[{"values": {"k": ("Boolean", True)}}])
    path = write_ssd(tmp_path / "t.ssd", comps, CONNECTIONS)
    with pytest.raises(TypeMismatchError, match="'A.k' is a Real variable, the bound value is Boolean"):
        master.read_scenario(path)
    comps = components(fmus, tmp_path, A=[{"values": {"x": ("Real", 1.0)}}])
    path = write_ssd(tmp_path / "o.ssd", comps, CONNECTIONS)
    with pytest.raises(InvalidScenarioError, match="'A.x' cannot be set before initialization"):
        master.read_scenario(path)


def test_unknown_parameter_override(fmus, tmp_path):
    path = oscillator_ssd(tmp_path, fmus, stop=0.1)
    with master.read_scenario(path) as sc:
        with pytest.raises(UnknownParameterError, match="component 'A' .* has no variable 'kk'"):
            master.simulate(sc, parameter_overrides={"A.kk": 1.0})
        with pytest.raises(UnknownParameterError, match="'Z.k' is not 'component.variable'"):
            master.simulate(sc, parameter_overrides={"Z.k": 1.0})
        with pytest.raises(TypeMismatchError, match="'A.k' is a Real variable"):
            master.simulate(sc, parameter_overrides={"A.k": True})


def test_mismatched_connection_types(fmus, tmp_path):
    comps = components(fmus, tmp_path) + [
        {"name": "L", "source": rel(fmus["PcmStepLimiter"], tmp_path), "connectors": LIMITER}]
    path = write_ssd(tmp_path / "types.ssd", comps, [("A.x", "B.x_in"), ("L.n_steps", "A.F")])
    with pytest.raises(TypeMismatchError) as info:
        master.read_scenario(path)
    assert "ssd:Connection 'L.n_steps -> A.F'" in str(info.value)
    assert "'L.n_steps' is Integer, 'A.F' is Real" in str(info.value)
    comps = components(fmus, tmp_path)
    comps[0]["connectors"] = [("F", "input", "Integer")] + OSC_A[1:]
    path = write_ssd(tmp_path / "decl.ssd", comps, CONNECTIONS)
    with pytest.raises(TypeMismatchError, match="declared ssc:Integer, the FMU variable is Real"):
        master.read_scenario(path)


def test_connection_direction(fmus, tmp_path):
    path = write_ssd(tmp_path / "dir.ssd", components(fmus, tmp_path),
                     [("B.x_in", "A.x"), ("B.F", "A.F")])
    with pytest.raises(InvalidScenarioError, match="start 'B.x_in' has kind 'input'"):
        master.read_scenario(path)
    path = write_ssd(tmp_path / "twice.ssd", components(fmus, tmp_path),
                     CONNECTIONS + [("A.v", "B.x_in")])
    with pytest.raises(InvalidScenarioError, match="'B.x_in' is already fed by 'A.x'"):
        master.read_scenario(path)


def test_settings_errors(fmus, tmp_path):
    cases = [({"stepsize": "0.1"}, SettingsError, "unknown attribute 'stepsize'"),
             ({"algorithm": "newton"}, SettingsError, "algorithm='newton'"),
             ({"stepSize": "-1"}, SettingsError, "stepSize='-1': must be > 0"),
             ({"maxIterations": "many"}, SettingsError, "maxIterations='many'"),
             ({"checkpointInterval": "0"}, SettingsError, "checkpointInterval='0': must be at least 1"),
             ({"order": "A C"}, UnknownComponentError, "order: unknown component 'C'"),
             ({"order": "A"}, SettingsError, "missing B"),
             ({"convergenceVariables": "A.x"}, UnknownConnectorError, "'A.x' is not a connected"),
             ({"outputs": "A.nothing*"}, UnknownVariableError, "'A.nothing\\*' matches no variable")]
    for i, (settings, error, text) in enumerate(cases):
        path = oscillator_ssd(tmp_path, fmus, settings=settings, name=f"s{i}.ssd")
        with pytest.raises(error, match=text) as info:
            master.read_scenario(path)
        assert f"s{i}.ssd: ssc:Annotation type='org.pantocat.master'" in str(info.value)


def test_no_stop_time(fmus, tmp_path):
    comps = components(fmus, tmp_path)
    path = write_ssd(tmp_path / "nostop.ssd", comps, CONNECTIONS, start=None, stop=None)
    with pytest.raises(SettingsError, match="no stop time"):
        master.simulate(path)
    assert master.simulate(path, stop_time=0.1).complete


def test_nested_system_is_refused(fmus, tmp_path):
    path = write_ssd(tmp_path / "nested.ssd", components(fmus, tmp_path), CONNECTIONS)
    text = path.read_text().replace("</ssd:Elements>",
                                    '<ssd:System name="inner"/></ssd:Elements>')
    path.write_text(text)
    with pytest.raises(InvalidScenarioError, match="ssd:System 'inner' inside ssd:Elements"):
        master.read_scenario(path)


# --------------------------------------------------------------------------- zip-slip

def test_zip_slip_in_an_ssp_is_refused(tmp_path):
    ssp = tmp_path / "evil.ssp"
    with zipfile.ZipFile(ssp, "w") as zf:
        zf.writestr("SystemStructure.ssd", "<x/>")
        zf.writestr("../escaped.txt", "gotcha")
    with pytest.raises(UnsafeArchiveError) as info:
        master.read_scenario(ssp)
    assert "evil.ssp" in str(info.value) and "'../escaped.txt'" in str(info.value)
    assert info.value.name == "../escaped.txt"
    assert not (tmp_path / "escaped.txt").exists()
    absolute = tmp_path / "abs.ssp"
    with zipfile.ZipFile(absolute, "w") as zf:
        zf.writestr("SystemStructure.ssd", "<x/>")
        zf.writestr("/tmp/pantocat_abs.txt", "gotcha")
    with pytest.raises(UnsafeArchiveError, match="'/tmp/pantocat_abs.txt'"):
        master.read_scenario(absolute)


def test_zip_slip_in_an_fmu_is_refused(fmus, tmp_path):
    evil = tmp_path / "fmus" / "Evil.fmu"
    evil.parent.mkdir()
    shutil.copy(fmus["PcmOscillatorB"], evil)
    with zipfile.ZipFile(evil, "a") as zf:
        zf.writestr("resources/../../../evil.py", "raise SystemExit")
    comps = components(fmus, tmp_path)
    comps[1]["source"] = "fmus/Evil.fmu"
    path = write_ssd(tmp_path / "e.ssd", comps, CONNECTIONS)
    with pytest.raises(UnsafeArchiveError) as info:
        master.read_scenario(path)
    assert "Evil.fmu" in str(info.value) and "'resources/../../../evil.py'" in str(info.value)
    with pytest.raises(UnsafeArchiveError):
        archive.extract(evil, tmp_path / "out")
    assert not (tmp_path / "out").exists() and not (tmp_path.parent / "evil.py").exists()


def test_every_error_is_a_master_error():
    assert issubclass(UnsafeArchiveError, ScenarioError)
    assert issubclass(ScenarioError, master.MasterError)
    assert issubclass(master.StepSizeError, master.SimulationError)
    assert issubclass(master.FMUError, master.MasterError)

"""The co-simulation studies: `pantocat study speeds` and `pantocat study ablation`, the scenario
variants they derive (master.derive_scenario), and the contact-loss counting on the raw force.

The runs are short: the pantograph starts at 235 m (Pantograph.run.start_position_m), just before
the analysed spans (240–360 m), and stops at 1.9 s, past their end at 250 and 300 km/h, so every
run has statistics in a few seconds of simulated time.
"""
from __future__ import annotations

import json
import shlex
import xml.etree.ElementTree as ET

import numpy as np
import pandas as pd
import pytest

import master
from master.ssp import NS
from pantocat import ablation, speed_study
from pantocat.cli import main
from pantocat.en50318 import contact_losses, further_statistics, lowpass, statistics
from pantocat.study_runs import STATISTICS, same_distance_stop_time

NEAR_SECTION = ["--set", "Pantograph.run.start_position_m=235", "--stop-time", "1.9", "--no-progress"]


def _run_of(force, h=1e-3, n_spans=4, span=60.0, speed_m_per_s=60.0):
    from types import SimpleNamespace
    t = h * np.arange(len(force))
    history = pd.DataFrame({"time": t, "position_m": speed_m_per_s * t, "contact_force_N": force})
    for k in range(n_spans + 1):
        history[f"uplift_support_{k}_m"] = 0.0
    return SimpleNamespace(history=history, time_step_s=h, n_spans=n_spans, span_length_m=span,
                           support_positions_m=span * np.arange(n_spans + 1))


# -- contact losses on the raw force ----------------------------------------------------------------
def test_contact_losses_are_counted_on_the_raw_force_in_the_section_only():
    force = np.full(4000, 110.0)  # 60 m/s, 1 ms: the analysed section 60–180 m is samples 1000–3000
    force[500:540] = 0.0          # 40 ms lost before the section: not counted
    force[1500:1502] = 0.0        # 2 ms
    force[2000:2005] = -3.0       # 5 ms (a negative raw force is a loss too)
    force[2500] = 0.0             # 1 ms
    further = further_statistics(_run_of(force))
    assert further["contact_loss_count"] == 3
    assert further["contact_loss_longest_s"] == pytest.approx(0.005)
    assert statistics(_run_of(force))["contact_loss_percent"] == pytest.approx(100 * 8 / 2001)


def test_a_filtered_minimum_below_zero_is_no_contact_loss():
    force = np.full(4000, 110.0)
    force[2000:2060] = 1.0  # a sharp 60 ms dip that never leaves the wire: the filter undershoots
    run = _run_of(force)
    assert lowpass(force, 1e-3)[1000:3001].min() < 0.0  # the artefact this test is about
    assert statistics(run)["min_N"] < 0.0
    assert further_statistics(run)["contact_loss_count"] == 0
    assert statistics(run)["contact_loss_percent"] == 0.0


def test_losses_at_the_ends_of_a_series_are_counted():
    assert contact_losses([0.0, 0.0, 5.0, 0.0], 0.5) == (2, 1.0)
    assert contact_losses([], 1e-3) == (0, 0.0)


# -- derived scenarios ------------------------------------------------------------------------------
def _settings(path):
    root = ET.parse(path).getroot()
    annotation = next(a for a in root.iter(f"{{{NS['ssc']}}}Annotation") if a.get("type") == "org.pantocat.master")
    return annotation[0]


def test_a_dropped_component_goes_with_its_connections_and_its_names_in_the_settings(project_tree, tmp_path):
    source = project_tree / "scenarios" / "multibody_160kmh.ssd"
    target = master.derive_scenario(source, tmp_path / "elsewhere" / "catenary_only.ssd", drop=["PantographVehicle"])
    with master.read_scenario(target) as scenario:  # the FMU path was rewritten for the new folder
        assert list(scenario.components) == ["Catenary"]
        assert scenario.connections == []
        assert scenario.settings.order == ("Catenary",)
        assert scenario.settings.convergence_variables is None  # none left: the default
        assert all(not name.startswith("PantographVehicle") for name in scenario.settings.outputs)
    settings = _settings(target)
    assert not settings.findall(".//ssv:Parameter", NS)  # the annotation's PantographVehicle value is gone


def test_a_bound_parameter_takes_precedence_over_every_earlier_binding(project_tree, tmp_path):
    source = project_tree / "scenarios" / "multibody_160kmh.ssd"
    with master.read_scenario(source) as original:
        assert original.components["PantographVehicle"].parameters["initial.use_contact_force_input"].value is True
    target = master.derive_scenario(source, tmp_path / "v.ssd", bindings={
        "PantographVehicle.run.speed_kmh": 120, "PantographVehicle.initial.use_contact_force_input": False,
        "Catenary.droppers.linear": "true"})
    with master.read_scenario(target) as scenario:
        vehicle = scenario.components["PantographVehicle"].parameters
        assert vehicle["run.speed_kmh"].value == 120.0  # over the component's own binding (160)
        assert vehicle["initial.use_contact_force_input"].value is False  # the annotation no longer overrides it
        assert scenario.components["Catenary"].parameters["droppers.linear"].value is True
        assert len(scenario.connections) == 5


@pytest.mark.parametrize("change, error", [
    ({"drop": ["Aerodynamics"]}, master.UnknownComponentError),
    ({"bindings": {"Catenary.no_such.parameter": 1.0}}, master.UnknownParameterError),
    ({"bindings": {"Nobody.x": 1.0}}, master.UnknownParameterError),
    ({"bindings": {"Catenary.droppers.linear": "maybe"}}, master.InvalidScenarioError),
])
def test_an_impossible_variant_is_refused_and_nothing_written(project_tree, tmp_path, change, error):
    with pytest.raises(error):
        master.derive_scenario(project_tree / "scenarios" / "multibody_160kmh.ssd", tmp_path / "v.ssd", **change)
    assert not (tmp_path / "v.ssd").exists()


def test_a_packed_scenario_is_refused(tmp_path):
    (tmp_path / "s.ssp").write_bytes(b"")
    with pytest.raises(master.InvalidScenarioError, match="unpack"):
        master.derive_scenario(tmp_path / "s.ssp", tmp_path / "v.ssd")


# -- which cases apply ------------------------------------------------------------------------------
def test_cases_are_found_generically_or_reported_not_applicable(project_tree):
    with master.read_scenario(project_tree / "scenarios" / "multibody_160kmh.ssd") as scenario:
        changes = {case.name: ablation.variant(scenario, case) for case in ablation.CASES}
    assert changes["full"] == ([], {})
    assert changes["linear_droppers"] == ([], {"Catenary.droppers.linear": True})
    assert changes["no_joint_friction"] == ([], {"PantographVehicle.friction.enabled": False})
    assert changes["smooth_track"] == ([], {"PantographVehicle.track.smooth": True})
    assert changes["no_vehicle"] == ([], {"PantographVehicle.vehicle.enabled": False})
    assert changes["no_aerodynamics"] == "the scenario has no Aerodynamics component"
    assert changes["no_electromagnetics"] == "the scenario has no Electromagnetics component"


def test_a_component_case_drops_that_component_wherever_the_scenario_has_it(project_tree, tmp_path):
    """A scenario with an Aerodynamics component (here a second pantograph FMU under that name, feeding
    nothing but fed the contact force): no_aerodynamics drops it and its connection, nothing else."""
    source = project_tree / "scenarios" / "en50318_250kmh.ssd"
    text = source.read_text(encoding="utf-8")
    extra = ('<ssd:Component name="Aerodynamics" source="../fmus/Pantograph.fmu" type="application/x-fmu-sharedlibrary">'
             '<ssd:Connectors><ssd:Connector name="contact_force_N" kind="input"><ssc:Real unit="N"/></ssd:Connector>'
             '</ssd:Connectors></ssd:Component>')
    text = text.replace("</ssd:Elements>", extra + "</ssd:Elements>", 1)
    text = text.replace("</ssd:Connections>", '<ssd:Connection startElement="Catenary" startConnector="contact_force_N" '
                        'endElement="Aerodynamics" endConnector="contact_force_N"/></ssd:Connections>', 1)
    text = text.replace('order="Catenary Pantograph"', 'order="Catenary Pantograph Aerodynamics"')
    with_aero = project_tree / "scenarios" / "with_aerodynamics.ssd"
    with_aero.write_text(text, encoding="utf-8")
    case = next(case for case in ablation.CASES if case.name == "no_aerodynamics")
    with master.read_scenario(with_aero) as scenario:
        assert len(scenario.connections) == 5
        drop, bindings = ablation.variant(scenario, case)
    assert (drop, bindings) == (["Aerodynamics"], {})
    target = master.derive_scenario(with_aero, tmp_path / "no_aerodynamics.ssd", drop=drop)
    with master.read_scenario(target) as derived, master.read_scenario(source) as original:
        assert list(derived.components) == list(original.components)
        assert [str(c) for c in derived.connections] == [str(c) for c in original.connections]
        assert derived.settings == original.settings


def test_a_run_at_another_speed_covers_the_scenarios_distance(project_tree):
    with master.read_scenario(project_tree / "scenarios" / "en50318_250kmh.ssd") as scenario:
        assert scenario.default_experiment.stop_time == 8.64  # 600 m at 250 km/h
        assert same_distance_stop_time(scenario, "Pantograph.run.speed_kmh", 300.0) == pytest.approx(7.2)
        assert same_distance_stop_time(scenario, "Pantograph.run.speed_kmh", 125.0) == pytest.approx(17.28)


# -- pantocat study speeds --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def speed_study_folder(project_tree, tmp_path_factory):
    out = tmp_path_factory.mktemp("speeds") / "study"
    code = main(["study", "speeds", str(project_tree / "scenarios" / "en50318_250kmh.ssd"), "--speeds", "250", "300",
                 "--out", str(out), *NEAR_SECTION])
    return code, out


def test_speed_study_writes_one_row_per_speed_with_the_statistics(speed_study_folder):
    code, out = speed_study_folder
    assert code == 0
    table = pd.read_csv(out / "speeds.csv")
    assert list(table.columns) == list(speed_study.COLUMNS) and list(table.columns[1:12]) == list(STATISTICS)
    assert list(table["speed_kmh"]) == [250.0, 300.0] and list(table["status"]) == ["complete", "complete"]
    for _, row in table.iterrows():
        summary = json.loads((out / row["folder"] / "summary.json").read_text())
        assert summary["command"] == "run" and summary["speed_kmh"] == row["speed_kmh"]
        for key, value in {**summary["en50318"]["statistics"], **summary["en50318"]["further_statistics"]}.items():
            assert row[key] == pytest.approx(value, rel=1e-12, abs=1e-12)
        assert row["peak_to_peak_N"] == pytest.approx(row["max_N"] - row["min_N"])
        assert (row["contact_loss_count"] > 0) == (row["contact_loss_percent"] > 0)
    # faster, more fluctuation (README: σ 28.3 / 33.1 N over the full runs)
    assert table["std_N"][1] > table["std_N"][0] + 3.0
    for name in ("speeds.md", "speeds.png", "summary.json"):
        assert (out / name).is_file()
    assert "| standard deviation [N] |" in (out / "speeds.md").read_text()


def test_a_short_run_is_a_row_without_statistics_and_says_why(project_tree, tmp_path):
    out = tmp_path / "short"
    code = main(["study", "speeds", str(project_tree / "scenarios" / "en50318_250kmh.ssd"), "--speeds", "250",
                 "--stop-time", "0.3", "--out", str(out), "--no-progress"])
    assert code == 1  # done, but no statistics
    row = pd.read_csv(out / "speeds.csv").iloc[0]
    assert row["status"] == "not evaluated" and "analysed section" in row["reason"]
    assert row[list(STATISTICS)].isna().all()
    assert not (out / "speeds.png").exists()


@pytest.mark.parametrize("options, named", [
    (["--speeds", "250", "--speed-parameter", "Pantograph.no_such_speed"], "Pantograph.no_such_speed"),
    (["--speeds", "250", "--speed-parameter", "Catenary.contact_force_N"], "Catenary.contact_force_N"),
    (["--speeds", "250", "--speed-parameter", "Nobody.run.speed_kmh"], "Nobody.run.speed_kmh"),
    (["--speeds", "-5"], "--speeds"),
    (["--speeds", "fast"], "--speeds"),
    (["--speeds"], "--speeds"),
    (["--speeds", "250", "--set", "Pantograph.run.speed_kmh=200"], "Pantograph.run.speed_kmh"),
    (["--speeds", "250", "--set", "Pantograph.nope=1"], "Pantograph.nope"),
    (["--speeds", "250", "--stop-time", "0"], "--stop-time"),
])
def test_bad_speed_study_input_exits_2_naming_it_before_any_run(project_tree, tmp_path, capsys, options, named):
    out = tmp_path / "never"
    assert main(["study", "speeds", str(project_tree / "scenarios" / "en50318_250kmh.ssd"),
                 "--out", str(out), *options]) == 2
    assert named in capsys.readouterr().err
    assert not out.exists()


def test_a_scenario_without_a_speed_parameter_asks_for_one(project_tree, tmp_path, capsys):
    catenary_only = master.derive_scenario(project_tree / "scenarios" / "en50318_250kmh.ssd",
                                           tmp_path / "catenary_only.ssd", drop=["Pantograph"])
    assert main(["study", "speeds", str(catenary_only), "--speeds", "250", "--out", str(tmp_path / "o")]) == 2
    assert "--speed-parameter" in capsys.readouterr().err


# -- pantocat study ablation ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def ablation_folder(project_tree, tmp_path_factory):
    out = tmp_path_factory.mktemp("ablation") / "study"
    code = main(["study", "ablation", str(project_tree / "scenarios" / "en50318_250kmh.ssd"), "--speed", "250",
                 "--seeds", "3", "--out", str(out), *NEAR_SECTION])
    return code, out


def test_ablation_writes_every_case_with_the_inapplicable_ones_said_so(ablation_folder):
    code, out = ablation_folder
    assert code == 0
    table = pd.read_csv(out / "ablation.csv")
    assert list(table.columns) == list(ablation.COLUMNS)
    assert list(table["case"]) == [case.name for case in ablation.CASES]
    status = dict(zip(table["case"], table["status"]))
    assert status == {"full": "complete", "linear_droppers": "complete", "no_aerodynamics": "not applicable",
                      "no_electromagnetics": "not applicable", "no_joint_friction": "not applicable",
                      "smooth_track": "not applicable", "no_vehicle": "not applicable"}
    reasons = dict(zip(table["case"], table["reason"]))
    assert reasons["no_aerodynamics"] == "the scenario has no Aerodynamics component"
    assert reasons["no_joint_friction"] == "no component of the scenario has a parameter friction.enabled"
    # the two-mass pantograph has no random track: one run per case, whatever --seeds says
    assert list(table["seeds"][:4]) == [1, 0, 0, 1]
    full, linear = table.iloc[0], table.iloc[3]
    assert full["delta_mean_N"] == 0.0 and full["delta_std_N"] == 0.0
    # the dropper non-linearity is what the EN 50318 case tests (README: linear droppers raise σ by 16–22 N)
    assert linear["delta_std_N"] > 8.0 and linear["std_N"] == pytest.approx(full["std_N"] + linear["delta_std_N"])
    assert pd.isna(linear["delta_std_N_spread"])  # one seed: no spread
    assert (out / "ablation.png").is_file() and "1 track seed(s)" in (out / "ablation.md").read_text()
    assert sorted(p.name for p in out.glob("*.ssd")) == ["linear_droppers.ssd"]


def test_a_derived_variant_reruns_by_hand_with_the_same_result(ablation_folder, tmp_path):
    _, out = ablation_folder
    runs = pd.read_csv(out / "ablation_runs.csv")
    linear = runs[runs["case"] == "linear_droppers"].iloc[0]
    words = shlex.split(linear["command"])
    assert words[:3] == ["pantocat", "run", str(out / "linear_droppers.ssd")]
    words[words.index("--out") + 1] = str(tmp_path / "again")
    assert main([*words[1:], "--no-progress"]) == 1  # linear droppers fail EN 50318 at 250 km/h
    again = json.loads((tmp_path / "again" / "summary.json").read_text())["en50318"]["statistics"]
    assert again["std_N"] == linear["std_N"] and again["mean_N"] == linear["mean_N"]


@pytest.mark.parametrize("options, named", [
    (["--seeds", "0"], "--seeds"),
    (["--seeds", "two"], "--seeds"),
    (["--speed", "0"], "--speed"),
    (["--speed-parameter", "Catenary.nope"], "Catenary.nope"),
])
def test_bad_ablation_input_exits_2(project_tree, tmp_path, capsys, options, named):
    assert main(["study", "ablation", str(project_tree / "scenarios" / "en50318_250kmh.ssd"),
                 "--out", str(tmp_path / "never"), *options]) == 2
    assert named in capsys.readouterr().err
    assert not (tmp_path / "never").exists()


def test_an_ablation_of_a_packed_scenario_is_refused_before_any_run(project_tree, tmp_path, capsys):
    packed = master.archive.pack(project_tree / "scenarios" / "en50318_250kmh.ssd", tmp_path / "en50318.ssp")
    assert main(["study", "ablation", str(packed), "--out", str(tmp_path / "never")]) == 2
    assert ".ssd" in capsys.readouterr().err and not (tmp_path / "never").exists()


def test_multibody_ablation_over_seeds(project_tree, tmp_path):
    """Every applicable case of the multibody scenario over two track seeds (10 runs of 0.3 s, ≈ 13 s)."""
    out = tmp_path / "study"
    assert main(["study", "ablation", str(project_tree / "scenarios" / "multibody_160kmh.ssd"), "--seeds", "2",
                 "--stop-time", "0.3", "--out", str(out), "--no-progress"]) == 1  # too short for statistics
    runs = pd.read_csv(out / "ablation_runs.csv")
    assert len(runs) == 10 and set(runs["seed"]) == {1, 2} and set(runs["status"]) == {"not evaluated"}
    for case in ("linear_droppers", "no_joint_friction", "smooth_track", "no_vehicle"):
        with master.read_scenario(out / f"{case}.ssd"):
            pass
    seeds = [json.loads((out / name / "summary.json").read_text())["overrides"]["PantographVehicle.track.seed"]
             for name in runs["folder"]]
    assert seeds == [1, 2] * 5

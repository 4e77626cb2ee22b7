"""The pantocat command line: error paths, exit codes, the presag command, a small validation run."""
import doctest
import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import catenary_fmu
import pantocat.cli
import pantocat.validation
from catenary_fmu.parameters import default_parameters as catenary_defaults
from pantocat.cli import main, speed_notes
from pantocat.en50318 import check
from reference.cases import differences, load_reference, statistics_by_speed

SMALL = ["--set", "catenary.geometry.n_spans=4"]


def one_line_error(capsys):
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    return err


@pytest.mark.parametrize("assignment, named", [
    ("catenary.contact_wire.tension_N=-5", "contact_wire.tension_N"),
    ("catenary.nope=1", "nope"),
    ("catenary.solver.integrator=foo", "solver.integrator"),
    ("catenary.geometry.n_spans=2.5", "geometry.n_spans"),
    ("catenary.geometry.dropper_positions_m=[5.0, 70.0]", "geometry.dropper_positions_m"),
    ("pantograph.uplift.static_force_N=abc", "uplift.static_force_N"),
    ("pantograph.head.mass_kg=nan", "head.mass_kg"),
    ("vehicle.mass_kg=1", "vehicle.mass_kg"),
    ("catenary=1", "catenary"),
    ("tension", "tension"),
])
@pytest.mark.parametrize("command", [["catenary", "presag"], ["validate", "en50318", "--no-progress"]])
def test_bad_set_exits_2_naming_the_key(command, assignment, named, capsys):
    assert main(command + ["--set", assignment]) == 2
    err = one_line_error(capsys)
    assert named in err and err.startswith("pantocat: error:")


def test_unrealisable_presag_is_reported_not_raised(capsys):
    # 0.5 m pre-sag exceeds the contact wire's own sag: the droppers would have to push.
    assert main(["catenary", "presag", "--set", "catenary.geometry.presag_m=0.5", "--set",
                 "catenary.geometry.n_spans=2"]) == 2
    assert "slack" in one_line_error(capsys)


@pytest.mark.parametrize("speed", ["-5", "0", "abc", "inf"])
def test_speed_must_be_positive(speed, capsys):
    assert main(["validate", "en50318", "--speed", speed]) == 2
    assert "--speed" in one_line_error(capsys)


def test_a_catenary_too_short_to_evaluate_is_refused_before_running(monkeypatch, capsys):
    monkeypatch.setattr(pantocat.validation, "validate_en50318", lambda *args, **kwargs: pytest.fail("ran"))
    assert main(["validate", "en50318", "--set", "catenary.geometry.n_spans=1"]) == 2
    assert "two spans" in one_line_error(capsys)


def test_speed_is_chosen_with_speed_not_set(capsys):
    assert main(["validate", "en50318", "--set", "pantograph.run.speed_kmh=200"]) == 2
    assert "--speed" in one_line_error(capsys)


def test_unknown_command_exits_2(capsys):
    assert main(["validate", "en50126"]) == 2
    assert "en50126" in one_line_error(capsys)


def test_json_in_a_missing_directory_exits_2(tmp_path, capsys):
    target = tmp_path / "missing" / "report.json"
    assert main(["catenary", "presag", "--json", str(target)] + SMALL) == 2
    assert str(target) in one_line_error(capsys)


def test_out_that_is_a_file_exits_2(tmp_path, capsys):
    occupied = tmp_path / "file"
    occupied.write_text("")
    assert main(["validate", "en50318", "--out", str(occupied), "--no-progress"] + SMALL) == 2
    assert str(occupied) in one_line_error(capsys)


def test_presag_writes_the_central_span(tmp_path, capsys):
    target = tmp_path / "presag.json"
    assert main(["catenary", "presag", "--json", str(target)] + SMALL) == 0
    presag = json.loads(target.read_text())
    assert set(presag) == {"dropper_lengths_mm", "max_presag_error_mm", "iterations"}
    assert len(presag["dropper_lengths_mm"]) == 9
    assert 0 <= presag["max_presag_error_mm"] < 0.2
    assert isinstance(presag["iterations"], int) and presag["iterations"] >= 1
    shape = catenary_fmu.build(catenary_defaults().with_overrides({"geometry.n_spans": 4})).shape
    np.testing.assert_allclose(presag["dropper_lengths_mm"], 1e3 * shape.dropper_lengths[18:27])
    table = capsys.readouterr().out
    assert "120–180 m" in table
    assert f"{presag['dropper_lengths_mm'][4]:.1f}" in table


def test_presag_follows_the_number_of_droppers_per_span(tmp_path):
    target = tmp_path / "presag.json"
    assert main(["catenary", "presag", "--json", str(target), "--set", "catenary.geometry.n_spans=3",
                 "--set", "catenary.geometry.dropper_positions_m=[10.0, 30.0, 50.0]"]) == 0
    lengths_mm = json.loads(target.read_text())["dropper_lengths_mm"]
    shape = catenary_fmu.build(catenary_defaults().with_overrides(
        {"geometry.n_spans": 3, "geometry.dropper_positions_m": [10.0, 30.0, 50.0]})).shape
    np.testing.assert_allclose(lengths_mm, 1e3 * shape.dropper_lengths[3:6])


def test_speed_notes_warn_near_and_beyond_the_wave_speed():
    params = catenary_defaults()  # 20 kN, 1.35 kg/m: 121.7 m/s = 438 km/h
    assert speed_notes(300.0, params) == []
    [note] = speed_notes(320.0, params)
    assert "70%" in note and "438 km/h" in note and not note.startswith("WARNING")
    [warning] = speed_notes(450.0, params)
    assert warning.startswith("WARNING") and "450 km/h" in warning and "438 km/h" in warning


def fake_report(passed):
    return {"case": "EN 50318:2002", "pass": passed, "runs": []}


@pytest.mark.parametrize("passed, code", [(True, 0), (False, 1), (None, 1)])
def test_validate_exit_code_follows_the_verdict(monkeypatch, passed, code, capsys):
    monkeypatch.setattr(pantocat.validation, "validate_en50318", lambda *args, **kwargs: fake_report(passed))
    assert main(["validate", "en50318", "--no-progress"]) == code


def test_validate_warns_loudly_above_the_wave_speed_but_runs(monkeypatch, capsys):
    ran_at = []

    def validate(cat, pan, speeds, **kwargs):
        ran_at.extend(speeds)
        return fake_report(True)
    monkeypatch.setattr(pantocat.validation, "validate_en50318", validate)
    assert main(["validate", "en50318", "--speed", "500", "--no-progress"]) == 0
    assert ran_at == [500.0]
    err = capsys.readouterr().err
    assert "WARNING" in err and "500 km/h" in err and "438 km/h" in err


def test_ctrl_c_exits_130_writes_the_finished_runs_and_names_where(monkeypatch, tmp_path, capsys):
    finished = {"speed_kmh": 250.0, "pass": True}

    def interrupted(*args, **kwargs):
        error = KeyboardInterrupt()
        error.report = {**fake_report(True), "runs": [finished], "complete": False,
                        "reason": "interrupted (after 1 of 2 run(s))"}
        raise error
    monkeypatch.setattr(pantocat.validation, "validate_en50318", interrupted)
    report = tmp_path / "report.json"
    assert main(["validate", "en50318", "--no-progress", "--out", str(tmp_path), "--json", str(report)]) == 130
    err = one_line_error(capsys)
    assert "interrupted" in err and str(tmp_path) in err and "1 of 2" in err
    assert json.loads(report.read_text())["runs"] == [finished]


def test_small_validation_run_writes_report_history_and_figures(tmp_path, capsys):
    out = tmp_path / "out"
    report_path = out / "report.json"
    code = main(["validate", "en50318", "--speed", "250", "--no-progress", "--out", str(out),
                 "--json", str(report_path)] + SMALL)
    report = json.loads(report_path.read_text())
    # the statistics and so the verdict of this case are pinned in tests/reference (4 spans)
    reference = load_reference()["cases"]["standalone_4_spans"]
    assert not differences({"250": reference["250"]}, statistics_by_speed(report))
    expected = all(check(reference["250"], 250).values())
    assert report["pass"] is expected and code == (0 if expected else 1)
    [run] = report["runs"]
    assert run["speed_kmh"] == 250.0 and run["via"] == "standalone"
    assert 100.0 < run["statistics"]["mean_N"] < 130.0  # the uplift is 120 N
    assert run["simulated_time_s"] == pytest.approx(240.0 / (250.0 / 3.6), abs=2e-3)
    history = pd.read_csv(out / "en50318_250kmh.csv")
    assert history.columns[0] == "time" and "uplift_support_4_m" in history
    for figure in ("en50318_250kmh_contact_force.png", "en50318_250kmh_support_uplift.png"):
        assert (out / figure).read_bytes().startswith(b"\x89PNG")
    table = capsys.readouterr().out
    assert "EN 50318:2002 at 250 km/h" in table and "accepted range" in table


def test_python_dash_m_runs_the_cli():
    done = subprocess.run([sys.executable, "-m", "pantocat", "--version"], capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.strip() == f"pantocat {pantocat.__version__}"


def test_docstring_examples():
    failures, tried = doctest.testmod(pantocat.cli)
    assert tried > 0 and failures == 0


def test_em_table_writes_the_table_the_fmu_reads(tmp_path, capsys):
    from em_fmu.model import ElectromagneticModel
    from em_fmu.parameters import default_parameters
    from em_fmu.table import read_table

    coarse = {"table.working_height_step_m": 0.35, "table.lateral_position_step_m": 0.15}
    out = tmp_path / "em_table.csv"
    assert main(["em", "table", "--out", str(out), *[f"--set={k}={v}" for k, v in coarse.items()]]) == 0
    assert str(out) in capsys.readouterr().out
    table = read_table(out)
    assert table.force_N_per_A2.shape == (5, 7)
    ElectromagneticModel.from_parameters(default_parameters().with_overrides(coarse), None, out)  # accepted
    with pytest.raises(ValueError, match="table.working_height_step_m = 0.35, the parameters give 0.1"):
        ElectromagneticModel.from_parameters(default_parameters(), None, out)
    assert main(["em", "table", "--out", str(out), "--set", "head.strip_count=3"]) == 2
    assert "head.strip_count" in one_line_error(capsys)
    assert main(["em", "table", "--out", str(tmp_path / "nowhere" / "t.csv")]) == 2
    assert "nowhere does not exist" in one_line_error(capsys)

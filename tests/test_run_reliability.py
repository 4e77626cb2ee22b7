"""`pantocat run` and `validate --via fmu` with the real FMUs: warnings, exit statuses, failing
slaves, corrupt archives, the time grid; the same rules as `validate`."""
from __future__ import annotations

import json
import shutil

import pandas as pd
import pytest

import pantocat.cli
from pantocat.cli import main
from test_master_reliability import corrupt_one_entry



def run(project_tree, out, *args):
    return main(["run", str(project_tree / "scenarios" / "en50318_250kmh.ssd"), "--out", str(out), "--no-progress", *args])


def one_line(err):
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err
    return err.strip()


def test_run_warns_at_or_above_the_wave_speed_as_validate_does(project_tree, tmp_path, capsys):
    assert run(project_tree, tmp_path, "--stop-time", "0.003", "--set", "Pantograph.run.speed_kmh=450") == 0
    err = capsys.readouterr().err
    assert "WARNING" in err and "450 km/h" in err and "438 km/h" in err
    assert any("438 km/h" in w for w in json.loads((tmp_path / "summary.json").read_text())["warnings"])


def test_results_outside_the_models_validity_end_with_a_warning(project_tree, tmp_path, capsys):
    assert run(project_tree, tmp_path, "--stop-time", "0.005", "--set", "Pantograph.uplift.static_force_N=5000") == 0
    err = capsys.readouterr().err
    assert "WARNING" in err and "not valid" in err and "system height" in err
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["complete"] and any("not valid" in w for w in summary["warnings"])


def test_a_run_that_fails_past_the_track_end_keeps_its_evaluation_and_its_time_grid(project_tree, tmp_path, capsys):
    """Two spans (analysed section 0–120 m, wires to 150 m): the section is complete long before
    the pantograph runs off the wires at 150 m."""
    assert run(project_tree, tmp_path, "--stop-time", "3", "--set", "Catenary.geometry.n_spans=2") == 1
    captured = capsys.readouterr()
    assert "outside the catenary" in one_line(captured.err)
    assert "EN 50318:2002 at 250 km/h" in captured.out
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["en50318"]["statistics"]["mean_N"] > 100
    assert {"contact_force.png", "support_uplift.png"} <= set(summary["files"])
    time = pd.read_csv(tmp_path / "results.csv")["time"].tolist()
    assert time == [0.001 * n for n in range(len(time))]  # start + n·h, not a running sum


def test_a_run_too_short_to_evaluate_still_has_its_plots(project_tree, tmp_path, capsys):
    """0.3 s covers 21 m of the 240–360 m section: no statistics, but the force and uplift figures
    of what was run (the low-pass line too: 300 samples are six periods of 20 Hz)."""
    assert run(project_tree, tmp_path, "--stop-time", "0.3") == 0
    assert "no EN 50318 evaluation" in capsys.readouterr().out
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["en50318"]["evaluated"] is False
    for figure in ("contact_force.png", "support_uplift.png"):
        assert figure in summary["files"]
        assert (tmp_path / figure).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_bad_pantograph_parameter_is_reported_with_its_reason(project_tree, tmp_path, capsys):
    """The Pantograph is instantiated first: its messages used to be filed under the Catenary."""
    assert run(project_tree, tmp_path, "--stop-time", "0.01", "--set", "Pantograph.head.mass_kg=-1") == 2
    err = one_line(capsys.readouterr().err)
    assert "component 'Pantograph'" in err and "'head.mass_kg' must be positive" in err
    assert "PyObject_CallMethod" not in err   # pythonfmu's echo of the same exception, left out


@pytest.mark.parametrize("assignment, reason", [
    ("Catenary.no_such_parameter=3", "component 'Catenary' (FMU '../fmus/Catenary.fmu') has no variable"),
    ("Nowhere.x=3", "is not 'component.variable' of a known component"),
])
def test_a_bad_override_is_named_as_the_option_that_gave_it(project_tree, tmp_path, capsys, assignment, reason):
    assert run(project_tree, tmp_path, "--stop-time", "0.01", "--set", assignment) == 2
    err = one_line(capsys.readouterr().err)
    name = assignment.partition("=")[0]
    assert err.startswith(f"pantocat: error: --set {name}: ") and reason in err
    assert "parameter_overrides" not in err
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == "failed"


def test_stop_time_inf_is_called_not_finite(project_tree, tmp_path, capsys):
    assert run(project_tree, tmp_path, "--stop-time", "inf") == 2
    assert "finite" in one_line(capsys.readouterr().err)


def test_a_corrupt_fmu_is_refused_with_exit_2(project_tree, tmp_path, capsys):
    shutil.copytree(project_tree / "scenarios", tmp_path / "scenarios")
    (tmp_path / "fmus").mkdir()
    shutil.copy(project_tree / "fmus" / "Catenary.fmu", tmp_path / "fmus")
    corrupt_one_entry(project_tree / "fmus" / "Pantograph.fmu", tmp_path / "fmus" / "Pantograph.fmu", ".py")
    assert run(tmp_path, tmp_path / "out", "--stop-time", "0.01") == 2
    err = one_line(capsys.readouterr().err)
    assert "Pantograph.fmu" in err and "corrupt archive: entry 'resources/" in err


@pytest.mark.parametrize("verdict, status", [(True, 0), (False, 1)])
def test_run_exit_status_follows_the_en50318_verdict_as_validate_does(monkeypatch, tmp_path, verdict, status,
                                                                     capsys):
    statistics = {"mean_N": 115.0}
    report = {"steps": 1, "end_time": 1.0, "start_time": 0.0, "wall_time_s": 1.0, "rejected_steps": 0,
              "replayed_steps": 0, "iterations_per_step": {"mean": 1.0, "max": 1}, "speed_kmh": 250.0,
              "en50318": {"statistics": statistics, "ranges": {"mean_N": [110, 120]},
                          "checks": {"mean_N": verdict}, "pass": verdict}}
    monkeypatch.setattr(pantocat.cli, "run_scenario", lambda *args, **kwargs: report)
    assert main(["run", "any.ssd", "--out", str(tmp_path), "--no-progress"]) == status
    assert ("overall: PASS" if verdict else "overall: FAIL") in capsys.readouterr().out


def test_validate_via_fmu_with_a_failing_fmu_reports_it_and_writes_the_json(project_tree, tmp_path, capsys):
    """One active-set iteration: every step is discarded."""
    report = tmp_path / "report.json"
    code = main(["validate", "en50318", "--via", "fmu", "--speed", "250", "--no-progress", "--json", str(report),
                 "--scenario", str(project_tree / "scenarios" / "en50318_250kmh.ssd"),
                 "--set", "catenary.solver.max_active_set_iterations=1"])
    err = one_line(capsys.readouterr().err)
    assert code == 2  # refused at its first step: the input is unusable
    assert "active set did not settle" in err and "0 of 1 run(s)" in err
    partial = json.loads(report.read_text())
    assert partial["complete"] is False and partial["runs"] == [] and "minimum step size" in partial["reason"]

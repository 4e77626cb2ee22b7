"""The EN 50318 scenario through the FMUs and the master: same physics as the standalone solver, and its error paths."""
from __future__ import annotations

import json
import shutil

import numpy as np
import pandas as pd
import pytest

import master
from pantocat.cli import main
from pantocat.cosim import run_scenario


@pytest.fixture(scope="module")
def standalone_250(standalone_validation):
    """The standalone solver's history of the full 250 km/h reference run (the validation's CSV)."""
    return pd.read_csv(standalone_validation.out_dir / "en50318_250kmh.csv")


def test_co_simulation_converges_to_the_strongly_coupled_solver(project_tree, tmp_path, standalone_250):
    """Iterated to a tight tolerance, the co-simulation is the monolithic step's solution."""
    report = run_scenario(project_tree / "scenarios" / "en50318_250kmh.ssd", tmp_path, stop_time=0.2, progress=False,
                          settings={"absoluteTolerance": 1e-12, "relativeTolerance": 0})
    cosim = pd.read_csv(tmp_path / "results.csv")
    n = len(cosim)
    assert n == 201 and report["complete"]
    assert np.allclose(cosim["Catenary.contact_force_N"], standalone_250["contact_force_N"][:n], rtol=0, atol=1e-6)
    assert np.allclose(cosim["Pantograph.head_height_m"], standalone_250["head_height_m"][:n], rtol=0, atol=1e-10)
    assert report["iterations_per_step"]["max"] <= 5


def test_scenario_tolerance_bounds_the_coupling_error(project_tree, tmp_path, standalone_250):
    """The scenario's absoluteTolerance (1e-6 m on the head height) with the quadratic predictor:
    most steps converge in one iteration, and the contact force stays within a few times what a
    head error of atol means through the penalty contact, k_c * atol = 0.05 N (each step's error
    carries over into the next; it does not grow)."""
    report = run_scenario(project_tree / "scenarios" / "en50318_250kmh.ssd", tmp_path, stop_time=0.5, progress=False)
    cosim = pd.read_csv(tmp_path / "results.csv")
    n = len(cosim)
    error = np.abs(cosim["Catenary.contact_force_N"] - standalone_250["contact_force_N"][:n]).to_numpy()
    assert error.max() <= 4 * 50e3 * 1e-6
    assert error[n // 2:].max() <= 2 * error[:n // 2].max()
    assert error.max() > 1e-3  # (not the tight run above: the tolerance is felt)
    assert report["iterations_per_step"]["mean"] < 1.3


def test_checkpoints_with_replay_leave_the_run_bit_identical(project_tree):
    """The scenarios save the FMU states every 10th step; with a tolerance that makes one step
    in five iterate, every such step replays the accepted steps since its checkpoint, and the
    run is the same to the last bit as with a state saved at every step."""
    import master
    scenario = project_tree / "scenarios" / "en50318_300kmh.ssd"
    runs = [master.simulate(scenario, stop_time=0.3, settings={"absolute_tolerance": 3e-7,
                                                                "checkpoint_interval": interval})
            for interval in (1, 10)]
    every, sparse = runs
    assert 1.05 < every.iterations_per_step_mean < 1.5
    assert every.replayed_steps == 0 < sparse.replayed_steps
    assert every.results.columns == sparse.results.columns and every.results.rows == sparse.results.rows


def test_run_writes_results_as_it_goes_and_a_summary(project_tree, tmp_path, capsys):
    code = main(["run", str(project_tree / "scenarios" / "en50318_300kmh.ssd"), "--stop-time", "0.05",
                 "--out", str(tmp_path), "--no-progress"])
    assert code == 0
    assert (tmp_path / "results.csv").read_text().split(",", 1)[0] == "time"
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["complete"] and summary["steps"] == 50 and summary["speed_kmh"] == 300.0
    assert "50 steps" in capsys.readouterr().out


def test_a_slave_failing_mid_run_keeps_what_was_computed(project_tree, tmp_path, capsys):
    """Two spans and a start 20 m before the last anchor: the pantograph runs off the wires."""
    code = main(["run", str(project_tree / "scenarios" / "en50318_250kmh.ssd"), "--stop-time", "1.0",
                 "--set", "Catenary.geometry.n_spans=2", "--set", "Pantograph.run.start_position_m=130",
                 "--out", str(tmp_path), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 1
    assert "Catenary" in err and "incomplete" in err
    rows = pd.read_csv(tmp_path / "results.csv")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert not summary["complete"] and len(rows) > 100
    assert rows["time"].iloc[-1] == pytest.approx(summary["end_time"])


def test_a_step_the_catenary_cannot_settle_is_discarded_and_retried_smaller(project_tree, tmp_path, capsys):
    """With one active-set iteration allowed, the catenary's steps cannot settle: each answers
    fmi2Discard with the reason, the master rolls back and halves the step down to the minimum,
    then stops with a message naming the component, the time and why."""
    code = main(["run", str(project_tree / "scenarios" / "en50318_250kmh.ssd"), "--stop-time", "0.1",
                 "--set", "Catenary.solver.max_active_set_iterations=1", "--out", str(tmp_path), "--no-progress"])
    err = capsys.readouterr().err
    assert code != 0
    assert "minimum step size 0.000125" in err and "fmi2Discard" in err
    assert "active set did not settle within 1 iteration(s)" in err
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert not summary["complete"] and summary["rejected_steps"] == 4  # 1 ms, 0.5, 0.25, 0.125 ms


def test_master_settings_from_the_command_line(project_tree, tmp_path, capsys):
    scenario = str(project_tree / "scenarios" / "en50318_250kmh.ssd")
    code = main(["run", scenario, "--stop-time", "0.02", "--setting", "absoluteTolerance=1e-12",
                 "--setting", "extrapolation=0", "--out", str(tmp_path / "tight"), "--no-progress"])
    assert code == 0
    tight = json.loads((tmp_path / "tight" / "summary.json").read_text())
    assert tight["iterations_per_step"]["mean"] > 1.5  # no predictor, tight tolerance: more iterations
    assert main(["run", scenario, "--setting", "absoluteTolerance=-1", "--out", str(tmp_path / "bad"),
                 "--no-progress"]) == 2
    assert "absoluteTolerance" in capsys.readouterr().err
    assert main(["run", scenario, "--setting", "nonsense=1", "--out", str(tmp_path / "bad"), "--no-progress"]) == 2
    assert "nonsense" in capsys.readouterr().err


def test_missing_fmu_is_named(project_tree, tmp_path, capsys):
    lonely = tmp_path / "scenarios"
    lonely.mkdir()
    shutil.copy(project_tree / "scenarios" / "en50318_250kmh.ssd", lonely)
    assert main(["run", str(lonely / "en50318_250kmh.ssd"), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    assert "Pantograph.fmu" in capsys.readouterr().err


def test_scenario_that_is_not_xml(tmp_path, capsys):
    bad = tmp_path / "broken.ssd"
    bad.write_text("this is not XML")
    assert main(["run", str(bad), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    assert "broken.ssd" in capsys.readouterr().err


def test_unknown_fmu_parameter_is_named(project_tree, tmp_path, capsys):
    code = main(["run", str(project_tree / "scenarios" / "en50318_250kmh.ssd"), "--set", "Catenary.nope=1",
                 "--out", str(tmp_path), "--no-progress"])
    assert code == 2
    assert "nope" in capsys.readouterr().err


def test_non_physical_fmu_parameter_is_refused_before_the_first_step(project_tree, tmp_path, capsys):
    code = main(["run", str(project_tree / "scenarios" / "en50318_250kmh.ssd"),
                 "--set", "Catenary.contact_wire.tension_N=-1", "--out", str(tmp_path), "--no-progress"])
    assert code == 2
    assert "contact_wire.tension_N" in capsys.readouterr().err
    assert json.loads((tmp_path / "summary.json").read_text())["complete"] is False


def test_a_pantograph_and_an_air_table_that_disagree_on_the_direction_of_travel_are_warned_of(project_tree):
    from pantocat.cosim import direction_warnings
    with master.read_scenario(project_tree / "scenarios" / "multidomain_160kmh.ssd") as scenario:
        assert direction_warnings(scenario, {}) == []
        (warning,) = direction_warnings(scenario, {"Aerodynamics.operation.knee_leading": False})
        assert ("PantographVehicle.vehicle.pantograph_knee_leading = true" in warning
                and "Aerodynamics.operation.knee_leading = false" in warning)
        both = {"Aerodynamics.operation.knee_leading": False, "PantographVehicle.vehicle.pantograph_knee_leading": False}
        assert direction_warnings(scenario, both) == []
    with master.read_scenario(project_tree / "scenarios" / "multibody_160kmh.ssd") as scenario:
        assert direction_warnings(scenario, {"PantographVehicle.vehicle.pantograph_knee_leading": False}) == []


def test_a_run_that_changes_what_a_force_table_was_built_from_is_warned_of(project_tree):
    """The tables in the force-table FMUs hold the default pantograph's (and stagger's) loads."""
    from pantocat.cosim import table_warnings
    with master.read_scenario(project_tree / "scenarios" / "multidomain_160kmh.ssd") as scenario:
        assert table_warnings(scenario, {}) == []
        # friction does not move the linkage, the air or the current's path
        assert table_warnings(scenario, {"PantographVehicle.friction.knee_Nm": 3.0}) == []
        air, current = table_warnings(scenario, {"PantographVehicle.upper_arm.length_m": 1.7})
        assert "in Aerodynamics" in air and "in Electromagnetics" in current
        assert all("PantographVehicle.upper_arm.length_m = 1.7 (default 1.85)" in w for w in (air, current))
        (current,) = table_warnings(scenario, {"Catenary.geometry.stagger_m": 0.3})
        assert "in Electromagnetics" in current and "Catenary.geometry.stagger_m = 0.3 (default 0.2)" in current
    with master.read_scenario(project_tree / "scenarios" / "multibody_160kmh.ssd") as scenario:
        assert table_warnings(scenario, {"PantographVehicle.upper_arm.length_m": 1.7}) == []

"""`pantocat sweep`: the grid times the seeds on a Dask cluster (local, or one started here and given by
--scheduler), one row per run, failed runs as rows, resuming, FMUs extracted once per worker, and the
errors that stop a sweep before it starts."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pantocat import sweep
from pantocat.cli import main
from pantocat.cosim import run_scenario

from conftest import ROOT

SHORT_S = "0.2"
DASK = Path(sys.executable).parent / "dask"


def table(out: Path) -> pd.DataFrame:
    """The sweep's table, the same from the Parquet file and the CSV file."""
    parquet, csv = pd.read_parquet(out / "sweep.parquet"), pd.read_csv(out / "sweep.csv")
    pd.testing.assert_frame_equal(parquet.astype(object).where(parquet.notna(), None),
                                  csv.astype(object).where(csv.notna(), None), check_dtype=False)
    return parquet


def results(out: Path, run: str) -> pd.DataFrame:
    return pd.read_csv(out / "runs" / run / "results.csv")


def summary(folder: Path) -> dict:
    return json.loads((folder / "summary.json").read_text())


# --------------------------------------------------------------------------- before any run

@pytest.mark.parametrize("options, named", [
    (["--grid", "Catenary.contact_wire.tension_N"], "expected NAME=V1,V2"),
    (["--grid", "Catenary.contact_wire.tension_N=18000,,20000"], "an empty value"),
    (["--grid", "Catenary.contact_wire.tension_N=18000,18000"], "the value 18000 is given twice"),
    (["--grid", "Catenary.contact_wire.tension_N=1", "--grid", "Catenary.contact_wire.tension_N=2"], "given twice"),
    (["--grid", "Catenary.no_such_parameter=1,2"], "has no variable 'no_such_parameter'"),
    (["--grid", "Cat.contact_wire.tension_N=1,2"], "'Cat.contact_wire.tension_N' is not 'component.variable'"),
    (["--grid", "Catenary.contact_force_N=1,2"], "cannot be set before initialization"),
    (["--grid", "Catenary.contact_wire.tension_N=18000,high"], "'high' for 'Catenary.contact_wire.tension_N' is "
                                                                "not a valid Real"),
    (["--seeds", "2"], "has no track.seed parameter"),
    (["--seeds", "0"], "--seeds 0: expected a number of seeds"),
    ([], "nothing to sweep"),
    (["--grid", "Catenary.contact_wire.tension_N=1", "--workers", "0"], "--workers 0"),
    (["--grid", "Catenary.contact_wire.tension_N=1", "--stop-time", "-1"], "--stop-time must be"),
])
def test_a_sweep_that_cannot_start_exits_2_naming_the_option(project_tree, tmp_path, options, named, capsys):
    out = tmp_path / "sweep"
    code = main(["sweep", str(project_tree / "scenarios" / "en50318_250kmh.ssd"), "--out", str(out), *options])
    assert code == 2
    assert named in capsys.readouterr().err
    assert not (out / "sweep.csv").exists()


def test_seeds_go_to_the_track_seed_unless_the_grid_gives_it(project_tree, capsys):
    scenario = project_tree / "scenarios" / "multibody_160kmh.ssd"
    plan = sweep.plan_sweep(scenario, ["Catenary.contact_wire.tension_N=18000,20000"], 3)
    assert plan.seed_parameter == "PantographVehicle.track.seed"
    assert [run.values["seed"] for run in plan.runs] == [1, 2, 3, 1, 2, 3]
    assert len({run.name for run in plan.runs}) == 6
    assert plan.runs[0].bindings == {"Catenary.contact_wire.tension_N": "18000", "PantographVehicle.track.seed": "1"}
    unswept = sweep.plan_sweep(scenario, ["Catenary.contact_wire.tension_N=18000"])
    assert unswept.runs[0].values["seed"] == 1 and "PantographVehicle.track.seed" not in unswept.runs[0].bindings
    code = main(["sweep", str(scenario), "--seeds", "2", "--grid", "PantographVehicle.track.seed=3,4"])
    assert code == 2 and "give them one way" in capsys.readouterr().err
    no_seed = sweep.plan_sweep(project_tree / "scenarios" / "en50318_250kmh.ssd",
                               ["Catenary.contact_wire.tension_N=18000,20000"])
    assert "seed" not in no_seed.columns and len(no_seed.runs) == 2


# --------------------------------------------------------------------------- local cluster

def test_a_grid_times_two_seeds_on_a_local_cluster_of_two_workers(project_tree, tmp_path):
    out = tmp_path / "sweep"
    scenario = project_tree / "scenarios" / "multibody_160kmh.ssd"
    argv = ["sweep", str(scenario), "--grid", "PantographVehicle.run.speed_kmh=150,160",
            "--grid", "Catenary.contact_wire.tension_N=18000,20000", "--seeds", "2",
            "--stop-time", SHORT_S, "--out", str(out), "--no-progress"]
    assert main([*argv, "--workers", "2"]) == 0
    rows = table(out)
    assert len(rows) == 8 and (rows["status"] == "not evaluated").all()  # 0.2 s does not reach the analysed spans
    assert rows["reason"].str.contains("not the whole analysed section").all()
    assert sorted(zip(rows["PantographVehicle.run.speed_kmh"], rows["Catenary.contact_wire.tension_N"], rows["seed"])) \
        == [(v, t, s) for v in (150.0, 160.0) for t in (18000.0, 20000.0) for s in (1, 2)]
    assert rows["worker"].nunique() == 2
    assert (rows["end_time"] == float(SHORT_S)).all() and (rows["steps"] >= 200).all()
    assert rows["mean_N"].isna().all() and rows["contact_loss_count"].isna().all()
    by_run = {}
    for row in rows.itertuples(index=False):
        history = results(out, row.run)
        # each run has its own bindings: the pantograph has run v t, and the seed is the one in the row
        assert history["PantographVehicle.pantograph_position_m"].iloc[-1] == pytest.approx(
            row[1] / 3.6 * float(SHORT_S), rel=1e-9)
        assert (history["PantographVehicle.track.seed"] == row.seed).all()
        assert summary(out / "runs" / row.run)["complete"] is True
        by_run[row[1:4]] = history["Catenary.contact_force_N"].to_numpy()
    # the tension and the track's seed both change the contact force
    assert not np.array_equal(by_run[(160.0, 18000.0, 1)], by_run[(160.0, 20000.0, 1)])
    assert not np.array_equal(by_run[(160.0, 18000.0, 1)], by_run[(160.0, 18000.0, 2)])
    sweep_summary = summary(out)
    assert sweep_summary["complete"] and sweep_summary["runs"] == {"planned": 8, "finished_earlier": 0,
                                                                    "run_now": 8, "failed": 0}
    assert main(["report", str(out)]) == 0  # pantocat report reads the sweep's table
    assert "8 run(s)" in (out / "report.html").read_text(encoding="utf-8")
    assert main([*argv, "--workers", "0"]) == 2  # (refused before anything: the folder is left as it is)
    assert main(argv) == 0  # the same sweep again: nothing left to run (and no cluster started for it)
    assert summary(out)["runs"] == {"planned": 8, "finished_earlier": 8, "run_now": 0, "failed": 0}
    pd.testing.assert_frame_equal(table(out).drop(columns="worker"), rows.drop(columns="worker"))


def test_a_failing_run_is_a_row_the_others_go_on_and_the_same_sweep_resumes(project_tree, tmp_path, capsys):
    """One worker: the good run comes after the failed one (an FMU that answered fmi2Fatal) in the same
    process, and its results are those of a run alone."""
    out = tmp_path / "sweep"
    scenario = project_tree / "scenarios" / "en50318_250kmh.ssd"
    argv = ["sweep", str(scenario), "--grid", "Catenary.contact_wire.tension_N=-5,20000", "--stop-time", SHORT_S,
            "--workers", "1", "--out", str(out), "--no-progress"]
    assert main(argv) == 1
    rows = table(out).set_index("Catenary.contact_wire.tension_N")
    assert list(rows["status"]) == ["failed", "not evaluated"]
    assert "'contact_wire.tension_N' must be positive (got -5.0)" in rows.loc[-5.0, "reason"]
    assert "failed: Catenary.contact_wire.tension_N=-5" in capsys.readouterr().err
    good = rows.loc[20000.0, "run"]
    alone = run_scenario(scenario, tmp_path / "alone", {"Catenary.contact_wire.tension_N": "20000"},
                         stop_time=float(SHORT_S), progress=False)
    assert alone["complete"]
    pd.testing.assert_frame_equal(results(out, good), pd.read_csv(tmp_path / "alone" / "results.csv"))
    assert summary(out)["status"] == "failed" and summary(out)["runs"]["failed"] == 1

    finished = (out / "runs" / good / "results.csv").stat()
    assert main(argv) == 1  # the same sweep: the failed run again, the good one kept
    again = (out / "runs" / good / "results.csv").stat()
    assert (again.st_ino, again.st_mtime_ns) == (finished.st_ino, finished.st_mtime_ns)
    assert summary(out)["runs"] == {"planned": 2, "finished_earlier": 1, "run_now": 1, "failed": 1}
    resumed = table(out).set_index("Catenary.contact_wire.tension_N")
    assert list(resumed["status"]) == ["failed", "not evaluated"] and pd.isna(resumed.loc[20000.0, "worker"])
    assert resumed.loc[20000.0, "wall_time_s"] == rows.loc[20000.0, "wall_time_s"]

    other = ["sweep", str(scenario), "--grid", "Catenary.contact_wire.tension_N=20000", "--out", str(out)]
    assert main(other) == 2
    assert "holds a different sweep (its grid, stop_time differ)" in capsys.readouterr().err


@pytest.mark.slow
def test_an_interrupted_sweep_keeps_its_finished_rows_and_resumes(project_tree, tmp_path):
    out = tmp_path / "sweep"
    argv = [sys.executable, "-m", "pantocat", "sweep", str(project_tree / "scenarios" / "en50318_250kmh.ssd"),
            "--grid", "Catenary.contact_wire.tension_N=" + ",".join(str(18000 + 100 * k) for k in range(8)),
            "--stop-time", "0.05", "--workers", "1", "--out", str(out), "--no-progress"]
    process = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300
    while not (out / "sweep.csv").exists():  # (written after the first finished run)
        assert process.poll() is None and time.monotonic() < deadline
        time.sleep(0.2)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    assert "interrupted by SIGINT" in err and "(the same command resumes)" in err
    kept = table(out)
    assert 1 <= len(kept) < 8 and (kept["status"] == "not evaluated").all()
    assert summary(out)["status"] == "interrupted"
    done = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    # (a run the worker was in when the sweep stopped may have finished: it is found finished too)
    assert summary(out)["runs"]["finished_earlier"] >= len(kept) and len(table(out)) == 8


# --------------------------------------------------------------------------- a cluster of its own

@pytest.fixture
def dask_cluster(tmp_path):
    """A scheduler and one single-threaded worker, as `dask scheduler` and `dask worker` processes."""
    scheduler_file = tmp_path / "scheduler.json"
    started = []
    try:
        started.append(subprocess.Popen([str(DASK), "scheduler", "--scheduler-file", str(scheduler_file),
                                         "--host", "127.0.0.1", "--port", "0", "--no-dashboard"],
                                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        deadline = time.monotonic() + 60
        while not scheduler_file.exists():
            assert started[0].poll() is None and time.monotonic() < deadline, "the scheduler did not start"
            time.sleep(0.1)
        time.sleep(0.2)  # (written whole)
        started.append(subprocess.Popen([str(DASK), "worker", "--scheduler-file", str(scheduler_file),
                                         "--host", "127.0.0.1", "--nthreads", "1", "--no-nanny", "--no-dashboard"],
                                        cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        yield json.loads(scheduler_file.read_text())["address"]
    finally:
        for process in reversed(started):
            process.terminate()
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def test_the_same_sweep_on_a_cluster_given_by_its_scheduler_extracts_each_fmu_once(project_tree, tmp_path,
                                                                                   dask_cluster):
    from distributed import Client

    def count_extractions():  # (sent by value: the worker has no tests/ to import it from)
        import master.fmi2
        calls = []
        extract = master.fmi2.extract

        def counting(archive, dest):
            calls.append(Path(archive).name)
            return extract(archive, dest)
        master.fmi2.extract = counting
        master.fmi2.counted_extractions = calls

    with Client(dask_cluster, timeout="30s") as client:
        client.wait_for_workers(1, timeout=60)
        [worker] = client.scheduler_info()["workers"]
        client.run(count_extractions)
        out = tmp_path / "sweep"
        code = main(["sweep", str(project_tree / "scenarios" / "en50318_250kmh.ssd"), "--scheduler", dask_cluster,
                     "--grid", "Pantograph.run.speed_kmh=240,250,260", "--stop-time", "0.05", "--out", str(out),
                     "--no-progress"])
        assert code == 0
        rows = table(out)
        assert list(rows["Pantograph.run.speed_kmh"]) == [240.0, 250.0, 260.0]
        assert (rows["status"] == "not evaluated").all() and (rows["worker"] == worker).all()
        # three runs in the worker, each FMU extracted by the first only
        assert sorted(client.run(lambda: __import__("master.fmi2").fmi2.counted_extractions)[worker]) \
            == ["Catenary.fmu", "Pantograph.fmu"]


def test_a_scheduler_that_does_not_answer_exits_2(project_tree, tmp_path, capsys):
    out = tmp_path / "sweep"
    code = main(["sweep", str(project_tree / "scenarios" / "en50318_250kmh.ssd"), "--scheduler", "tcp://127.0.0.1:9",
                 "--grid", "Pantograph.run.speed_kmh=240,250", "--out", str(out)])
    assert code == 2
    assert "--scheduler tcp://127.0.0.1:9: cannot connect" in capsys.readouterr().err
    assert summary(out)["status"] == "failed"

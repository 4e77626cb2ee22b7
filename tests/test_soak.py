"""Soak: 100 short runs in one process through the Python API (pantocat.cosim.run_scenario): memory
flat, the temporary folder no fuller after the 100th run than after the first, empty at exit.

Flat means: after ten runs of warm-up, less than PER_RUN_GROWTH_KIB per run. What a run freed used
to wait for a rare full garbage collection (a pythonfmu slave is a reference cycle): the EN 50318
scenario grew by 5 MB per run, +390 MB over 100 runs. What remains, about 80 KiB per run, is
pythonfmu's (0.7.0): its C++ wrapper keeps a reference to the slave class it loads for every
instance (the classes stay alive, nothing in Python refers to them)."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest

from master_fmus import build_fmus
from test_master_reliability import with_faulty

from conftest import ROOT

RUNS = 100
PER_RUN_GROWTH_KIB = 200
# 100 runs in one process: what one run leaves behind must not add up
DRIVER = """
import json, os, sys
from pathlib import Path
from pantocat.cosim import run_scenario

scenario, out, stop_time, runs = Path(sys.argv[1]), Path(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
tmp = Path(os.environ["TMPDIR"])

def rss_kib():
    return int(Path("/proc/self/statm").read_text().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024

def temporary_entries():
    return sum(1 for _ in tmp.rglob("*"))

record = []
for n in range(1, runs + 1):
    report = run_scenario(scenario, out, stop_time=stop_time, progress=False, overwrite=True)
    assert report["complete"], report
    if n in (1, 10, runs // 2, runs):
        record.append({"run": n, "rss_kib": rss_kib(), "temporary_entries": temporary_entries()})
print(json.dumps(record))
"""


def soak(scenario, tmp_path, stop_time):
    private_tmp = tmp_path / "tmp"
    private_tmp.mkdir()
    done = subprocess.run([sys.executable, "-c", DRIVER, str(scenario), str(tmp_path / "out"), str(stop_time),
                           str(RUNS)], capture_output=True, text=True, env={**os.environ, "TMPDIR": str(private_tmp)},
                          cwd=ROOT, timeout=3600)
    assert done.returncode == 0, done.stderr
    record = {entry["run"]: entry for entry in json.loads(done.stdout.splitlines()[-1])}
    assert list(private_tmp.iterdir()) == [], "temporary files left at exit"
    return record, json.loads((tmp_path / "out" / "summary.json").read_text())


def assert_flat(record):
    # after the first runs (imports, first allocations, caches) the process must not grow
    growth_kib = record[RUNS]["rss_kib"] - record[10]["rss_kib"]
    assert growth_kib < PER_RUN_GROWTH_KIB * (RUNS - 10), record
    assert record[RUNS]["temporary_entries"] == record[1]["temporary_entries"], record


def test_one_hundred_runs_of_a_small_scenario_in_one_process(tmp_path):
    """Toy FMUs, one of them holding 16 MiB, as the catenary holds its model: an instance not freed
    shows at once. (The slow test below is the one that shows freed instances waiting for a full
    collection: with these toy FMUs the collector runs often enough by itself.)"""
    fmus = build_fmus(tmp_path / "fmus")
    scenario = with_faulty(tmp_path / "scenario", fmus, {"ballast_MiB": 16.0},
                           settings={"stepSize": "0.01", "algorithm": "iterated"})
    record, summary = soak(scenario, tmp_path, 0.1)
    assert_flat(record)
    assert summary["complete"] and summary["steps"] == 10


@pytest.mark.slow
def test_one_hundred_runs_of_the_en50318_scenario_in_one_process(tmp_path, built_fmus):
    (tmp_path / "scenarios").mkdir()
    shutil.copy(ROOT / "scenarios" / "en50318_250kmh.ssd", tmp_path / "scenarios")
    (tmp_path / "fmus").mkdir()
    for path in built_fmus.values():
        shutil.copy(path, tmp_path / "fmus" / path.name)
    record, summary = soak(tmp_path / "scenarios" / "en50318_250kmh.ssd", tmp_path, 0.005)
    assert_flat(record)
    assert summary["complete"] and summary["steps"] == 5

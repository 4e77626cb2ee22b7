"""Section 8 of ``make bench``: ``pantocat sweep`` on a local Dask cluster (benchmarks/run.py).

Short runs of ``scenarios/en50318_250kmh.ssd`` (STOP_TIME_S simulated, the speed swept so that
every run has a binding of its own), through :func:`pantocat.sweep.run_sweep` as the command
runs them:

- memory: MEMORY_RUNS runs on one worker; the worker's resident and peak memory after
  WARM_UP_RUNS runs and after the last. Hard target: the peak grows by less than
  PER_RUN_GROWTH_KIB a run in between (the criterion of tests/test_soak.py);
- throughput: runs per minute after the first WARM_UP_RUNS (imports, first loads), with one
  worker (the memory sweep) and with two (THROUGHPUT_RUNS runs).
"""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from pantocat import sweep

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "en50318_250kmh.ssd"
STOP_TIME_S = 0.05
MEMORY_RUNS = 100
THROUGHPUT_RUNS = 30
WARM_UP_RUNS = 10
PER_RUN_GROWTH_KIB = 200


def own_peak_kib() -> int:
    """This process's peak resident memory since it started its program [KiB]: ``VmHWM`` of
    /proc/self/status. Not ``ru_maxrss``: Linux carries the parent's peak over fork and exec
    into it, so a child of the bench (``run.py`` sections 4 and 8) counted the bench's own size
    (473 MiB once, after the bench had compiled kernels, for a run of 311 MiB)."""
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    raise RuntimeError("no VmHWM in /proc/self/status (the memory sections need Linux)")


def worker_memory_kib() -> tuple[int, int]:
    """(resident, peak) memory of the process it runs in, KiB."""
    resident = int(Path("/proc/self/statm").read_text().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024
    return resident, own_peak_kib()


def timed_sweep(workers: int, runs: int) -> dict:
    """A sweep of ``runs`` short runs on ``workers`` local workers: when each row came, the workers'
    memory after WARM_UP_RUNS and after the last run, the failed runs."""
    speeds = ",".join(f"{200 + 0.5 * k:g}" for k in range(runs))
    plan = sweep.plan_sweep(SCENARIO, [f"Pantograph.run.speed_kmh={speeds}"], stop_time=STOP_TIME_S)
    arrived, memory = [], {}
    with tempfile.TemporaryDirectory(prefix="pantocat_bench_sweep_") as tmp, \
            sweep.dask_client(workers=workers) as client:
        folder = sweep.sweep_folder(plan, Path(tmp) / "sweep")

        def on_row(row):
            arrived.append(time.perf_counter())
            if len(arrived) in (WARM_UP_RUNS, runs):
                memory[len(arrived)] = client.run(worker_memory_kib)

        outcome = sweep.run_sweep(plan, folder, client, progress=False, on_row=on_row)
    steady = (runs - WARM_UP_RUNS) / (arrived[-1] - arrived[WARM_UP_RUNS - 1])
    return {"workers": workers, "runs": runs, "runs_per_minute": 60.0 * steady, "memory": memory,
            "failed": len(outcome.failed)}


def measure() -> dict:
    return {"one": timed_sweep(1, MEMORY_RUNS), "two": timed_sweep(2, THROUGHPUT_RUNS)}


def report(measured: dict, section, table) -> bool:
    """Print section 8; True if the memory stayed flat and no run failed."""
    one, two = measured["one"], measured["two"]
    [(early_resident, early_peak)] = one["memory"][WARM_UP_RUNS].values()
    [(late_resident, late_peak)] = one["memory"][MEMORY_RUNS].values()
    growth_kib = late_peak - early_peak
    limit_kib = PER_RUN_GROWTH_KIB * (MEMORY_RUNS - WARM_UP_RUNS)
    flat = growth_kib < limit_kib
    failed = one["failed"] + two["failed"]
    section(f"10. pantocat sweep on a local Dask cluster: {STOP_TIME_S:g} s runs of {SCENARIO.name}")
    table([(f"worker after {WARM_UP_RUNS} runs", f"{early_resident / 1024:8.0f} MiB resident, "
                                                f"{early_peak / 1024:.0f} MiB peak"),
           (f"worker after {MEMORY_RUNS} runs", f"{late_resident / 1024:8.0f} MiB resident, "
                                               f"{late_peak / 1024:.0f} MiB peak"),
           ("peak growth in between", f"{growth_kib / 1024:8.1f} MiB   target < {limit_kib / 1024:.1f} MiB "
                                      f"({PER_RUN_GROWTH_KIB} KiB a run): {'PASS' if flat else 'FAIL'}"),
           ("throughput, 1 worker", f"{one['runs_per_minute']:8.1f} runs/min (runs {WARM_UP_RUNS + 1}–"
                                    f"{MEMORY_RUNS})"),
           ("throughput, 2 workers", f"{two['runs_per_minute']:8.1f} runs/min (runs {WARM_UP_RUNS + 1}–"
                                     f"{THROUGHPUT_RUNS}), {two['runs_per_minute'] / one['runs_per_minute']:.2f}x "
                                     "one worker"),
           ("failed runs", f"{failed:8d}")])
    return flat and failed == 0

"""Sweeps: one scenario run over the Cartesian product of parameter values and track seeds, on Dask.

    pantocat sweep SCENARIO --grid NAME=V1,V2,... [--grid ...] [--seeds N] [--seed-parameter NAME]
                   [--out DIR] [--overwrite] [--scheduler ADDRESS] [--workers N] [--stop-time S]
                   [--no-progress]

Every run is a ``pantocat run`` of the scenario (:func:`pantocat.cosim.run_scenario`, called
in a Dask worker process) with its bindings, ``NAME`` as ``pantocat run --set`` takes it
(``Component.parameter``). ``--seeds N`` adds the seeds 1 ... N of the scenario's track
seed: the ``track.seed`` parameter of the one component that has it, or ``--seed-parameter``.

The sweep writes, in ``DIR`` (default ``out/<scenario>_sweep``):

- ``runs/<name>/``: each run's folder as ``pantocat run`` writes it, the name made of the
  bindings (:func:`run_name`);
- ``sweep.parquet`` and ``sweep.csv``: one row per run (:data:`COLUMNS` and the grid's), rewritten as
  runs finish (every TABLE_EVERY_S at most) and at the end;
- ``summary.json``: the sweep's definition (scenario, grid, seeds, stop time), its status
  and the number of runs done, failed and found finished.

The runs go to a local cluster (``distributed.LocalCluster``: one single-threaded worker
process per core, or ``--workers``) or, with ``--scheduler``, to a running Dask cluster,
whose workers must see the scenario, its FMUs and ``DIR`` at the same paths (one machine, or
a shared file system) and have pantocat installed. A failed run is a row with its error;
the others go on. The same sweep again into the same folder runs only what is not
finished (a run is finished when its summary.json says complete), so an interrupted
sweep resumes where it stopped; an interrupted sweep writes the rows finished so far.

A worker process runs one run at a time, however many threads it has: the FMUs' libraries,
loaded once per process (each FMU is extracted once per process, see
:func:`master.fmi2.extract_cached`), and the master's bookkeeping are the process's.
"""
from __future__ import annotations

import argparse
import contextlib
import hashlib
import itertools
import logging
import math
import os
import re
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import master

from .cosim import parameter_value, run_scenario
from .outputs import OutputFolder, earlier_summary
from .study_runs import STATISTICS

SEED_PARAMETER = "track.seed"
RUNS_FOLDER = "runs"
TABLE = ("sweep.parquet", "sweep.csv")
# The table's columns after the run's name, the grid's columns and the seed (where the scenario has one):
# ``status`` as the studies give it (:mod:`pantocat.study_runs`: complete, not evaluated: the run did
# not cover the analysed section, failed), ``reason`` why not complete (the error of a failed run), the
# EN 50318 statistics and further statistics (empty unless complete), the master's counts, its wall
# time (loading, initializing, stepping: summary.json's wall_time_s) and the Dask worker that ran it
# (empty for a run found finished from an earlier sweep).
COLUMNS = ("status", "reason", *STATISTICS, "steps", "end_time", "iterations_per_step_mean", "wall_time_s",
           "worker")
# The table is rewritten as runs finish, at most this often (and at the end): a sweep stopped
# however abruptly keeps its rows up to a few seconds before (its runs' folders keep the rest).
TABLE_EVERY_S = 5.0
CONNECT_TIMEOUT_S = 10
WORKERS_TIMEOUT_S = 30
_NAME_LIMIT = 150
_SAFE = re.compile(r"[^A-Za-z0-9._=+-]")


class SweepError(ValueError):
    """A sweep the command cannot start; the message names the option, parameter or folder
    (a ValueError: unusable input, exit 2)."""


def parse_grid(texts: list[str]) -> list[tuple[str, list[str]]]:
    """``--grid NAME=V1,V2,...`` options as (name, values), in the order given.

    >>> parse_grid(["Catenary.contact_wire.tension_N=18000, 20000", "Pantograph.run.speed_kmh=250"])
    [('Catenary.contact_wire.tension_N', ['18000', '20000']), ('Pantograph.run.speed_kmh', ['250'])]
    >>> parse_grid(["tension_N:18000"])
    Traceback (most recent call last):
    ...
    pantocat.sweep.SweepError: --grid 'tension_N:18000': expected NAME=V1,V2,...
    """
    axes: list[tuple[str, list[str]]] = []
    for text in texts:
        name, sep, listed = text.partition("=")
        name = name.strip()
        if not sep or not name:
            raise SweepError(f"--grid {text!r}: expected NAME=V1,V2,...")
        values = [value.strip() for value in listed.split(",")]
        if any(not value for value in values):
            raise SweepError(f"--grid {text!r}: an empty value (values are separated by single commas)")
        repeated = sorted({value for value in values if values.count(value) > 1})
        if repeated:
            raise SweepError(f"--grid {text!r}: the value {repeated[0]} is given twice")
        if any(name == earlier for earlier, _ in axes):
            raise SweepError(f"--grid {name}: given twice (give all its values in one --grid)")
        axes.append((name, values))
    return axes


def run_name(bindings: dict[str, str]) -> str:
    """The folder name of the run with ``bindings`` (name -> value as given), one per bindings.

    The bindings as ``NAME=VALUE`` joined by ``__``; a name that would need other characters
    than letters, digits and ``._=+-``, or be longer than 150 characters, has them replaced
    (``_``) or is cut, and ends with a digest of the bindings, so that it stays unique.

    >>> run_name({"Catenary.contact_wire.tension_N": "18000", "PantographVehicle.track.seed": "2"})
    'Catenary.contact_wire.tension_N=18000__PantographVehicle.track.seed=2'
    >>> run_name({"P.mode": "a/b"})
    'P.mode=a_b__2f70d5d4'
    >>> run_name({})
    'scenario'
    """
    text = "__".join(f"{name}={value}" for name, value in bindings.items())
    if not text:
        return "scenario"
    safe = _SAFE.sub("_", text)
    if safe == text and len(text) <= _NAME_LIMIT:
        return text
    return f"{safe[:_NAME_LIMIT]}__{hashlib.sha256(text.encode('utf-8')).hexdigest()[:8]}"


@dataclass(frozen=True)
class Run:
    """One run of a sweep: its bindings as text (as ``--set`` gives them) and as the table holds them."""
    name: str
    bindings: dict[str, str]
    values: dict[str, Any]


@dataclass
class Plan:
    """A sweep checked against its scenario: the runs, the columns of the table, the definition."""
    scenario: Path
    stop_time: float | None
    axes: list[tuple[str, list[str]]]
    seed_parameter: str | None
    seeds: list[int] | None
    runs: list[Run] = field(default_factory=list)

    @property
    def columns(self) -> list[str]:
        """The table's columns: the run, the grid's names, ``seed`` (a scenario with a seed), COLUMNS."""
        seed = ["seed"] if self.seed_parameter is not None else []
        return ["run", *(name for name, _ in self.axes), *seed, *COLUMNS]

    @property
    def definition(self) -> dict:
        """What makes two sweeps the same (JSON-ready: compared with an earlier summary's)."""
        return {"scenario": str(self.scenario), "grid": [[name, list(values)] for name, values in self.axes],
                "seed_parameter": self.seed_parameter, "seeds": self.seeds, "stop_time": self.stop_time}


def _value_for(scenario, name: str, text: str):
    """``text`` as the value of ``name`` (what ``pantocat run --set`` does), or the SweepError naming it."""
    try:
        parameters, system_values = master.simulation.parameters_for_run(scenario, {name: text})
    except master.ScenarioError as err:
        raise SweepError(f"--grid {name}: {err.reason}") from None
    if name in system_values:
        return system_values[name]
    component, variable = scenario.split_name(name)
    return parameters[component.name][variable]


def seed_parameter_of(scenario, given: str | None) -> str | None:
    """The Integer parameter that takes the seeds: ``given``, else the ``track.seed`` of the one
    component that has it (None if no component has one)."""
    if given is not None:
        split = scenario.split_name(given)
        variable = split[0].variables.get(split[1]) if split else None
        if variable is None or not master.values.settable(variable):
            raise SweepError(f"--seed-parameter {given}: not a parameter of the scenario's components "
                             f"({', '.join(scenario.components)})")
        if variable.type != "Integer":
            raise SweepError(f"--seed-parameter {given}: a {variable.type} parameter; a seed is an Integer")
        return given
    found = [f"{name}.{SEED_PARAMETER}" for name, component in scenario.components.items()
             if SEED_PARAMETER in component.variables
             and master.values.settable(component.variables[SEED_PARAMETER])]
    if len(found) > 1:
        raise SweepError(f"several components have a {SEED_PARAMETER} ({', '.join(found)}): choose the one "
                         "the seeds go to with --seed-parameter")
    return found[0] if found else None


def plan_sweep(scenario_path: Path, grid: list[str], seeds: int | None = None, *,
               seed_parameter: str | None = None, stop_time: float | None = None) -> Plan:
    """Check the sweep against the scenario (every name and value, the seeds) and list its runs.

    The seeds 1 ... ``seeds`` go to the seed parameter (:func:`seed_parameter_of`); without
    ``seeds`` the runs keep the scenario's seed, which the table shows.
    """
    axes = parse_grid(grid)
    if seeds is not None and seeds < 1:
        raise SweepError(f"--seeds {seeds}: expected a number of seeds, 1 or more")
    if stop_time is not None and not (math.isfinite(stop_time) and stop_time > 0):
        raise SweepError(f"--stop-time must be a finite, positive number of seconds (got {stop_time})")
    scenario_path = Path(scenario_path).resolve()
    with master.read_scenario(scenario_path) as scenario:
        master.simulation.settings_for_run(scenario, None, None, stop_time)  # a scenario that cannot run at all
        typed = [[_value_for(scenario, name, text) for text in values] for name, values in axes]
        seed = seed_parameter_of(scenario, seed_parameter)
        if seeds is not None and seeds > 1 and seed is None:
            raise SweepError(f"--seeds {seeds}: {scenario_path.name} has no {SEED_PARAMETER} parameter in any "
                             "component; name the parameter that takes the seeds with --seed-parameter")
        if seed is not None and seeds is not None and any(name == seed for name, _ in axes):
            raise SweepError(f"--grid {seed}: the seeds are given by --seeds as well; give them one way")
        scenario_seed = None
        if seed is not None:
            component, variable = scenario.split_name(seed)
            scenario_seed = parameter_value(scenario, component, variable, {})
    plan = Plan(scenario=scenario_path, stop_time=stop_time, axes=axes, seed_parameter=seed,
                seeds=list(range(1, seeds + 1)) if seed is not None and seeds is not None else None)
    choices = [list(zip(values, kinds)) for (_, values), kinds in zip(axes, typed)]
    for combination in itertools.product(*choices, [(str(s), s) for s in plan.seeds or [None]]):
        *chosen, (seed_text, seed_value) = combination
        bindings = {name: text for (name, _), (text, _value) in zip(axes, chosen)}
        values = {name: value for (name, _), (_text, value) in zip(axes, chosen)}
        if plan.seeds is not None:
            bindings[seed] = seed_text
        if seed is not None:  # the seed the run has: swept, bound by the grid, or the scenario's
            values["seed"] = seed_value if plan.seeds is not None else values.get(seed, scenario_seed)
        plan.runs.append(Run(name=run_name(bindings), bindings=bindings, values=values))
    return plan


# --------------------------------------------------------------------------- in the worker

_ONE_RUN_AT_A_TIME = threading.Lock()


def dask_setup(worker) -> None:
    """Run by the local cluster's worker processes as they start (a Dask preload): Ctrl-C, which the
    terminal sends to them too, is the command's to handle; the command then stops them."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_in_worker(scenario: str, run_dir: str, bindings: dict[str, str], stop_time: float | None) -> dict:
    """One run (in a Dask worker): ``{"summary": the run's summary, "error": None or why it failed,
    "worker": the worker's address}``. A failure is an answer, not an exception: it is the run's."""
    with _ONE_RUN_AT_A_TIME:
        try:
            summary = run_scenario(Path(scenario), Path(run_dir), dict(bindings), stop_time=stop_time,
                                   progress=False, overwrite=True)
            error = None
        except Exception as err:
            summary = getattr(err, "run_summary", None)
            error = str(err) or type(err).__name__
    return {"summary": summary, "error": error, "worker": _worker_address()}


def _worker_address() -> str | None:
    from distributed import get_worker

    try:
        return get_worker().address
    except ValueError:  # not in a worker (called directly)
        return None


def _missing_paths(paths: list[str]) -> list[str]:
    """The ``paths`` this process cannot see (run in each worker before the sweep)."""
    return [path for path in paths if not os.path.exists(path)]


# --------------------------------------------------------------------------- the table

def row_of(plan: Plan, run: Run, summary: dict | None, error: str | None, worker: str | None) -> dict:
    """The table's row of ``run`` from its summary (None: it failed before writing one)."""
    summary = summary or {}
    row = {"run": run.name, **run.values}
    evaluation = summary.get("en50318") or {}
    statistics = {**(evaluation.get("statistics") or {}), **(evaluation.get("further_statistics") or {})}
    if summary.get("complete") is not True or error is not None:
        status, reason = "failed", error or summary.get("reason") or "failed"
    elif "statistics" not in evaluation:
        status, reason = "not evaluated", evaluation.get("why", "not a pantograph–catenary scenario")
    else:
        status, reason = "complete", None
    row.update(status=status, reason=reason, **{name: statistics.get(name, math.nan) for name in STATISTICS},
               steps=summary.get("steps", 0), end_time=summary.get("end_time", math.nan),
               iterations_per_step_mean=(summary.get("iterations_per_step") or {}).get("mean", math.nan),
               wall_time_s=summary.get("wall_time_s", math.nan), worker=worker)
    return {column: row.get(column) for column in plan.columns}


def write_table(plan: Plan, folder: OutputFolder, rows: dict[str, dict]) -> None:
    """DIR/sweep.parquet and DIR/sweep.csv: the rows found so far, in the plan's order."""
    import pandas as pd

    table = pd.DataFrame([rows[run.name] for run in plan.runs if run.name in rows], columns=plan.columns)
    for column in ("reason", "worker"):
        table[column] = table[column].astype("string")
    parquet, csv = TABLE
    folder.write(parquet, lambda path: table.to_parquet(path, index=False))
    folder.write(csv, lambda path: table.to_csv(path, index=False))


# --------------------------------------------------------------------------- the driver

def check_workers(workers: int | None) -> None:
    if workers is not None and workers < 1:
        raise SweepError(f"--workers {workers}: expected 1 or more")


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None) -> Iterator:
    """A Dask client: of the cluster at ``scheduler``, else of a local cluster of ``workers``
    single-threaded worker processes (default one per core), closed afterwards."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
        except (OSError, TimeoutError, ValueError) as err:
            raise SweepError(f"--scheduler {scheduler}: cannot connect ({err})") from None
        try:
            try:
                client.wait_for_workers(1, timeout=WORKERS_TIMEOUT_S)
            except TimeoutError:
                raise SweepError(f"--scheduler {scheduler}: no worker joined the cluster within "
                                 f"{WORKERS_TIMEOUT_S} s") from None
            yield client
        finally:
            client.close()
        return
    check_workers(workers)
    # No statistical profiler in the workers: its call trees of every stack it samples grew a worker
    # by 0.3 MiB a run, and sampling the running thread every 10 ms costs time.
    with dask.config.set({"distributed.worker.profile.enabled": False}):
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR, preload=[__name__])
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


@dataclass
class Outcome:
    """What a sweep did: its rows by run name (the table puts them in the plan's order) and the counts."""
    rows: dict[str, dict]
    finished_earlier: int = 0
    run_now: int = 0

    @property
    def failed(self) -> list[dict]:
        return [row for row in self.rows.values() if row["status"] == "failed"]


def run_sweep(plan: Plan, folder: OutputFolder, client=None, *, scheduler: str | None = None,
              workers: int | None = None, progress: bool = True,
              on_row: Callable[[dict], None] | None = None) -> Outcome:
    """Run ``plan`` into ``folder`` (:func:`sweep_folder`); write the table, also when interrupted.

    ``client``: the Dask client to run on; without one, the cluster that :func:`dask_client`
    opens for ``scheduler`` or ``workers``, only if a run is left to do: runs whose folder holds
    a complete summary from an earlier sweep with the same definition are not run again.
    ``on_row(row)`` is called as each run finishes. An exception (a KeyboardInterrupt, a
    cluster that cannot be reached) propagates with the ``outcome`` so far once the table and
    the summary are written.
    """
    outcome = Outcome(rows={})
    pending = []
    for run in plan.runs:
        run_dir = folder.file(f"{RUNS_FOLDER}/{run.name}")
        summary = earlier_summary(run_dir)
        if folder.resumed and summary is not None and summary.get("complete") is True:
            outcome.rows[run.name] = row_of(plan, run, summary, None, None)
            outcome.finished_earlier += 1
        else:
            pending.append((run, run_dir))
    _list_last(folder, RUNS_FOLDER)
    _save_counts(folder, plan, outcome)

    from tqdm import tqdm

    bar = tqdm(total=len(plan.runs), initial=outcome.finished_earlier, unit="run", desc="sweep",
               disable=not progress, file=sys.stderr)
    try:
        with contextlib.ExitStack() as cluster:
            if pending and client is None:
                client = cluster.enter_context(dask_client(scheduler, workers))
            if pending:
                _run_pending(plan, folder, client, pending, outcome, bar, on_row)
    except BaseException as err:
        bar.close()
        _finish(folder, plan, outcome, "interrupted" if isinstance(err, KeyboardInterrupt) else "failed",
                f"{err or 'interrupted'}")
        err.outcome = outcome
        raise
    bar.close()
    failed = len(outcome.failed)
    _finish(folder, plan, outcome, "complete" if not failed else "failed",
            None if not failed else f"{failed} of {len(plan.runs)} runs failed")
    return outcome


def _run_pending(plan: Plan, folder: OutputFolder, client, pending: list, outcome: Outcome, bar, on_row) -> None:
    """Submit the ``pending`` (run, folder) pairs and take their rows as they finish (see run_sweep)."""
    from distributed import as_completed

    _check_workers_see(client, [str(plan.scenario), str(folder.path.resolve())])
    futures = {}
    table_due = -math.inf
    try:
        for run, run_dir in pending:
            future = client.submit(run_in_worker, str(plan.scenario), str(run_dir.resolve()), run.bindings,
                                   plan.stop_time, pure=False)
            futures[future] = run
        for future in as_completed(futures):
            run = futures.pop(future)
            try:
                answer = future.result()
            except Exception as err:  # the task itself failed: its worker died, or it could not be sent
                answer = {"summary": earlier_summary(folder.path / RUNS_FOLDER / run.name),
                          "error": f"{type(err).__name__}: {err}", "worker": None}
            row = row_of(plan, run, answer["summary"], answer["error"], answer["worker"])
            outcome.rows[run.name] = row
            outcome.run_now += 1
            bar.update(1)
            if row["status"] == "failed":
                bar.set_postfix(failed=len(outcome.failed))
            if time.monotonic() >= table_due:
                _save_progress(folder, plan, outcome)
                table_due = time.monotonic() + TABLE_EVERY_S
            if on_row is not None:
                on_row(row)
    except BaseException:
        client.cancel(list(futures))  # (a cluster of its own would go on with them)
        raise


def sweep_folder(plan: Plan, out: Path, overwrite: bool = False) -> OutputFolder:
    """The sweep's output folder (the output-folder policy, :mod:`pantocat.outputs`): an earlier
    one taken over if it holds the same sweep, refused if it holds another (unless ``overwrite``)."""
    earlier = earlier_summary(out)
    same = earlier is not None and earlier.get("command") == "sweep" and earlier.get("definition") == plan.definition
    if earlier is not None and earlier.get("command") == "sweep" and not same and not overwrite:
        differs = [key for key, value in plan.definition.items() if (earlier.get("definition") or {}).get(key) != value]
        raise SweepError(f"--out {out}: holds a different sweep (its {', '.join(differs) or 'definition'} "
                         "differ); choose another folder or pass --overwrite")
    folder = OutputFolder(out, "sweep", overwrite=overwrite, resume=same)
    folder.update(definition=plan.definition)
    return folder


def _list_last(folder: OutputFolder, name: str) -> None:
    """List ``name`` (the runs' parent folder) after the runs, so that removing the sweep empties it first."""
    if name in folder.files:
        folder.files.remove(name)
    folder.files.append(name)


def _check_workers_see(client, paths: list[str]) -> None:
    try:
        missing = client.run(_missing_paths, paths)
    except Exception as err:  # a worker without pantocat cannot even unpickle the check
        raise SweepError(f"the Dask workers cannot run pantocat ({type(err).__name__}: {err}); install it "
                         "on them") from None
    blind = {worker: paths for worker, paths in missing.items() if paths}
    if blind:
        worker, paths = next(iter(blind.items()))
        raise SweepError(f"the Dask worker {worker} does not see {', '.join(paths)}: the workers need the "
                         "scenario, its FMUs and the output folder at the same paths")


def _save_counts(folder: OutputFolder, plan: Plan, outcome: Outcome) -> None:
    folder.update(runs={"planned": len(plan.runs), "finished_earlier": outcome.finished_earlier,
                        "run_now": outcome.run_now, "failed": len(outcome.failed)})


def _save_progress(folder: OutputFolder, plan: Plan, outcome: Outcome) -> None:
    write_table(plan, folder, outcome.rows)
    _save_counts(folder, plan, outcome)


def _finish(folder: OutputFolder, plan: Plan, outcome: Outcome, status: str, reason: str | None) -> None:
    _save_progress(folder, plan, outcome)
    folder.finish(status, reason)


# --------------------------------------------------------------------------- the command

def add_command(commands) -> None:
    """The ``sweep`` sub-command of the ``pantocat`` parser (``commands``: its sub-parsers)."""
    sweep = commands.add_parser("sweep", help="a scenario over a grid of parameter values and track seeds, "
                                              "on Dask (a local cluster, or --scheduler)")
    sweep.add_argument("scenario", type=Path, metavar="SCENARIO")
    sweep.add_argument("--grid", action="append", default=[], metavar="NAME=V1,V2,...",
                       help="a parameter and its values, NAME as --set of 'pantocat run' takes it, e.g. "
                            "Catenary.contact_wire.tension_N=18000,20000 (repeatable: the runs are every "
                            "combination)")
    sweep.add_argument("--seeds", type=int, metavar="N",
                       help="also run every combination with the track seeds 1 ... N")
    sweep.add_argument("--seed-parameter", metavar="NAME",
                       help=f"the parameter the seeds go to (default: the {SEED_PARAMETER} of the component "
                            "that has one)")
    sweep.add_argument("--out", type=Path, metavar="DIR",
                       help="sweep.parquet, sweep.csv, summary.json and runs/ (default out/<scenario>_sweep)")
    sweep.add_argument("--overwrite", action="store_true",
                       help="start afresh in an --out folder that holds an earlier run or a different sweep "
                            "(the same sweep again resumes without it)")
    sweep.add_argument("--scheduler", metavar="ADDRESS",
                       help="the scheduler of a running Dask cluster, e.g. tcp://10.0.0.5:8786 (default: a "
                            "local cluster)")
    sweep.add_argument("--workers", type=int, metavar="N",
                       help="worker processes of the local cluster (default: one per core)")
    sweep.add_argument("--stop-time", type=float, metavar="S", help="simulated time every run stops at [s]")
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar")
    sweep.set_defaults(handler=sweep_command)


def sweep_command(args: argparse.Namespace) -> int:
    from .cli import EXIT_DONE, EXIT_NOT_PASSED
    from .interrupts import exit_status

    if not args.grid and args.seeds is None:
        raise SweepError("nothing to sweep: give --grid NAME=V1,V2,... and/or --seeds N")
    if args.scheduler is not None and args.workers is not None:
        raise SweepError("--workers sizes the local cluster; a --scheduler's cluster has its own workers")
    check_workers(args.workers)
    plan = plan_sweep(args.scenario, args.grid, args.seeds, seed_parameter=args.seed_parameter,
                      stop_time=args.stop_time)
    out = args.out if args.out is not None else Path("out") / f"{args.scenario.stem}_sweep"
    table = out / TABLE[1]
    folder = sweep_folder(plan, out, args.overwrite)
    try:
        outcome = run_sweep(plan, folder, scheduler=args.scheduler, workers=args.workers,
                            progress=not args.no_progress)
    except KeyboardInterrupt as interrupt:
        done = len(interrupt.outcome.rows)
        print(f"pantocat: {interrupt or 'interrupted'}; {done} finished run{'' if done == 1 else 's'} in {table} "
              "(the same command resumes)", file=sys.stderr)
        return exit_status(interrupt)
    failed = outcome.failed
    statuses = [row["status"] for row in outcome.rows.values()]
    counts = ", ".join(f"{statuses.count(status)} {status}" for status in ("complete", "not evaluated", "failed")
                       if status in statuses)
    print(f"{len(plan.runs)} runs: {counts} ({outcome.run_now} run now, {outcome.finished_earlier} finished "
          f"earlier); table in {table} and {out / TABLE[0]}")
    for row in failed:
        print(f"  failed: {row['run']}: {row['reason']}", file=sys.stderr)
    return EXIT_NOT_PASSED if failed else EXIT_DONE

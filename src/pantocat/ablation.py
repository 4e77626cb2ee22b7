"""The ablation study: the full model, then each physical domain removed in turn.

``pantocat study ablation SCENARIO [--speed 160] [--seeds N] [--out DIR]``, every run over
the distance the scenario's own run covers (see :mod:`pantocat.speed_study`). Each case
(:data:`CASES`) is an SSP scenario derived from the given one (:func:`master.derive_scenario`):
a component dropped with its connections, or a parameter bound. The parts are found in
whichever component has them: a component by its FMU's model identifier or its name, a
parameter by its name. A case the scenario has no part for is a row ``not applicable``
with the reason, not an error.

The track irregularities are random: every case runs over ``N`` track seeds (the
parameter ``track.seed``, seeds 1..N; a scenario without it runs once per case), and a
case's change against the full model is taken seed by seed (the same track under both)
and then averaged; its spread is the standard deviation of those changes over the seeds.

Written in ``DIR``: each derived scenario (``no_vehicle.ssd``, rerun by hand with
``pantocat run DIR/no_vehicle.ssd --set …track.seed=2``; the command of every run is in
``summary.json``), each run's folder (``no_vehicle_seed2/``), ``ablation.csv`` (one row per
case, :data:`COLUMNS`), ``ablation_runs.csv`` (one row per run, every statistic),
``ablation.md`` and ``ablation.png`` (the change of mean and standard deviation per case,
error bars over the seeds).
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

import master

from .outputs import OutputFolder
from .study_runs import (STATISTICS, check_parameter, parameters_named, run_case, same_distance_stop_time,
                         speed_parameter)

SEED_PARAMETER = "track.seed"
FULL = "full"


@dataclass(frozen=True)
class Case:
    name: str
    what: str                      # the domain removed, in words
    drop: str | None = None        # the component removed: FMU model identifier or component name
    parameter: str | None = None   # or the parameter bound (its name in the FMU) ...
    value: Any = None              # ... to this value


CASES = (
    Case(FULL, "the scenario as given"),
    Case("no_aerodynamics", "aerodynamic forces (the Aerodynamics component removed)", drop="Aerodynamics"),
    Case("no_electromagnetics", "electromagnetic force (the Electromagnetics component removed)",
         drop="Electromagnetics"),
    Case("linear_droppers", "dropper non-linearity (linear droppers carry compression)", parameter="droppers.linear",
         value=True),
    Case("no_joint_friction", "friction in the pantograph joints", parameter="friction.enabled", value=False),
    Case("smooth_track", "track irregularities (smooth track)", parameter="track.smooth", value=True),
    Case("no_vehicle", "rail-vehicle dynamics (pantograph base fixed)", parameter="vehicle.enabled", value=False),
)

COLUMNS = ("case", "status", "reason", "seeds", "mean_N", "std_N", "delta_mean_N", "delta_std_N",
           "mean_N_spread", "std_N_spread", "delta_mean_N_spread", "delta_std_N_spread")


def variant(scenario, case: Case) -> tuple[list[str], dict[str, Any]] | str:
    """What ``case`` changes in ``scenario`` (components dropped, bindings), or why it does not apply.

    The removal of a part: every component of that model (or name), or the parameter in every
    component that has it.
    """
    if case.drop is not None:
        found = [c.name for c in scenario.components.values()
                 if case.drop in (c.name, c.model_description.coSimulation.modelIdentifier)]
        return (found, {}) if found else f"the scenario has no {case.drop} component"
    if case.parameter is not None:
        found = parameters_named(scenario, case.parameter)
        return ([], {name: case.value for name in found}) if found else \
            f"no component of the scenario has a parameter {case.parameter}"
    return [], {}


def run_ablation(scenario_path: Path, out_dir: Path, *, speed_kmh: float | None = 160.0, seeds: int = 1,
                 speed_parameter_name: str | None = None, overrides: dict | None = None,
                 stop_time: float | None = None, overwrite: bool = False,
                 progress: bool = True) -> tuple[list[dict], int]:
    """Run every case of :data:`CASES` over the seeds into ``out_dir``; return the case rows
    (:data:`COLUMNS`) and the number of seeds per case.

    ``speed_kmh`` None: the scenario's own speed. Unusable input is refused before the first run.
    """
    if not (isinstance(seeds, int) and seeds >= 1):
        raise ValueError(f"--seeds: expects a number of seeds of at least 1 (got {seeds})")
    if speed_kmh is not None and not (math.isfinite(speed_kmh) and speed_kmh > 0):
        raise ValueError(f"--speed: expects a positive speed in km/h (got {speed_kmh})")
    if Path(scenario_path).suffix.lower() != ".ssd":
        raise ValueError(f"{scenario_path}: the ablation study derives its variants from an .ssd file "
                         "(unpack a .ssp archive first)")
    overrides = dict(overrides or {})
    with master.read_scenario(scenario_path) as scenario:
        for name in overrides:
            check_parameter(scenario, name, "--set")
        if speed_kmh is not None:
            parameter = speed_parameter(scenario, speed_parameter_name)
            overrides[parameter] = float(speed_kmh)
            if stop_time is None:  # the distance of the scenario's own run
                stop_time = same_distance_stop_time(scenario, parameter, float(speed_kmh))
        seed_parameters = parameters_named(scenario, SEED_PARAMETER)
        changes = {case.name: variant(scenario, case) for case in CASES}
    taken = [name for name in seed_parameters if name in overrides]
    if taken:
        raise ValueError(f"--set {taken[0]}: the ablation study sets the track seed; choose the number with --seeds")
    seed_list = list(range(1, seeds + 1)) if seed_parameters else [None]

    folder = OutputFolder(out_dir, "study ablation", overwrite=overwrite)
    folder.update(scenario=str(scenario_path), speed_kmh=speed_kmh, overrides=overrides, stop_time=stop_time,
                  seed_parameters=seed_parameters, seeds=[s for s in seed_list if s is not None],
                  cases=[], runs=[])
    if not seed_parameters and seeds > 1:
        print(f"pantocat: note: no component of {scenario_path} has a parameter {SEED_PARAMETER}: "
              "one run per case", file=sys.stderr)
    runs = folder.summary["runs"]
    scenarios = {}  # every variant written before the first run: one the master refuses stops the study early
    try:
        for case in CASES:
            change = changes[case.name]
            if isinstance(change, str):
                continue
            scenarios[case.name] = scenario_path
            if case.name != FULL:
                drop, bindings = change
                scenarios[case.name] = folder.file(f"{case.name}.ssd")
                master.derive_scenario(scenario_path, scenarios[case.name], drop=drop, bindings=bindings,
                                       description=f"ablation case {case.name}: without {case.what}")
    except BaseException as err:
        folder.finish("interrupted" if isinstance(err, KeyboardInterrupt) else "failed",
                      f"{err or 'interrupted'} (while deriving the variants)")
        raise
    folder.save()
    try:
        for case in CASES:
            case_scenario = scenarios.get(case.name)
            if case_scenario is None:
                continue
            for seed in seed_list:
                run_overrides = dict(overrides)
                if seed is not None:
                    run_overrides.update({name: seed for name in seed_parameters})
                name = case.name if seed is None else f"{case.name}_seed{seed}"
                runs.append({"case": case.name, "seed": seed,
                             **run_case(case_scenario, folder.file(name), run_overrides, stop_time, progress)})
                folder.save()
    except BaseException as err:
        _write_tables(folder, changes, runs, len(seed_list))
        folder.finish("interrupted" if isinstance(err, KeyboardInterrupt) else "failed",
                      f"{err or 'interrupted'} (after {len(runs)} runs)")
        raise
    rows = _write_tables(folder, changes, runs, len(seed_list))
    folder.finish("complete")
    return rows, len(seed_list)


def case_rows(changes: dict, runs: list[dict]) -> list[dict]:
    """One row per case (:data:`COLUMNS`) from the runs: means over the seeds, changes against the
    full model seed by seed, spreads (standard deviation over the seeds; None with one seed).

    >>> runs = [{"case": "full", "seed": s, "status": "complete", "reason": None, "mean_N": m, "std_N": 10.0}
    ...         for s, m in ((1, 100.0), (2, 104.0))]
    >>> runs += [{"case": "smooth_track", "seed": s, "status": "complete", "reason": None, "mean_N": m, "std_N": 9.0}
    ...          for s, m in ((1, 101.0), (2, 106.0))]
    >>> row = case_rows({"full": ([], {}), "smooth_track": ([], {"A.track.smooth": True})}, runs)[1]
    >>> row["delta_mean_N"], row["delta_std_N"], row["mean_N_spread"], round(row["delta_mean_N_spread"], 4)
    (1.5, -1.0, 3.5355339059327378, 0.7071)
    """
    full = {run["seed"]: run for run in runs if run["case"] == FULL and run["status"] == "complete"}
    rows = []
    for case in CASES:
        change = changes.get(case.name)
        row = {key: None for key in COLUMNS}
        row.update(case=case.name)
        if change is None:
            continue
        if isinstance(change, str):
            row.update(status="not applicable", reason=change, seeds=0)
            rows.append(row)
            continue
        mine = [run for run in runs if run["case"] == case.name]
        done = [run for run in mine if run["status"] == "complete"]
        others = [run for run in mine if run["status"] != "complete"]
        statuses = sorted({run["status"] for run in others})
        reasons = "; ".join(dict.fromkeys(str(run["reason"]) for run in others)) or None
        if not mine:
            row.update(status="not run", reason="the study stopped before this case")
        elif not others:
            row.update(status="complete")
        elif done:
            row.update(status="partial", reason=f"{len(others)} of {len(mine)} runs {'/'.join(statuses)}: {reasons}")
        else:
            row.update(status=statuses[0] if len(statuses) == 1 else "failed", reason=reasons)
        row["seeds"] = len(done)
        for key in ("mean_N", "std_N"):
            values = [run[key] for run in done]
            deltas = [run[key] - full[run["seed"]][key] for run in done if run["seed"] in full]
            row[key], row[f"{key}_spread"] = _mean_and_spread(values)
            row[f"delta_{key}"], row[f"delta_{key}_spread"] = _mean_and_spread(deltas)
        rows.append(row)
    return rows


def _mean_and_spread(values: list[float]) -> tuple[float | None, float | None]:
    if not values:
        return None, None
    return float(np.mean(values)), (float(np.std(values, ddof=1)) if len(values) > 1 else None)


def _write_tables(folder: OutputFolder, changes: dict, runs: list[dict], seeds: int) -> list[dict]:
    rows = case_rows(changes, runs)
    folder.summary["cases"] = rows
    table = pd.DataFrame(rows, columns=list(COLUMNS))
    folder.write("ablation.csv", lambda path: table.to_csv(path, index=False))
    run_columns = ["case", "seed", *STATISTICS, "status", "reason", "wall_time_s", "folder", "command"]
    run_table = pd.DataFrame([{key: run.get(key) for key in run_columns} for run in runs], columns=run_columns)
    folder.write("ablation_runs.csv", lambda path: run_table.to_csv(path, index=False))
    text = format_markdown(rows, seeds)
    folder.write("ablation.md", lambda path: path.write_text(text, encoding="utf-8"))
    if any(row["delta_mean_N"] is not None for row in rows if row["case"] != FULL):
        folder.write("ablation.png", lambda path: plot_ablation(rows, seeds, path))
    return rows


def _with_spread(value, spread) -> str:
    if value is None:
        return "–"
    return f"{value:+.2f} ± {spread:.2f}" if spread is not None else f"{value:+.2f}"


def format_markdown(rows: list[dict], seeds: int) -> str:
    """The case rows as a Markdown table: means over the seeds, changes against the full model ± their spread."""
    what = {case.name: case.what for case in CASES}
    lines = [f"Contact force over the analysed section, {seeds} track seed(s); ± one standard deviation "
             "over the seeds (changes taken seed by seed against the full model).", "",
             "| case | without | status | seeds | mean [N] | σ [N] | Δmean [N] | Δσ [N] |",
             "|---|---|---|---|---|---|---|---|"]
    for row in rows:
        mean = "–" if row["mean_N"] is None else f"{row['mean_N']:.2f}"
        std = "–" if row["std_N"] is None else f"{row['std_N']:.2f}"
        status = row["status"] + (f" ({row['reason']})" if row["reason"] else "")
        lines.append(f"| {row['case']} | {'–' if row['case'] == FULL else what[row['case']]} | {status} | "
                     f"{row['seeds']} | {mean} | {std} | {_with_spread(row['delta_mean_N'], row['delta_mean_N_spread'])}"
                     f" | {_with_spread(row['delta_std_N'], row['delta_std_N_spread'])} |")
    return "\n".join(lines) + "\n"


def plot_ablation(rows: list[dict], seeds: int, path: Path) -> None:
    """Bars of Δmean and Δσ per case against the full model, error bars ± one standard deviation over the seeds."""
    from .plots import new_figure

    cases = [row for row in rows if row["case"] != FULL]
    figure = new_figure(figsize=(10, 6))
    labels = [row["case"] for row in cases]
    for k, (key, title) in enumerate((("delta_mean_N", "change of the mean contact force [N]"),
                                      ("delta_std_N", "change of its standard deviation [N]"))):
        axes = figure.add_subplot(2, 1, k + 1)
        values = [row[key] if row[key] is not None else 0.0 for row in cases]
        errors = [row[f"{key}_spread"] or 0.0 for row in cases]
        bars = axes.bar(labels, values, yerr=errors, capsize=4, color="tab:blue" if k == 0 else "tab:orange")
        for bar, row in zip(bars, cases):
            if row[key] is None:
                axes.annotate(row["status"], (bar.get_x() + bar.get_width() / 2, 0.0), ha="center",
                              va="bottom", fontsize="x-small", rotation=90, color="0.4")
        axes.axhline(0.0, color="black", linewidth=0.6)
        axes.set_ylabel(title, fontsize="small")
        axes.tick_params(labelsize="small")
        axes.grid(axis="y", alpha=0.3)
    figure.suptitle(f"Each domain removed against the full model: error bars ± one standard deviation over "
                    f"{seeds} track seed(s)", fontsize="medium")
    figure.savefig(Path(path))

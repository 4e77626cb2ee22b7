"""The speed study: one scenario at several running speeds, its contact-force statistics side by side.

``pantocat study speeds SCENARIO --speeds 120 160 200 [--out DIR]`` runs the scenario
once per speed (the speed is a parameter of the pantograph component: ``run.speed_kmh``
of whichever component has it, or ``--speed-parameter``), each run over the distance
the scenario's own run covers (its stop time scaled by its own speed over the run's;
``--stop-time`` instead stops every run at that time), and writes, in ``DIR``:

- ``speeds.csv``: one row per speed, ``speed_kmh`` then the statistics under the names of
  the EN 50318 report (:data:`pantocat.study_runs.STATISTICS`), then the run's ``status``,
  ``reason``, ``stop_time_s``, ``wall_time_s`` and ``folder``;
- ``speeds.md``: the same as a Markdown table, one column per speed;
- ``speeds.png``: each statistic against the speed;
- one folder per speed (``160kmh/``) as ``pantocat run`` writes it;
- ``summary.json``: the study's rows and each run's command line.
"""
from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

import master

from .outputs import OutputFolder
from .study_runs import STATISTICS, check_parameter, run_case, same_distance_stop_time, speed_parameter
from .validation import LABELS

COLUMNS = ("speed_kmh", *STATISTICS, "status", "reason", "stop_time_s", "wall_time_s", "folder")


def run_speed_study(scenario_path: Path, speeds_kmh, out_dir: Path, *, speed_parameter_name: str | None = None,
                    overrides: dict | None = None, stop_time: float | None = None, overwrite: bool = False,
                    progress: bool = True) -> list[dict]:
    """Run ``scenario_path`` at each of ``speeds_kmh`` into ``out_dir``; return the rows (see the module docstring).

    Unusable input (an unknown speed parameter or override, a speed that is not a positive
    number, a bad output folder) is refused before the first run.
    """
    speeds = list(dict.fromkeys(float(v) for v in speeds_kmh))
    bad = [v for v in speeds if not (math.isfinite(v) and v > 0)]
    if not speeds or bad:
        raise ValueError(f"--speeds: expects positive speeds in km/h (got {', '.join(map(str, speeds_kmh)) or 'none'})")
    overrides = dict(overrides or {})
    with master.read_scenario(scenario_path) as scenario:
        parameter = speed_parameter(scenario, speed_parameter_name)
        for name in overrides:
            check_parameter(scenario, name, "--set")
        stop_times = {speed: stop_time if stop_time is not None else same_distance_stop_time(scenario, parameter, speed)
                      for speed in speeds}
    if parameter in overrides:
        raise ValueError(f"--set {parameter}: the speed study sets the speed; choose the speeds with --speeds")
    folder = OutputFolder(out_dir, "study speeds", overwrite=overwrite)
    folder.update(scenario=str(scenario_path), speed_parameter=parameter, speeds_kmh=speeds, overrides=overrides,
                  stop_time=stop_time, rows=[])
    rows = folder.summary["rows"]
    try:
        for speed in speeds:
            run_folder = folder.file(f"{speed:g}kmh")
            rows.append({"speed_kmh": speed, **run_case(scenario_path, run_folder, {**overrides, parameter: speed},
                                                        stop_times[speed], progress, label=f"{speed:g} km/h")})
            folder.save()
    except BaseException as err:
        _write_tables(folder, rows)
        folder.finish("interrupted" if isinstance(err, KeyboardInterrupt) else "failed",
                      f"{err or 'interrupted'} (after {len(rows)} of {len(speeds)} speeds)")
        raise
    _write_tables(folder, rows)
    folder.finish("complete")
    return rows


def _write_tables(folder: OutputFolder, rows: list[dict]) -> None:
    table = pd.DataFrame([{key: row.get(key) for key in COLUMNS} for row in rows], columns=list(COLUMNS))
    folder.write("speeds.csv", lambda path: table.to_csv(path, index=False))
    text = format_markdown(rows)
    folder.write("speeds.md", lambda path: path.write_text(text, encoding="utf-8"))
    if any(row["status"] == "complete" for row in rows):
        folder.write("speeds.png", lambda path: plot_speeds(rows, path))


def format_markdown(rows: list[dict]) -> str:
    """The statistics as a Markdown table, one column per speed (a run without statistics: its status).

    >>> print(format_markdown([{"speed_kmh": 160.0, "status": "not evaluated", "reason": "short",
    ...                         **{key: None for key in STATISTICS}}]).splitlines()[2])
    | mean contact force [N] | not evaluated |
    """
    lines = ["| quantity | " + " | ".join(f"{row['speed_kmh']:g} km/h" for row in rows) + " |",
             "|---|" + "---|" * len(rows)]
    for key in STATISTICS:
        cells = [row["status"] if row[key] is None else _number(key, row[key]) for row in rows]
        lines.append(f"| {LABELS[key]} | " + " | ".join(cells) + " |")
    notes = [f"- {row['speed_kmh']:g} km/h: {row['status']}, {row['reason']}" for row in rows if row["reason"]]
    return "\n".join(lines + ([""] + notes if notes else [])) + "\n"


def _number(key: str, value) -> str:
    if key == "contact_loss_count":
        return f"{int(value)}"
    return f"{value:.4f}" if key == "contact_loss_longest_s" else f"{value:.2f}"


def plot_speeds(rows: list[dict], path: Path) -> None:
    """Each statistic of the evaluated runs against the speed, one panel each."""
    from .plots import new_figure

    evaluated = [row for row in rows if row["status"] == "complete"]
    figure = new_figure(figsize=(12, 9))
    speeds = [row["speed_kmh"] for row in evaluated]
    for k, key in enumerate(STATISTICS):
        axes = figure.add_subplot(4, 3, k + 1)
        axes.plot(speeds, [row[key] for row in evaluated], marker="o", color="tab:blue")
        axes.set_title(LABELS[key], fontsize="small")
        axes.tick_params(labelsize="x-small")
        axes.grid(alpha=0.3)
        if k >= len(STATISTICS) - 3:
            axes.set_xlabel("speed [km/h]", fontsize="small")
    figure.suptitle("Contact force over the analysed section against the running speed")
    figure.savefig(Path(path))

"""``pantocat report DIR``: one self-contained HTML page for a run, a study or a sweep folder.

The page needs nothing beyond itself: figures are embedded as base64 PNG (``data:``
URIs), styles inline, no scripts, no links out. What it shows depends on the folder:

- a run (``pantocat run``): the scenario and its parameters, the run's figures (contact
  force along the track with the analysed spans marked, uplift at the supports), the
  EN 50318 statistics with their ranges and verdicts, and the further statistics;
- a speed study: the table, the plot of each statistic against the speed, each run's figures;
- an ablation study: the case table, the bar chart, the spread over the seeds (each run's
  mean and standard deviation per case) and the full model's figures;
- a sweep (``sweep.csv``: one row per run, the grid values, ``seed``, the statistics,
  ``status``): the table, and each statistic's mean over the seeds against each numeric
  grid column with the spread over the seeds as error bars.
"""
from __future__ import annotations

import base64
import html
import io
import json
import math
from pathlib import Path

import pandas as pd

import master

from .en50318 import FURTHER_QUANTITIES, QUANTITIES
from .outputs import SUMMARY
from .study_runs import STATISTICS
from .sweep import COLUMNS as SWEEP_COLUMNS
from .validation import LABELS

SWEEP_TABLE = "sweep.csv"
_STYLE = """
body { font-family: sans-serif; margin: 2em auto; padding: 0 1.5em; max-width: 1100px; color: #222; }
h1 { font-size: 1.6em; } h2 { font-size: 1.25em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.9em; display: block; overflow-x: auto; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; }
th { background: #eee; } td.text, th.text { text-align: left; }
.pass { color: #176317; font-weight: bold; } .fail { color: #a31515; font-weight: bold; }
img { max-width: 100%; border: 1px solid #ddd; margin: 0.5em 0; }
.note { color: #555; font-size: 0.9em; }
"""


def write_report(folder: Path, html_path: Path | None = None) -> Path:
    """Write the report of ``folder`` to ``html_path`` (default ``folder/report.html``); return its path."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"report {folder}: not a folder (give the --out folder of pantocat run, study or sweep)")
    summary = _read_summary(folder)
    if (folder / SWEEP_TABLE).is_file():
        title, body = "Sweep", sweep_sections(folder, summary)
    elif summary is None:
        raise ValueError(f"report {folder}: neither {SUMMARY} nor {SWEEP_TABLE} found (not a folder pantocat wrote)")
    else:
        command = summary.get("command")
        sections = {"run": run_sections, "study speeds": speed_sections, "study ablation": ablation_sections}
        if command not in sections:
            raise ValueError(f"report {folder}: a report covers runs, speed and ablation studies and sweeps; "
                             f"this folder holds '{command}'")
        title, body = command.capitalize(), sections[command](folder, summary)
    target = Path(html_path) if html_path is not None else folder / "report.html"
    page = page_html(f"pantocat · {title} · {folder.name}", body)
    try:
        target.write_text(page, encoding="utf-8")
    except OSError as err:
        raise ValueError(f"report: cannot write {target} ({err.strerror})") from None
    return target


def _read_summary(folder: Path) -> dict | None:
    try:
        summary = json.loads((folder / SUMMARY).read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as err:
        raise ValueError(f"report {folder}: cannot read {SUMMARY} ({err})") from None
    return summary if isinstance(summary, dict) else None


# -- pieces of HTML --------------------------------------------------------------------------------
def page_html(title: str, body: list[str]) -> str:
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head>\n<body>\n"
            f"<h1>{html.escape(title)}</h1>\n" + "\n".join(body) + "\n</body></html>\n")


def _cell(value) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "<td>–</td>"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f"<td class=\"text\">{html.escape(str(value))}</td>"
    return f"<td>{value:.4g}</td>" if isinstance(value, float) else f"<td>{value}</td>"


def table_html(header: list[str], rows: list[list]) -> str:
    """An HTML table; numbers right-aligned to 4 significant digits, text escaped.

    >>> table_html(["a", "b"], [["x<y", 1.23456]])
    '<table><tr><th class="text">a</th><th>b</th></tr><tr><td class="text">x&lt;y</td><td>1.235</td></tr></table>'
    """
    head = "".join(('<th class="text">' if k == 0 else "<th>") + f"{html.escape(h)}</th>" for k, h in enumerate(header))
    body = "".join("<tr>" + "".join(_cell(v) for v in row) + "</tr>" for row in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def image_html(path: Path, alt: str) -> str:
    """``path`` (a PNG) embedded as a data URI; a note if it is not there."""
    if not path.is_file():
        return f"<p class=\"note\">({html.escape(path.name)} not written: {html.escape(alt)})</p>"
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f"<img alt=\"{html.escape(alt)}\" src=\"data:image/png;base64,{data}\">"


def figure_html(figure, alt: str) -> str:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    data = base64.b64encode(buffer.getvalue()).decode("ascii")
    return f"<img alt=\"{html.escape(alt)}\" src=\"data:image/png;base64,{data}\">"


def _definitions(items: dict) -> str:
    return table_html(["", "value"], [[key, value if isinstance(value, (int, float, str)) or value is None
                                       else json.dumps(value)] for key, value in items.items()])


def scenario_html(path: str | None, overrides: dict | None) -> str:
    """The scenario's components, their FMUs and bound parameters, and the overrides of the command."""
    parts = [f"<p>Scenario <code>{html.escape(str(path))}</code></p>"]
    if overrides:
        parts.append("<p>Overrides (<code>--set</code>):</p>" + _definitions(overrides))
    try:
        with master.read_scenario(path) as scenario:
            rows = [[f"{component.name}.{name}", bound.value if not isinstance(bound.value, bool)
                     else str(bound.value).lower(), component.source]
                    for component in scenario.components.values() for name, bound in component.parameters.items()]
            components = ", ".join(f"{c.name} ({c.source})" for c in scenario.components.values())
            settings = scenario.settings.to_annotation_attributes()
    except (master.MasterError, OSError, TypeError) as err:
        parts.append(f"<p class=\"note\">The scenario cannot be read now ({html.escape(str(err))}).</p>")
        return "\n".join(parts)
    parts.append(f"<p>Components: {html.escape(components)}</p>")
    parts.append("<p>Parameters bound in the scenario (the others keep the FMUs' defaults):</p>"
                 + table_html(["parameter", "value", "FMU"], rows))
    parts.append("<details><summary>master settings</summary>" + _definitions(settings) + "</details>")
    return "\n".join(parts)


# -- a run -----------------------------------------------------------------------------------------
def run_sections(folder: Path, summary: dict, *, heading: str = "h2") -> list[str]:
    parts = [f"<{heading}>Run <code>{html.escape(folder.name)}</code></{heading}>",
             f"<p>Status: <b>{html.escape(str(summary.get('status')))}</b>"
             + (f" ({html.escape(str(summary['reason']))})" if summary.get("reason") else "") + "</p>"]
    if heading == "h2":
        parts.append(scenario_html(summary.get("scenario"), summary.get("overrides")))
        run_facts = {key: summary.get(key) for key in ("steps", "end_time", "wall_time_s", "rejected_steps",
                                                       "replayed_steps") if key in summary}
        if "iterations_per_step" in summary:
            run_facts["iterations per step (mean)"] = summary["iterations_per_step"].get("mean")
        parts.append(_definitions(run_facts))
    for warning in summary.get("warnings") or []:
        parts.append(f"<p class=\"note\">warning: {html.escape(warning)}</p>")
    evaluation = summary.get("en50318")
    if not evaluation:
        parts.append("<p class=\"note\">No EN 50318 evaluation (not a pantograph–catenary run).</p>")
        return parts
    if "statistics" not in evaluation:
        parts.append(f"<p class=\"note\">No EN 50318 evaluation: {html.escape(evaluation['why'])}</p>")
        return parts
    speed = summary.get("speed_kmh")
    verdict = {True: "<span class=\"pass\">PASS</span>", False: "<span class=\"fail\">FAIL</span>",
               None: "no verdict (EN 50318:2002 gives ranges at 250 and 300 km/h only)"}[evaluation["pass"]]
    parts.append(f"<p>Statistics of the 20 Hz filtered contact force over the two central spans at "
                 f"{speed:g} km/h: {verdict}</p>")
    rows = []
    for key in QUANTITIES:
        bounds = (evaluation.get("ranges") or {}).get(key)
        check = (evaluation.get("checks") or {}).get(key)
        rows.append([LABELS[key], evaluation["statistics"][key],
                     "–" if bounds is None else f"{bounds[0]:g} to {bounds[1]:g}",
                     "–" if check is None else ("pass" if check else "FAIL")])
    for key in FURTHER_QUANTITIES:
        rows.append([LABELS[key], (evaluation.get("further_statistics") or {}).get(key), "–", "–"])
    parts.append(table_html(["quantity", "value", "EN 50318 range", "check"], rows))
    parts.append(image_html(folder / "contact_force.png", "contact force along the track, analysed spans shaded"))
    parts.append(image_html(folder / "support_uplift.png", "uplift at the supports"))
    return parts


def _sub_runs(folder: Path, names) -> list[str]:
    parts = []
    for name in names:
        summary = _read_summary(folder / name) if name and (folder / name).is_dir() else None
        if summary is None:
            parts.append(f"<p class=\"note\">run {html.escape(str(name))}: no summary</p>")
            continue
        parts.append("<details open><summary>run " + html.escape(name) + "</summary>"
                     + "\n".join(run_sections(folder / name, summary, heading="h3")) + "</details>")
    return parts


# -- studies ---------------------------------------------------------------------------------------
def speed_sections(folder: Path, summary: dict) -> list[str]:
    rows = summary.get("rows") or []
    parts = ["<h2>Speed study</h2>",
             f"<p>Status: <b>{html.escape(str(summary.get('status')))}</b>; the speed set through "
             f"<code>{html.escape(str(summary.get('speed_parameter')))}</code>"
             + (f"; every run stopped at {summary['stop_time']:g} s" if summary.get("stop_time") else "") + "</p>",
             scenario_html(summary.get("scenario"), summary.get("overrides")),
             "<h2>Statistics against the speed</h2>",
             table_html(["quantity", *(f"{row['speed_kmh']:g} km/h" for row in rows)],
                        [[LABELS[key], *(row.get(key) for row in rows)] for key in STATISTICS]
                        + [["status", *(row["status"] for row in rows)]]),
             image_html(folder / "speeds.png", "each statistic against the speed"),
             "<h2>The runs</h2>"]
    return parts + _sub_runs(folder, [row.get("folder") for row in rows])


def ablation_sections(folder: Path, summary: dict) -> list[str]:
    from .ablation import COLUMNS, FULL

    cases = summary.get("cases") or []
    runs = summary.get("runs") or []
    seeds = summary.get("seeds") or []
    parts = ["<h2>Ablation study</h2>",
             f"<p>Status: <b>{html.escape(str(summary.get('status')))}</b>; "
             f"{len(seeds) or 1} track seed(s) per case"
             + (f" ({', '.join(map(str, seeds))} of {', '.join(summary.get('seed_parameters') or [])})" if seeds else "")
             + (f"; every run stopped at {summary['stop_time']:g} s" if summary.get("stop_time") else "") + "</p>",
             scenario_html(summary.get("scenario"), summary.get("overrides")),
             "<h2>Each domain removed against the full model</h2>",
             "<p class=\"note\">Means over the seeds; changes taken seed by seed against the full model, "
             "spread: their standard deviation over the seeds.</p>",
             table_html(list(COLUMNS), [[case.get(key) for key in COLUMNS] for case in cases]),
             image_html(folder / "ablation.png", "change of mean and standard deviation per case"),
             "<h2>Spread over the seeds</h2>"]
    done = [run for run in runs if run.get("status") == "complete"]
    if done:
        parts.append(figure_html(_spread_figure(done), "each run's mean and standard deviation per case"))
    parts.append(table_html(["run", "case", "seed", "mean_N", "std_N", "status", "command"],
                            [[run.get("folder"), run.get("case"), run.get("seed"), run.get("mean_N"),
                              run.get("std_N"), run.get("status"), run.get("command")] for run in runs]))
    full = [run.get("folder") for run in runs if run.get("case") == FULL][:1]
    parts.append("<h2>The full model</h2>")
    return parts + _sub_runs(folder, full)


def _spread_figure(runs: list[dict]):
    from .plots import new_figure

    figure = new_figure(figsize=(10, 4))
    cases = list(dict.fromkeys(run["case"] for run in runs))
    for k, key in enumerate(("mean_N", "std_N")):
        axes = figure.add_subplot(1, 2, k + 1)
        for i, case in enumerate(cases):
            values = [run[key] for run in runs if run["case"] == case]
            axes.plot([i] * len(values), values, "o", alpha=0.7, color="tab:blue")
        axes.set_xticks(range(len(cases)), cases, rotation=30, ha="right", fontsize="small")
        axes.set_ylabel(LABELS[key], fontsize="small")
        axes.grid(alpha=0.3)
    figure.suptitle("Each run (one point per track seed)", fontsize="medium")
    return figure


# -- a sweep ---------------------------------------------------------------------------------------
_SWEEP_BOOKKEEPING = {"seed", "status", "reason", "error", "wall_time_s", "folder", "run", "command", "scenario",
                      *(column for column in SWEEP_COLUMNS if column not in STATISTICS)}


def sweep_sections(folder: Path, summary: dict | None) -> list[str]:
    table = pd.read_csv(folder / SWEEP_TABLE)
    statistics = [key for key in STATISTICS if key in table.columns]
    grid = [c for c in table.columns if c not in _SWEEP_BOOKKEEPING and c not in statistics]
    parts = ["<h2>Sweep</h2>",
             f"<p>{len(table)} run(s) over {', '.join(f'<code>{html.escape(c)}</code>' for c in grid) or 'no grid'}"
             + (f", seeds {', '.join(map(str, sorted(table['seed'].dropna().unique())))}" if "seed" in table else "")
             + "</p>"]
    if "status" in table:
        counts = table["status"].value_counts()
        parts.append("<p>" + ", ".join(f"{n} {html.escape(str(s))}" for s, n in counts.items()) + "</p>")
    if summary is not None and summary.get("scenario"):
        parts.append(scenario_html(summary.get("scenario"), summary.get("overrides")))
    numeric = [c for c in grid if pd.api.types.is_numeric_dtype(table[c])]
    if numeric and statistics:
        parts.append("<h2>Statistics against the grid (error bars: spread over the seeds)</h2>")
        parts.append(figure_html(_sweep_figure(table, numeric, [s for s in ("mean_N", "std_N") if s in statistics]
                                               or statistics[:2]), "statistics against the grid"))
    parts.append("<h2>Every run</h2>")
    parts.append(table_html(list(table.columns), table.astype(object).where(table.notna(), None).values.tolist()))
    return parts


def _sweep_figure(table: pd.DataFrame, grid: list[str], statistics: list[str]):
    from .plots import new_figure

    figure = new_figure(figsize=(10, 3.5 * len(grid)))
    done = table[table["status"] == "complete"] if "status" in table else table
    for row, column in enumerate(grid):
        for k, key in enumerate(statistics):
            axes = figure.add_subplot(len(grid), len(statistics), row * len(statistics) + k + 1)
            grouped = done.groupby(column)[key]
            spread = grouped.std(ddof=1).fillna(0.0)
            axes.errorbar(grouped.mean().index, grouped.mean().values, yerr=spread.values, marker="o", capsize=4)
            axes.set_xlabel(column, fontsize="small")
            axes.set_ylabel(LABELS.get(key, key), fontsize="small")
            axes.grid(alpha=0.3)
    return figure

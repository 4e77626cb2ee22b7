"""EN 50318:2002 validation: run the reference case at each speed, evaluate, report.

The report is plain JSON-ready data::

    {"case": "EN 50318:2002", "pass": bool | None, "complete": bool, "reason": str | None,
     "runs": [{"speed_kmh", "via", "wall_time_s", "simulated_time_s",
               "statistics": {quantity: value}, "ranges": {quantity: [lo, hi]} | None,
               "checks": {quantity: bool} | None, "pass": bool | None}]}

A run ``"via": "fmu"`` adds ``steps``, ``rejected_steps``, ``replayed_steps`` and
``iterations_per_step`` (``mean``, ``max``) of the master.

A run at a speed without acceptance ranges (the standard has them at 250 and
300 km/h only) carries ``None`` for ranges, checks and pass; the report's
``pass`` is None when no run could be judged, else whether every judged run
passed. ``complete`` is False (with the ``reason``) when a run failed or the
validation was interrupted: ``runs`` then holds the runs finished before.

>>> report = {"case": "EN 50318:2002", "pass": None, "runs": [{"speed_kmh": 200.0,
...     "statistics": {"mean_N": 117.25}, "ranges": None, "checks": None, "pass": None}]}
>>> print(format_table(report))
EN 50318:2002 at 200 km/h: no acceptance ranges at this speed, no verdict
  quantity                         value   accepted range
  mean contact force [N]          117.25   -
<BLANKLINE>
no run at 250 or 300 km/h: nothing validated
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import master

from modelkit.parameters import parse_assignment

from . import en50318
from .cosim import CATENARY_MODEL, component_of_model, run_scenario
from .outputs import OutputFolder
from .plots import plot_contact_force, plot_support_uplift
from .standalone import simulate

CASE = "EN 50318:2002"
# What a validation report gives of each run's evaluation (the further statistics are the studies')
REPORTED = ("statistics", "ranges", "checks", "pass")
LABELS = {
    "mean_N": "mean contact force [N]",
    "std_N": "standard deviation [N]",
    "stat_max_N": "statistical maximum [N]",
    "stat_min_N": "statistical minimum [N]",
    "max_N": "actual maximum [N]",
    "min_N": "actual minimum [N]",
    "uplift_support_max_mm": "max uplift at support [mm]",
    "contact_loss_percent": "contact loss [%]",
    "peak_to_peak_N": "peak to peak [N]",
    "contact_loss_count": "contact losses (raw force)",
    "contact_loss_longest_s": "longest contact loss [s]",
}


def output_files(out_dir: Path, speed_kmh: float) -> dict[str, Path]:
    """Where a run's history and figures go in ``out_dir``."""
    stem = f"en50318_{speed_kmh:g}kmh"
    return {"history": out_dir / f"{stem}.csv",
            "contact_force": out_dir / f"{stem}_contact_force.png",
            "support_uplift": out_dir / f"{stem}_support_uplift.png"}


def evaluate_run(result, speed_kmh: float) -> dict:
    """The report entry of one finished standalone run."""
    evaluation = en50318.verdicts(result, speed_kmh)
    return {"speed_kmh": speed_kmh, "via": "standalone", "wall_time_s": result.wall_time_s,
            "simulated_time_s": result.simulated_time_s,
            **{key: evaluation[key] for key in REPORTED}}


def run_via_fmu(scenario: Path, assignments, catenary_params, pantograph_params, speed_kmh: float,
                folder: OutputFolder | None, progress: bool) -> dict:
    """The report entry of one run of the EN 50318 ``scenario`` through the FMUs and the master.

    The model-prefixed ``--set`` assignments become overrides of the scenario's components of the
    Catenary and Pantograph FMUs (found by model identifier); the run goes from the pantograph's
    start to the last support, as the standalone one.
    """
    with master.read_scenario(scenario) as read:
        names = {}
        # (the EN 50318 case: the catenary and the two-mass reference pantograph)
        for model, identifier in (("catenary", CATENARY_MODEL), ("pantograph", "Pantograph")):
            component = component_of_model(read, identifier)
            if component is None:
                raise master.InvalidScenarioError(f"no component of the {identifier} FMU, or more than one",
                                                  file=scenario)
            names[model] = component.name
    overrides = {}
    for text in assignments:
        name, value = parse_assignment(text)
        model, _, key = name.partition(".")
        overrides[f"{names[model]}.{key}"] = value
    overrides[f"{names['pantograph']}.run.speed_kmh"] = speed_kmh
    track = catenary_params["geometry.n_spans"] * catenary_params["geometry.span_length_m"]
    stop = (track - pantograph_params["run.start_position_m"]) / (speed_kmh / 3.6)
    with tempfile.TemporaryDirectory(prefix="pantocat_validate_") as scratch:
        # (the folder was claimed for this validation: a run folder of an earlier one is replaced)
        target = Path(scratch) / "run" if folder is None else folder.file(f"en50318_{speed_kmh:g}kmh_fmu")
        report = run_scenario(scenario, target, overrides, stop_time=stop, progress=progress, overwrite=True)
    entry = {"speed_kmh": speed_kmh, "via": "fmu", "wall_time_s": report["wall_time_s"],
             "simulated_time_s": report["end_time"] - report["start_time"]}
    entry.update({key: report["en50318"][key] for key in REPORTED})
    entry.update({"steps": report["steps"], "rejected_steps": report["rejected_steps"],
                  "replayed_steps": report["replayed_steps"], "iterations_per_step": report["iterations_per_step"]})
    return entry


def overall_pass(runs: list[dict]) -> bool | None:
    verdicts = [run["pass"] for run in runs if run["pass"] is not None]
    return all(verdicts) if verdicts else None


def validate_en50318(catenary_params, pantograph_params, speeds, out_dir=None, progress: bool = False,
                     via: str = "standalone", assignments=(), overwrite: bool = False,
                     scenario: Path | None = None) -> dict:
    """Run the model at each speed (km/h) and evaluate it against EN 50318:2002.

    ``via="standalone"`` runs the strongly coupled solver; ``via="fmu"`` the EN 50318
    ``scenario`` (``scenarios/en50318_250kmh.ssd``; speed and stop time set per run)
    through the FMUs and the master, with the same ``--set`` ``assignments``.
    ``out_dir`` (a path, or an OutputFolder claimed already) follows the
    output-folder policy (:mod:`pantocat.outputs`; ``overwrite`` allows a folder
    holding an earlier run); each run's results
    are written as soon as that run finishes, and its summary.json holds the
    report so far. A failure or an interrupt propagates with the report of the
    runs finished before it as the exception's ``report`` (``"complete":
    false``, the ``reason``), also in summary.json.
    """
    if via == "fmu" and scenario is None:
        raise ValueError("validate_en50318(via='fmu') needs the scenario")
    if out_dir is None or isinstance(out_dir, OutputFolder):
        folder = out_dir
    else:
        folder = OutputFolder(out_dir, "validate en50318", overwrite=overwrite)
    report = {"case": CASE, "runs": [], "pass": None, "complete": False, "reason": None}
    try:
        for speed in speeds:
            speed_kmh = float(speed)
            if via == "fmu":
                report["runs"].append(run_via_fmu(scenario, assignments, catenary_params, pantograph_params,
                                                  speed_kmh, folder, progress))
            else:
                result = simulate(catenary_params, pantograph_params.with_overrides({"run.speed_kmh": speed_kmh}),
                                  progress=progress)
                if folder is not None:
                    write_run(folder, result, speed_kmh)
                report["runs"].append(evaluate_run(result, speed_kmh))
            report["pass"] = overall_pass(report["runs"])
            if folder is not None:
                folder.update(report=report)
    except BaseException as err:
        report["reason"] = f"{err or 'interrupted'} (after {len(report['runs'])} of {len(speeds)} run(s))"
        if folder is not None:
            folder.finish("interrupted" if isinstance(err, KeyboardInterrupt) else "failed", report["reason"],
                          report=report)
        err.report = report
        raise
    report["complete"] = True
    if folder is not None:
        folder.finish("complete", report=report)
    return report


def write_run(folder: OutputFolder, result, speed_kmh: float) -> None:
    """A standalone run's history and figures, each file written whole or not at all."""
    names = {role: path.name for role, path in output_files(folder.path, speed_kmh).items()}
    folder.write(names["history"], lambda path: result.history.to_csv(path, index=False))
    folder.write(names["contact_force"], lambda path: plot_contact_force(result, path, speed_kmh))
    folder.write(names["support_uplift"], lambda path: plot_support_uplift(result, path))


def _verdict(passed: bool | None) -> str:
    return {True: "PASS", False: "FAIL", None: "-"}[passed]


def format_table(report: dict) -> str:
    """Plain-text table: per speed, each quantity's value, accepted range and verdict."""
    lines = []
    for run in report["runs"]:
        speed = run["speed_kmh"]
        if run["ranges"] is None:
            lines.append(f"{report['case']} at {speed:g} km/h: no acceptance ranges at this speed, no verdict")
        else:
            lines.append(f"{report['case']} at {speed:g} km/h: {_verdict(run['pass'])}")
        lines.append(f"  {'quantity':<28} {'value':>9}   accepted range")
        for key, value in run["statistics"].items():
            if run["ranges"] is None:
                lines.append(f"  {LABELS[key]:<28} {value:>9.2f}   -")
            else:
                lo, hi = run["ranges"][key]
                lines.append(f"  {LABELS[key]:<28} {value:>9.2f}   {lo:g} to {hi:g}".ljust(58)
                             + _verdict(run["checks"][key]))
        lines.append("")
    lines.append({True: "overall: PASS", False: "overall: FAIL",
                  None: "no run at 250 or 300 km/h: nothing validated"}[report["pass"]])
    return "\n".join(lines)

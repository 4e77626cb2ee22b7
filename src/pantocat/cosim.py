"""Co-simulated runs: a scenario through the master, its results, and their EN 50318 evaluation.

The master knows FMI and SSP only; this module knows that a scenario holding
pantocat's Catenary FMU and one of its pantograph FMUs (Pantograph, the EN 50318
two-mass model, or PantographVehicle, the multibody pantograph on the rail vehicle;
the same catenary-side interface) is a pantograph–catenary run, finds
them by their FMU model identifiers (not by the names a scenario gives them)
and evaluates the recorded contact force and support uplift as
:mod:`pantocat.en50318` does for the standalone solver.

pandas, scipy.signal and matplotlib are imported where the results are read, filtered and
drawn, after the run: their imports take 1-3 s, which ``pantocat run`` would otherwise spend
before its first step.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np

import master

from .en50318 import SECTION_SLACK_M, analysed_section, verdicts
from .parameter_sets import speed_notes, validity_warnings
from .outputs import OutputFolder

if TYPE_CHECKING:
    import pandas as pd

# The pantograph FMUs a pantograph–catenary run may have: the EN 50318 one, the multibody one.
CATENARY_MODEL, PANTOGRAPH_MODELS = "Catenary", ("Pantograph", "PantographVehicle")
# Fields of the master's summary that the run's summary.json states in its own terms (status, reason).
_RESTATED = ("complete", "error")


@dataclass
class CosimResult:
    """A co-simulated pantograph–catenary run in the standalone solver's terms (see RunResult)."""
    history: pd.DataFrame
    time_step_s: float
    n_spans: int
    span_length_m: float
    support_positions_m: np.ndarray


def component_of_model(scenario, model_identifiers: str | tuple[str, ...]):
    """The one component whose FMU has one of ``model_identifiers`` (None if none or several)."""
    wanted = (model_identifiers,) if isinstance(model_identifiers, str) else model_identifiers
    found = [c for c in scenario.components.values()
             if c.model_description.coSimulation.modelIdentifier in wanted]
    return found[0] if len(found) == 1 else None


def parameter_value(scenario, component, name: str, overrides: dict):
    """What the run gives ``component.name``: an override, else the scenario's binding, else the FMU's start."""
    key = f"{component.name}.{name}"
    if key in overrides:
        return master.coerce(overrides[key], component.variables[name].type, what=key)
    if name in component.parameters:
        return component.parameters[name].value
    variable = component.variables[name]
    return master.parse_value(variable.start, variable.type, name=key)


def evaluation_input(scenario, results_csv: Path, overrides: dict) -> CosimResult | None:
    """The run's history in the standalone column names, on the nominal time grid; None if not ours."""
    catenary = component_of_model(scenario, CATENARY_MODEL)
    pantograph = component_of_model(scenario, PANTOGRAPH_MODELS)
    if catenary is None or pantograph is None:
        return None
    n_spans = int(parameter_value(scenario, catenary, "geometry.n_spans", overrides))
    span = float(parameter_value(scenario, catenary, "geometry.span_length_m", overrides))
    h = scenario.settings.step_size
    import pandas as pd  # (here, after the run: see the module's docstring)
    raw = pd.read_csv(results_csv)
    columns = {"position_m": f"{pantograph.name}.pantograph_position_m",
               "contact_force_N": f"{catenary.name}.contact_force_N"}
    columns.update({f"uplift_support_{k}_m": f"{catenary.name}.uplift_support_m[{k + 1}]" for k in range(n_spans + 1)})
    missing = [c for c in columns.values() if c not in raw.columns]
    if missing:
        raise ValueError(f"{results_csv}: the EN 50318 evaluation needs {', '.join(missing)} recorded "
                         "(the scenario's master 'outputs' setting)")
    # Rejected steps leave a finer, uneven grid; the 20 Hz filter wants the nominal, even one.
    time = raw["time"].to_numpy()
    grid = time[0] + h * np.arange(int(math.floor((time[-1] - time[0]) / h + 1e-9)) + 1)
    history = pd.DataFrame({"time": grid})
    for name, column in columns.items():
        history[name] = np.interp(grid, time, raw[column].to_numpy())
    return CosimResult(history=history, time_step_s=h, n_spans=n_spans, span_length_m=span,
                       support_positions_m=span * np.arange(n_spans + 1))


def speed_warnings(scenario, overrides: dict) -> list[str]:
    """The wave-speed notes for a pantograph–catenary scenario's speed (as ``validate`` gives them)."""
    catenary = component_of_model(scenario, CATENARY_MODEL)
    pantograph = component_of_model(scenario, PANTOGRAPH_MODELS)
    if catenary is None or pantograph is None:
        return []
    return speed_notes(float(parameter_value(scenario, pantograph, "run.speed_kmh", overrides)),
                       float(parameter_value(scenario, catenary, "contact_wire.tension_N", overrides)),
                       float(parameter_value(scenario, catenary, "contact_wire.linear_mass_kg_per_m", overrides)))


# One fact held by two FMUs: the direction the pantograph runs in (knee leading or trailing) decides
# how the air loads it, and the aerodynamic table reads it from its own parameter.
DIRECTION_PARAMETERS = (("PantographVehicle", "vehicle.pantograph_knee_leading"),
                        ("Aerodynamics", "operation.knee_leading"))


def direction_warnings(scenario, overrides: dict) -> list[str]:
    """A warning when the pantograph and the air-load table disagree on the direction of travel."""
    found = []
    for model, name in DIRECTION_PARAMETERS:
        component = component_of_model(scenario, model)
        if component is None or name not in component.variables:
            return []
        found.append((f"{component.name}.{name}", bool(parameter_value(scenario, component, name, overrides))))
    (first, a), (second, b) = found
    if a == b:
        return []
    return [f"warning: {first} = {str(a).lower()} but {second} = {str(b).lower()}: the air loads the pantograph "
            f"as if it ran the other way round; set both alike (--set)"]


def table_warnings(scenario, overrides: dict) -> list[str]:
    """A warning when a force-table FMU's table was built for another pantograph or catenary than the run's.

    ``make fmus`` builds the aerodynamic and electromagnetic tables from the default multibody
    pantograph (and, for the current's path, the default stagger), the same parameter files the
    PantographVehicle and Catenary FMUs take their start values from; a run that changes one of
    the values a table depends on gets the default pantograph's loads.
    """
    tables = {model: component_of_model(scenario, model) for model in ("Aerodynamics", "Electromagnetics")}
    if not any(tables.values()):
        return []   # (and the table packages not imported for the runs that have none)
    from aero_fmu.table import MULTIBODY_SECTIONS as AIR_SECTIONS
    from em_fmu.table import CATENARY_PARAMETERS, MULTIBODY_SECTIONS as CURRENT_SECTIONS

    pantograph = component_of_model(scenario, "PantographVehicle")
    catenary = component_of_model(scenario, CATENARY_MODEL)
    depends = {"Aerodynamics": [(pantograph, AIR_SECTIONS, ())],
               "Electromagnetics": [(pantograph, CURRENT_SECTIONS, ()), (catenary, (), CATENARY_PARAMETERS)]}
    warnings = []
    for model, sources in depends.items():
        table = tables[model]
        if table is None:
            continue
        changed = []
        for source, sections, names in sources:
            if source is None:
                continue
            for name, variable in source.variables.items():
                if variable.causality != "parameter" or not (name.split(".", 1)[0] in sections or name in names):
                    continue
                value = parameter_value(scenario, source, name, overrides)
                default = master.parse_value(variable.start, variable.type, name=name)
                if value != default:
                    changed.append(f"{source.name}.{name} = {value!r} (default {default!r})")
        if changed:
            warnings.append(f"warning: the force table in {table.name} was built (make fmus) with the default values "
                            f"of what it depends on, but the run sets {', '.join(changed)}: its loads are those of "
                            f"the default {'pantograph' if model == 'Aerodynamics' else 'pantograph and catenary'}")
    return warnings


def result_warnings(scenario, results_csv: Path, overrides: dict) -> list[str]:
    """Warnings for recorded results outside the catenary model's validity (see parameter_sets.validity_warnings)."""
    catenary = component_of_model(scenario, CATENARY_MODEL)
    if catenary is None:
        return []
    column = f"{catenary.name}.uplift_m"
    import pandas as pd  # (here, after the run: see the module's docstring)
    uplift = pd.read_csv(results_csv, usecols=lambda name: name == column)
    if column not in uplift:
        return []
    return validity_warnings(float(uplift[column].abs().max()),
                             float(parameter_value(scenario, catenary, "geometry.system_height_m", overrides)))


def evaluate(scenario, folder: OutputFolder, report: dict, overrides: dict, *, short_run_plots: bool = False
             ) -> list[str]:
    """Add the EN 50318 evaluation, the plots and the validity warnings of the results to
    ``report``; return those warnings.

    A run that ended early (failed, or stopped by --stop-time) is evaluated if it covered the
    analysed section; otherwise the report says why not, and its plots are written only if
    ``short_run_plots`` (``pantocat run`` asks for them; a sweep of short runs does not).
    """
    from . import plots

    results_csv = folder.path / "results.csv"
    notes = result_warnings(scenario, results_csv, overrides)
    report["warnings"] = report.get("warnings", []) + notes
    evaluated = evaluation_input(scenario, results_csv, overrides)
    if evaluated is None:
        return notes
    pantograph = component_of_model(scenario, PANTOGRAPH_MODELS)
    speed = float(parameter_value(scenario, pantograph, "run.speed_kmh", overrides))
    report["speed_kmh"] = speed
    x0, x1 = analysed_section(evaluated.n_spans, evaluated.span_length_m)
    position_m = evaluated.history["position_m"]
    first_m, last_m = float(position_m.min()), float(position_m.max())
    covered = first_m <= x0 + SECTION_SLACK_M and last_m >= x1 - SECTION_SLACK_M
    if covered or (short_run_plots and len(evaluated.history) > 1):
        folder.write("contact_force.png", lambda path: plots.plot_contact_force(evaluated, path, speed))
        folder.write("support_uplift.png", lambda path: plots.plot_support_uplift(evaluated, path))
    if not covered:
        report["en50318"] = {"evaluated": False,
                             "why": f"the run covered {first_m:.1f}–{last_m:.1f} m, not the whole analysed section "
                                    f"{x0:g}–{x1:g} m"}
        return notes
    report["en50318"] = verdicts(evaluated, speed)
    return notes


def run_scenario(scenario_path: Path, out_dir: Path, overrides: dict | None = None,
                 stop_time: float | None = None, progress: bool = True, settings: dict | None = None, *,
                 overwrite: bool = False, notify: Callable[[str], None] | None = None,
                 short_run_plots: bool = False) -> dict:
    """Run ``scenario_path`` with the master, writing results.csv, summary.json and plots to ``out_dir``.

    ``out_dir`` follows the output-folder policy (:mod:`pantocat.outputs`; ``overwrite``
    allows a folder holding an earlier run). results.csv is written as the run goes.
    Returns the summary (also in summary.json), with the EN 50318 statistics for a
    pantograph–catenary run that covered the analysed section, and ``warnings``
    (a speed near the wave speed, results outside the model's validity), each also
    passed to ``notify`` as it is found.

    A failure or an interrupt propagates, with summary.json saying ``"status":
    "failed"`` or ``"interrupted"`` and the ``reason``; the exception carries that
    summary as ``run_summary`` (a master error also the master's ``summary``). A run that
    failed after covering the analysed section is still evaluated.
    ``settings``: changes to the scenario's master settings (SSD annotation attribute
    names, e.g. ``{"absoluteTolerance": 1e-8}``). ``short_run_plots``: the plots also of a run
    that did not cover the analysed section.
    """
    overrides = dict(overrides or {})
    notify = notify or (lambda text: None)
    folder = OutputFolder(out_dir, "run", overwrite=overwrite)
    report = folder.summary
    report.update(scenario=str(scenario_path), overrides=overrides, settings=dict(settings or {}), warnings=[])
    stage = "reading the scenario"
    try:
        with master.read_scenario(scenario_path) as scenario:
            report["warnings"] = (speed_warnings(scenario, overrides) + direction_warnings(scenario, overrides)
                                  + table_warnings(scenario, overrides))
            for warning in report["warnings"]:
                notify(warning)
            folder.save()
            stage = "running"
            try:
                summary = _simulate(scenario, folder.file("results.csv"), overrides, stop_time, settings, progress)
            except master.SimulationError as err:
                if err.summary is not None and err.summary.steps > 0:
                    _take_master_summary(report, err.summary)
                    stage = "evaluating what was computed"
                    for warning in evaluate(scenario, folder, report, overrides, short_run_plots=short_run_plots):
                        notify(warning)
                raise
            _take_master_summary(report, summary)
            stage = "evaluating and writing the results"
            for warning in evaluate(scenario, folder, report, overrides, short_run_plots=short_run_plots):
                notify(warning)
        folder.finish("complete")
        return report
    except BaseException as err:
        summary = getattr(err, "summary", None)
        if stage == "running" and summary is not None:
            _take_master_summary(report, summary)
            stage = "initializing" if summary.steps == 0 else f"stepping (t = {summary.end_time:.6g} s)"
        if isinstance(err, KeyboardInterrupt):
            folder.finish("interrupted", f"{err or 'interrupted'} while {stage}")
        else:
            folder.finish("failed", str(err))
        err.run_summary = report
        raise


def _simulate(scenario, results_csv: Path, overrides, stop_time, settings, progress: bool):
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=1.0, unit="", bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} s simulated [{elapsed}]",
                   desc=Path(scenario.path).name, leave=False)

    def advance(t, stop):
        bar.total = stop
        bar.update(t - bar.n)  # tqdm redraws at most every 0.1 s

    try:
        return master.simulate(scenario, stop_time, parameter_overrides=overrides, settings=settings,
                               sink=master.CSVWriter(results_csv, flush_every=200),
                               progress=advance if bar else None)
    finally:
        if bar is not None:
            bar.close()


def _take_master_summary(report: dict, summary) -> None:
    report.update({key: value for key, value in summary.to_dict().items() if key not in _RESTATED})

"""Co-simulated runs: a scenario through the master, its results, and their EN 50318 evaluation.

The master knows FMI and SSP only; this module knows that a scenario holding
pantocat's Catenary FMU and one of its pantograph FMUs (Pantograph, the EN 50318
two-mass model, or PantographVehicle, the multibody pantograph on the rail vehicle;
the same catenary-side interface) is a pantograph–catenary run, finds
them by their FMU model identifiers (not by the names a scenario gives them)
and evaluates the recorded contact force and support uplift as
:mod:`pantocat.en50318` does for the standalone solver.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

import master

CATENARY_MODEL, PANTOGRAPH_MODELS = "Catenary", ("Pantograph", "PantographVehicle")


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
        return master.ssp.coerce(overrides[key], component.variables[name].type, what=key)
    if name in component.parameters:
        return component.parameters[name].value
    variable = component.variables[name]
    return master.ssp.parse_value(variable.start, variable.type, name=key)


def evaluation_input(scenario, results_csv: Path, overrides: dict) -> CosimResult | None:
    """The run's history in the standalone column names, on the nominal time grid; None if not ours."""
    catenary = component_of_model(scenario, CATENARY_MODEL)
    pantograph = component_of_model(scenario, PANTOGRAPH_MODELS)
    if catenary is None or pantograph is None:
        return None
    n_spans = int(parameter_value(scenario, catenary, "geometry.n_spans", overrides))
    span = float(parameter_value(scenario, catenary, "geometry.span_length_m", overrides))
    h = scenario.settings.step_size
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


def run_scenario(scenario_path: Path, out_dir: Path, overrides: dict | None = None,
                 stop_time: float | None = None, progress: bool = True, settings: dict | None = None) -> dict:
    """Run ``scenario_path`` with the master, writing results.csv, summary.json and plots to ``out_dir``.

    results.csv is written as the run goes; if the run fails or is interrupted,
    summary.json says ``"complete": false`` and the exception propagates (with
    ``.summary``). Returns the summary, with the EN 50318 statistics for a
    pantograph–catenary run. ``settings``: changes to the scenario's master settings
    (SSD annotation attribute names, e.g. ``{"absoluteTolerance": 1e-8}``).
    """
    from . import plots
    from .validation import verdicts

    overrides = dict(overrides or {})
    out_dir.mkdir(parents=True, exist_ok=True)
    results_csv, summary_json = out_dir / "results.csv", out_dir / "summary.json"
    with master.read_scenario(scenario_path) as scenario:
        bar = None
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=1.0, unit="", bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} s simulated [{elapsed}]",
                       desc=Path(scenario_path).name, leave=False)

        def advance(t, stop):
            bar.total = stop
            bar.update(t - bar.n)  # tqdm redraws at most every 0.1 s

        sink = master.CSVWriter(results_csv, flush_every=200, summary_path=summary_json)
        try:
            summary = master.simulate(scenario, stop_time, parameter_overrides=overrides, settings=settings,
                                      sink=sink, progress=advance if bar else None)
        finally:
            if bar is not None:
                bar.close()
        report = summary.to_dict()
        evaluated = evaluation_input(scenario, results_csv, overrides)
        if evaluated is not None:
            pantograph = component_of_model(scenario, PANTOGRAPH_MODELS)
            speed = float(parameter_value(scenario, pantograph, "run.speed_kmh", overrides))
            report["speed_kmh"] = speed
            try:
                report["en50318"] = verdicts(evaluated, speed)
            except ValueError as err:  # a run too short to reach the analysed section
                report["en50318"] = {"evaluated": False, "why": str(err)}
            else:
                plots.plot_contact_force(evaluated, out_dir / "contact_force.png", speed)
                plots.plot_support_uplift(evaluated, out_dir / "support_uplift.png")
        summary_json.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    return report

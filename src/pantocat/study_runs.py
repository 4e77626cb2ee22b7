"""What the co-simulation studies share: their runs of a scenario, the statistics they tabulate,
and finding a parameter by its name in whichever component of a scenario has it.

Each run of a study is a ``pantocat run`` of a scenario into a folder of its own
(:func:`pantocat.cosim.run_scenario`); a study's table row holds the run's EN 50318
statistics and further statistics (:mod:`pantocat.en50318`) and the run's status:

- ``complete``: the run completed and covered the analysed section (statistics given);
- ``not evaluated``: the run completed but did not cover the analysed section (a short
  ``--stop-time``): no statistics, ``reason`` says why;
- ``failed``: the run failed (``reason``: the error); the study goes on with the others.

>>> STATISTICS[:2], STATISTICS[-3:]
(('mean_N', 'std_N'), ('peak_to_peak_N', 'contact_loss_count', 'contact_loss_longest_s'))
"""
from __future__ import annotations

import shlex
import sys
from pathlib import Path

import master

from .cosim import parameter_value, run_scenario
from .en50318 import FURTHER_QUANTITIES, QUANTITIES

STATISTICS = QUANTITIES + FURTHER_QUANTITIES


def parameters_named(scenario, name: str) -> list[str]:
    """``Component.name`` of every component of ``scenario`` with a parameter ``name`` (document order)."""
    return [f"{component.name}.{name}" for component in scenario.components.values()
            if name in component.variables and component.variables[name].causality == "parameter"]


def check_parameter(scenario, qualified: str, option: str) -> str:
    """``qualified`` (``Component.parameter``) if the scenario has that parameter, else a ValueError naming ``option``."""
    split = scenario.split_name(qualified)
    if split is None:
        raise ValueError(f"{option} {qualified}: no component of {scenario.path} is named so "
                         f"(components: {', '.join(scenario.components)}); expected COMPONENT.PARAMETER")
    component, name = split
    variable = component.variables.get(name)
    if variable is None or variable.causality != "parameter":
        raise ValueError(f"{option} {qualified}: component '{component.name}' has no parameter '{name}'")
    return qualified


def speed_parameter(scenario, explicit: str | None, name: str = "run.speed_kmh") -> str:
    """The parameter that sets the running speed: ``explicit`` (checked), else the one ``name``."""
    if explicit is not None:
        return check_parameter(scenario, explicit, "--speed-parameter")
    found = parameters_named(scenario, name)
    if len(found) != 1:
        which = "no component has" if not found else f"{len(found)} components have ({', '.join(found)})"
        raise ValueError(f"{scenario.path}: {which} a parameter '{name}'; name the speed parameter with "
                         "--speed-parameter COMPONENT.PARAMETER")
    return found[0]


def same_distance_stop_time(scenario, parameter: str, speed_kmh: float) -> float | None:
    """The stop time at which a run at ``speed_kmh`` covers the distance the scenario's own run does.

    A scenario's stop time is chosen for its own speed (``parameter``'s bound value): the
    EN 50318 runs end at the last support. At a higher speed the same stop time would run
    the pantograph off the catenary, at a lower one short of its end. None: the scenario
    gives no stop time.
    """
    experiment = scenario.default_experiment
    if experiment.stop_time is None:
        return None
    component, name = scenario.split_name(parameter)
    own_kmh = float(parameter_value(scenario, component, name, {}))
    return experiment.start_time + (experiment.stop_time - experiment.start_time) * own_kmh / speed_kmh


def rerun_command(scenario: Path, folder: Path, overrides: dict, stop_time: float | None) -> str:
    """The ``pantocat run`` command line that repeats one run of a study."""
    words = ["pantocat", "run", str(scenario), "--out", str(folder)]
    for name, value in overrides.items():
        words += ["--set", f"{name}={_text(value)}"]
    if stop_time is not None:
        words += ["--stop-time", f"{stop_time:g}"]
    return shlex.join(words)


def _text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return f"{value:g}" if isinstance(value, float) else str(value)


def run_case(scenario: Path, folder: Path, overrides: dict, stop_time: float | None, progress: bool,
             label: str | None = None) -> dict:
    """One run of a study: ``pantocat run scenario`` into ``folder``; its row (see the module docstring).
    With ``progress``, a line on stderr says how it ended, named ``label`` (default: the folder's name).

    A KeyboardInterrupt propagates (the study stops); every other failure of the run is the row's.
    """
    row = _run_row(scenario, folder, overrides, stop_time, progress)
    if progress:
        print(f"  {label or folder.name}: {row['status']}" + (f" ({row['reason']})" if row["reason"] else ""),
              file=sys.stderr)
    return row


def _run_row(scenario: Path, folder: Path, overrides: dict, stop_time: float | None, progress: bool) -> dict:
    row = {"status": "failed", "reason": None, "folder": folder.name, "scenario": str(scenario),
           "overrides": dict(overrides), "command": rerun_command(scenario, folder, overrides, stop_time),
           "stop_time_s": stop_time, "wall_time_s": None, **{key: None for key in STATISTICS}}
    try:
        report = run_scenario(scenario, folder, overrides, stop_time=stop_time, progress=progress,
                              notify=lambda text: print(f"  {folder.name}: {text}", file=sys.stderr))
    except master.MasterError as err:
        row["reason"] = str(err)
        return row
    row["wall_time_s"] = report.get("wall_time_s")
    evaluation = report.get("en50318")
    if not evaluation or "statistics" not in evaluation:
        row.update(status="not evaluated",
                   reason=evaluation["why"] if evaluation else "not a pantograph–catenary scenario")
        return row
    row.update(evaluation["statistics"])
    row.update(evaluation["further_statistics"])
    row["status"] = "complete"
    return row

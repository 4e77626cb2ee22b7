"""The ``pantocat`` command line.

    pantocat run SCENARIO [--out DIR] [--overwrite] [--set COMPONENT.PARAMETER=VALUE ...]
                 [--setting NAME=VALUE ...] [--stop-time S] [--no-progress]
    pantocat validate en50318 [--speed KMH ...] [--json FILE] [--out DIR] [--overwrite] [--set NAME=VALUE ...]
                 [--via fmu]
    pantocat catenary presag [--json FILE] [--set NAME=VALUE ...]
    pantocat em table --out FILE.csv [--set NAME=VALUE ...]
    pantocat study sensitivity [--speed KMH ...] [--json FILE] [--markdown FILE] [--set NAME=VALUE ...]
    pantocat study speeds SCENARIO --speeds KMH ... [--out DIR] [--speed-parameter COMPONENT.NAME] [--stop-time S]
    pantocat study ablation SCENARIO [--speed KMH] [--seeds N] [--out DIR] [--stop-time S]
    pantocat pantograph draw --out FILE.png | characteristic --out FILE.png [--csv FILE]
                 | identify [--json FILE] [--out-dir DIR]   (each [--set NAME=VALUE ...])
    pantocat report DIR [--html FILE]
    pantocat aero table --out FILE.csv | calibrate | sensitivity [--set aero.NAME=VALUE|multibody.NAME=VALUE ...]
    pantocat sweep SCENARIO --grid COMPONENT.PARAMETER=V1,V2,... [--seeds N] [--out DIR] [--scheduler ADDRESS]
                 (see :mod:`pantocat.sweep`)

``--set`` names carry the model as a prefix: ``catenary.contact_wire.tension_N=18000``,
``pantograph.uplift.static_force_N=110``. Output folders (``--out``) follow
:mod:`pantocat.outputs`. Exit statuses (the README's table, one constant each below):
0 done (every EN 50318 verdict given passed), 1 done but not passed (a verdict FAIL,
validate: no verdict at all) or a simulation that failed after its first step,
2 unusable input (the message names it), 130 SIGINT, 143 SIGTERM, 141 broken pipe.

>>> main(["catenary", "presag", "--set", "catenary.nope=1"])
2
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from importlib import import_module
from pathlib import Path

import catenary_fmu
from catenary_fmu.parameters import check_consistency
from catenary_fmu.statics import ShapeFindingError
from master import MasterError, ScenarioError
from modelkit.parameters import parse_assignment

from . import __version__, aero, parameter_sets
from .cosim import run_scenario
from .en50318 import analysed_section
from .interrupts import exit_status, handling_signals, received
from .parameter_sets import parameters_with_overrides
from .outputs import OutputFolder
from . import sweep

# The commands' heavier modules (validation, studies, the pantograph's figures, the aerodynamic
# models) are imported by the commands that use them, so that `pantocat run` steps before
# scipy.signal, matplotlib and pandas are loaded (1-3 s: see pantocat.cosim).

DEFAULT_SPEEDS_KMH = (250.0, 300.0)

EXIT_DONE = 0
EXIT_NOT_PASSED = 1       # an EN 50318 verdict FAIL, no verdict (validate), or a run that failed mid-way
EXIT_UNUSABLE_INPUT = 2   # options, parameters, scenario, archives, output folder; an FMU refusing before step 1
EXIT_BROKEN_PIPE = 141    # (SIGINT 130 and SIGTERM 143: interrupts.exit_status)


class UsageError(Exception):
    """Input the command cannot use; the message, one line, names what is wrong."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(f"{message} (see '{self.prog} --help')")


def positive_speed(text: str) -> float:
    try:
        speed = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expects a speed in km/h, got {text!r}") from None
    if not (math.isfinite(speed) and speed > 0):
        raise argparse.ArgumentTypeError(f"speed must be a positive number of km/h (got {text})")
    return speed


def speed_notes(speed_kmh: float, catenary_params) -> list[str]:
    """Warnings for a speed near or beyond the wave speed of ``catenary_params``' contact wire."""
    return parameter_sets.speed_notes(speed_kmh, catenary_params["contact_wire.tension_N"],
                              catenary_params["contact_wire.linear_mass_kg_per_m"])


def say(text: str) -> None:
    print(text, file=sys.stderr)


def check_json_target(path: Path) -> None:
    """Refuse a --json path that cannot be written, before any long computation."""
    if path.is_dir():
        raise UsageError(f"--json {path}: is a directory, expected a file name")
    if not path.parent.is_dir():
        raise UsageError(f"--json {path}: the directory {path.parent} does not exist")
    if not os.access(path.parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise UsageError(f"--json {path}: not writable")


def write_json(path: Path, data) -> None:
    try:
        path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    except OSError as err:
        raise UsageError(f"--json {path}: cannot write ({err.strerror})") from None


def run_validate_en50318(args) -> int:
    from .validation import format_table, validate_en50318

    params = parameters_with_overrides(args.set)
    if any(text.partition("=")[0].strip() == "pantograph.run.speed_kmh" for text in args.set):
        raise UsageError("--set pantograph.run.speed_kmh: choose the speed with --speed")
    check_consistency(params["catenary"])
    if args.via == "fmu" and not args.scenario.is_file():
        raise UsageError(f"--scenario {args.scenario}: not found (run from the project folder, or give the "
                         f"EN 50318 scenario's path)")
    # Fails for a catenary too short to evaluate, before any run rather than after the first.
    analysed_section(params["catenary"]["geometry.n_spans"], params["catenary"]["geometry.span_length_m"])
    folder = None
    if args.out is not None:
        folder = OutputFolder(args.out, "validate en50318", overwrite=args.overwrite)
    if args.json is not None:
        check_json_target(args.json)
        if folder is not None and args.json.resolve().parent == folder.path.resolve():
            folder.file(args.json.name)  # the report is one of this validation's files
    speeds = list(dict.fromkeys(args.speed or DEFAULT_SPEEDS_KMH))
    for speed in speeds:
        for note in speed_notes(speed, params["catenary"]):
            say(note)
    try:
        report = validate_en50318(params["catenary"], params["pantograph"], speeds, out_dir=folder,
                                  progress=not args.no_progress, via=args.via, assignments=args.set,
                                  scenario=args.scenario)
    except (MasterError, KeyboardInterrupt) as err:
        partial = getattr(err, "report", None)
        if partial is None:  # refused before the first run (the output folder)
            raise
        if args.json is not None:
            write_json(args.json, partial)
            if folder is not None:
                folder.save()  # (lists the report if it lies in the folder)
        kept = [str(path) for path in (args.out, args.json) if path is not None]
        say(f"pantocat: {'' if isinstance(err, KeyboardInterrupt) else 'error: '}{partial['reason']}"
            + (f"; finished runs in {' and '.join(kept)}" if partial["runs"] and kept else ""))
        if isinstance(err, KeyboardInterrupt):
            return exit_status(err)
        return EXIT_UNUSABLE_INPUT if refused_before_stepping(err) and not partial["runs"] else EXIT_NOT_PASSED
    print(format_table(report))
    if args.json is not None:
        write_json(args.json, report)
        if folder is not None:
            folder.save()  # (lists the report if it lies in the folder)
    if args.out is not None:
        print(f"histories and figures in {args.out}")
    return EXIT_DONE if report["pass"] is True else EXIT_NOT_PASSED


def as_option(err: MasterError) -> str:
    """The master's message, with an override named as the option that gave it (``--set NAME=…``)
    rather than as the master's ``parameter_overrides`` argument."""
    if isinstance(err, ScenarioError) and err.element == "parameter_overrides" and err.name:
        return f"--set {err.name}: {err.reason}"
    return str(err)


def refused_before_stepping(err: MasterError) -> bool:
    """A scenario the master refused, or a run that failed before its first step: unusable input."""
    summary = getattr(err, "summary", None)
    return isinstance(err, ScenarioError) or summary is None or summary.steps == 0


def run_catenary_presag(args) -> int:
    params = parameters_with_overrides(args.set)["catenary"]
    if args.json is not None:
        check_json_target(args.json)
    presag = catenary_fmu.central_span_presag(params)
    span = params["geometry.n_spans"] // 2
    span_length = params["geometry.span_length_m"]
    print(f"dropper lengths of span {span + 1} of {params['geometry.n_spans']} "
          f"({span * span_length:g}–{(span + 1) * span_length:g} m)")
    print(f"  {'from support [m]':>16}  {'length [mm]':>11}")
    for position, length in zip(params["geometry.dropper_positions_m"], presag["dropper_lengths_mm"]):
        print(f"  {position:>16.1f}  {length:>11.1f}")
    print(f"max pre-sag error {presag['max_presag_error_mm']:.4f} mm after {presag['iterations']} iteration(s)")
    if args.json is not None:
        write_json(args.json, presag)
    return EXIT_DONE


def run_em_table(args) -> int:
    """The electromagnetic force table (per A², over working height and lateral position) as CSV: what
    ``make fmus`` puts into the Electromagnetics FMU (``--set``: names of em_fmu/parameters.toml)."""
    from em_fmu.parameters import default_parameters
    from em_fmu.table import build_table, write_table

    if not args.out.parent.is_dir():
        raise UsageError(f"--out {args.out}: the folder {args.out.parent} does not exist")
    params = default_parameters()
    for text in args.set:
        name, value = parse_assignment(text)
        params.override(name, value)
    table = build_table(params)
    try:
        write_table(table, args.out, params)
    except OSError as err:
        raise UsageError(f"--out {args.out}: cannot write ({err.strerror})") from None
    heights, lateral = table.working_heights_m, table.lateral_positions_m
    print(f"{args.out}: {heights.size} working heights ({heights[0]:g}-{heights[-1]:g} m) x {lateral.size} lateral "
          f"positions ({lateral[0]:g}-{lateral[-1]:g} m), parameter fingerprint {table.fingerprint}")
    return EXIT_DONE


def run_scenario_command(args) -> int:
    overrides = {}
    for text in args.set:
        name, value = parse_assignment(text)
        overrides[name] = value
    settings = {}
    for text in args.setting:
        name, sep, value = text.partition("=")
        if not sep or not name.strip():
            raise UsageError(f"--setting expects NAME=VALUE, got {text!r}")
        settings[name.strip()] = value.strip()
    if args.stop_time is not None and not (math.isfinite(args.stop_time) and args.stop_time > 0):
        raise UsageError(f"--stop-time must be a finite, positive number of seconds (got {args.stop_time})")
    out = args.out if args.out is not None else Path("out") / args.scenario.stem
    try:
        report = run_scenario(args.scenario, out, overrides, stop_time=args.stop_time,
                              progress=not args.no_progress, settings=settings, overwrite=args.overwrite,
                              notify=say, short_run_plots=True)
    except (MasterError, KeyboardInterrupt) as err:
        summary = getattr(err, "run_summary", None)
        if summary is None:  # refused before the run (the output folder)
            raise
        if isinstance(err, KeyboardInterrupt):
            rows = "results so far" if summary.get("steps") else "what was done"
            say(f"pantocat: {summary['reason']}; {rows} in {out} (summary.json: incomplete, {summary['status']})")
            return exit_status(err)
        if refused_before_stepping(err):
            say(f"pantocat: error: {as_option(err)} (recorded in {out / 'summary.json'})")
            return EXIT_UNUSABLE_INPUT
        print_evaluation(summary)  # a run that failed after covering the analysed section has one
        say(f"pantocat: error: {err}; results so far in {out} (summary.json: incomplete, {summary['status']})")
        return EXIT_NOT_PASSED
    iterations = report["iterations_per_step"]
    print(f"{report['steps']} steps to t = {report['end_time']:g} s in {report['wall_time_s']:.1f} s "
          f"(real-time factor {report['wall_time_s'] / max(report['end_time'] - report['start_time'], 1e-12):.2f}), "
          f"iterations per step {iterations['mean']:.2f} mean, {iterations['max']} max, "
          f"{report['rejected_steps']} rejected, {report['replayed_steps']} replayed")
    evaluation = print_evaluation(report)
    print(f"results in {out}")
    return EXIT_NOT_PASSED if evaluation and evaluation.get("pass") is False else EXIT_DONE


def print_evaluation(report: dict) -> dict | None:
    """Print a run's EN 50318 evaluation (or why there is none); return it."""
    evaluation = report.get("en50318")
    if evaluation and "statistics" in evaluation:
        from .validation import CASE, format_table
        print(format_table({"case": CASE, "runs": [{"speed_kmh": report["speed_kmh"], **evaluation}],
                            "pass": evaluation["pass"]}))
    elif evaluation:
        print(f"no EN 50318 evaluation: {evaluation['why']}")
    return evaluation


def run_study_sensitivity(args) -> int:
    from .studies import SENSITIVITY, format_markdown, run_variation

    parameters_with_overrides(args.set)  # refuse bad overrides before the first run
    for target in (args.json, args.markdown):
        if target is not None:
            check_json_target(target)
    speeds = list(dict.fromkeys(args.speed or DEFAULT_SPEEDS_KMH))
    rows = []
    try:
        for variation in SENSITIVITY:
            for speed in speeds:
                rows.append(run_variation(variation, speed, args.set))
                if not args.no_progress:
                    print(f"  {variation.label} at {speed:g} km/h done", file=sys.stderr)
    except KeyboardInterrupt as interrupt:
        say(f"pantocat: {interrupt or 'interrupted'} after {len(rows)} run(s)")
        if not rows:
            return exit_status(interrupt)
        status = exit_status(interrupt)
    else:
        status = EXIT_DONE
    table = format_markdown(rows)
    print(table)
    if args.json is not None:
        write_json(args.json, rows)
    if args.markdown is not None:
        try:
            args.markdown.write_text(table + "\n", encoding="utf-8")
        except OSError as err:
            raise UsageError(f"--markdown {args.markdown}: cannot write ({err.strerror})") from None
    return status


def _assignments(texts) -> dict:
    return dict(parse_assignment(text) for text in texts)


def _check_stop_time(stop_time) -> None:
    if stop_time is not None and not (math.isfinite(stop_time) and stop_time > 0):
        raise UsageError(f"--stop-time must be a finite, positive number of seconds (got {stop_time})")


def run_study_speeds(args) -> int:
    from .speed_study import format_markdown, run_speed_study

    _check_stop_time(args.stop_time)
    out = args.out if args.out is not None else Path("out") / f"{args.scenario.stem}_speeds"
    rows = run_speed_study(args.scenario, args.speeds, out, speed_parameter_name=args.speed_parameter,
                           overrides=_assignments(args.set), stop_time=args.stop_time, overwrite=args.overwrite,
                           progress=not args.no_progress)
    print(format_markdown(rows))
    print(f"results in {out}")
    return EXIT_DONE if all(row["status"] == "complete" for row in rows) else EXIT_NOT_PASSED


def run_study_ablation(args) -> int:
    from .ablation import format_markdown, run_ablation

    _check_stop_time(args.stop_time)
    out = args.out if args.out is not None else Path("out") / f"{args.scenario.stem}_ablation"
    rows, seeds = run_ablation(args.scenario, out, speed_kmh=args.speed, seeds=args.seeds,
                               speed_parameter_name=args.speed_parameter, overrides=_assignments(args.set),
                               stop_time=args.stop_time, overwrite=args.overwrite, progress=not args.no_progress)
    print(format_markdown(rows, seeds))
    print(f"results in {out}")
    return EXIT_DONE if all(row["status"] in ("complete", "not applicable") for row in rows) else EXIT_NOT_PASSED


def run_report(args) -> int:
    from .report import write_report

    path = write_report(args.folder, args.html)
    print(f"report in {path}")
    return EXIT_DONE


def seed_count(text: str) -> int:
    try:
        count = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expects a number of seeds, got {text!r}") from None
    if count < 1:
        raise argparse.ArgumentTypeError(f"expects at least 1 seed (got {count})")
    return count


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="pantocat", description="Pantograph–catenary interaction simulator.")
    parser.add_argument("--version", action="version", version=f"pantocat {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def add_set(sub):
        sub.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                         help="override a parameter, e.g. catenary.contact_wire.tension_N=18000 "
                              "or pantograph.uplift.static_force_N=110 (repeatable)")

    def add_overwrite(sub):
        sub.add_argument("--overwrite", action="store_true",
                         help="use an --out folder that holds an earlier run (its files are removed first)")

    def add_speed(sub):
        sub.add_argument("--speed", action="append", type=positive_speed, metavar="KMH",
                         help="running speed in km/h (repeatable; default 250 and 300)")

    validate = commands.add_parser("validate", help="validate the model against a standard case")
    cases = validate.add_subparsers(dest="case", required=True, metavar="CASE")
    en50318 = cases.add_parser("en50318", help="EN 50318:2002 reference case at 250 and 300 km/h")
    add_speed(en50318)
    en50318.add_argument("--json", type=Path, metavar="FILE", help="write the report as JSON")
    en50318.add_argument("--out", type=Path, metavar="DIR", help="write histories (CSV) and figures (PNG) here")
    add_overwrite(en50318)
    add_set(en50318)
    en50318.add_argument("--via", choices=("standalone", "fmu"), default="standalone",
                         help="the strongly coupled standalone solver (default), or the FMUs through the "
                              "co-simulation master (build them first: make fmus)")
    en50318.add_argument("--scenario", type=Path, default=Path("scenarios/en50318_250kmh.ssd"), metavar="SCENARIO",
                         help="the EN 50318 scenario that --via fmu runs (default, from the project folder: "
                              "scenarios/en50318_250kmh.ssd)")
    en50318.add_argument("--no-progress", action="store_true", help="no progress bar")
    en50318.set_defaults(handler=run_validate_en50318)

    run = commands.add_parser("run", help="run an SSP scenario (.ssd or .ssp) with the co-simulation master")
    run.add_argument("scenario", type=Path, metavar="SCENARIO")
    run.add_argument("--out", type=Path, metavar="DIR", help="results.csv, summary.json and plots (default out/<scenario>)")
    add_overwrite(run)
    run.add_argument("--set", action="append", default=[], metavar="COMPONENT.PARAMETER=VALUE",
                     help="override an FMU parameter, e.g. Catenary.contact_wire.tension_N=18000 (repeatable)")
    run.add_argument("--setting", action="append", default=[], metavar="NAME=VALUE",
                     help="change a master setting of the scenario (an attribute of its org.pantocat.master "
                          "annotation, see src/master/README.md), e.g. absoluteTolerance=1e-8 (repeatable)")
    run.add_argument("--stop-time", type=float, metavar="S", help="simulated time to stop at [s]")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.set_defaults(handler=run_scenario_command)

    catenary = commands.add_parser("catenary", help="catenary statics")
    catenary_commands = catenary.add_subparsers(dest="catenary_command", required=True, metavar="COMMAND")
    presag = catenary_commands.add_parser("presag", help="dropper lengths of the central span from shape finding")
    presag.add_argument("--json", type=Path, metavar="FILE", help="write the dropper lengths as JSON")
    add_set(presag)
    presag.set_defaults(handler=run_catenary_presag)

    em = commands.add_parser("em", help="the electromagnetic force on the pantograph")
    em_commands = em.add_subparsers(dest="em_command", required=True, metavar="COMMAND")
    em_table = em_commands.add_parser("table", help="the force table per ampere squared (CSV) that the "
                                                    "Electromagnetics FMU carries")
    em_table.add_argument("--out", type=Path, required=True, metavar="FILE.csv", help="where to write the table")
    em_table.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                          help="override a parameter of em_fmu/parameters.toml, e.g. head.strip_count=1 "
                               "(repeatable)")
    em_table.set_defaults(handler=run_em_table)

    study = commands.add_parser("study", help="parameter studies (sensitivity: the standalone model; speeds, "
                                              "ablation: co-simulated scenarios)")
    studies = study.add_subparsers(dest="study", required=True, metavar="STUDY")
    sensitivity = studies.add_parser("sensitivity", help="EN 50318 statistics with one open value or modelling "
                                                         "choice changed at a time (the README's table)")
    add_speed(sensitivity)
    sensitivity.add_argument("--json", type=Path, metavar="FILE", help="write every run's statistics as JSON")
    sensitivity.add_argument("--markdown", type=Path, metavar="FILE", help="write the tables as Markdown")
    add_set(sensitivity)
    sensitivity.add_argument("--no-progress", action="store_true", help="no progress messages")
    sensitivity.set_defaults(handler=run_study_sensitivity)

    # the multibody pantograph (src/pantograph_fmu/multibody): the commands live in pantocat.pantograph_figures
    pantograph = commands.add_parser("pantograph", help="the multibody pantograph: linkage, static characteristic, "
                                                        "frequency response")
    pantograph_commands = pantograph.add_subparsers(dest="pantograph_command", required=True, metavar="COMMAND")
    draw = pantograph_commands.add_parser("draw", help="the kinematic chain to scale at three working heights")
    draw.add_argument("--out", type=Path, required=True, metavar="FILE.png", help="the figure")
    characteristic = pantograph_commands.add_parser(
        "characteristic", help="static contact force against working height, raising and lowering")
    characteristic.add_argument("--out", type=Path, required=True, metavar="FILE.png", help="the figure")
    characteristic.add_argument("--csv", type=Path, metavar="FILE", help="write the sweep and the statics as CSV")
    identify = pantograph_commands.add_parser(
        "identify", help="head receptance and modes at the nominal height; equivalent lumped parameters")
    identify.add_argument("--json", type=Path, metavar="FILE", help="write the results as JSON")
    identify.add_argument("--out-dir", type=Path, metavar="DIR", help="write the figure here (created if missing)")
    for sub, run in ((draw, "run_draw"), (characteristic, "run_characteristic"), (identify, "run_identify")):
        sub.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                         help="override a parameter of src/pantograph_fmu/multibody_parameters.toml, "
                              "e.g. friction.enabled=false (repeatable)")
        sub.set_defaults(handler=lambda args, run=run: getattr(import_module("pantocat.pantograph_figures"), run)(args)
                         or EXIT_DONE)

    def add_scenario_study(sub, what: str):
        sub.add_argument("scenario", type=Path, metavar="SCENARIO", help="the SSP scenario (.ssd)")
        sub.add_argument("--out", type=Path, metavar="DIR", help=f"where to write {what} and every run's folder "
                                                                  f"(default out/<scenario>_{sub.prog.split()[-1]})")
        add_overwrite(sub)
        sub.add_argument("--speed-parameter", metavar="COMPONENT.NAME",
                         help="the parameter that sets the speed (default: run.speed_kmh of the component that has it)")
        sub.add_argument("--set", action="append", default=[], metavar="COMPONENT.PARAMETER=VALUE",
                         help="override an FMU parameter in every run (repeatable)")
        sub.add_argument("--stop-time", type=float, metavar="S", help="simulated time each run stops at [s]")
        sub.add_argument("--no-progress", action="store_true", help="no progress bars")

    speeds = studies.add_parser("speeds", help="a scenario at several speeds: one table of the contact-force "
                                               "statistics, a plot of each against the speed")
    add_scenario_study(speeds, "speeds.csv, speeds.md, speeds.png")
    speeds.add_argument("--speeds", nargs="+", type=positive_speed, required=True, metavar="KMH",
                        help="the running speeds in km/h, e.g. --speeds 120 160 200")
    speeds.set_defaults(handler=run_study_speeds)

    ablation = studies.add_parser("ablation", help="the full model, then each physical domain removed in turn "
                                                   "(derived SSP scenarios), over several track seeds")
    add_scenario_study(ablation, "the derived scenarios, ablation.csv, ablation.md, ablation.png")
    ablation.add_argument("--speed", type=positive_speed, default=160.0, metavar="KMH",
                          help="running speed in km/h (default 160)")
    ablation.add_argument("--seeds", type=seed_count, default=3, metavar="N",
                          help="track seeds 1..N per case (parameter track.seed; default 3)")
    ablation.set_defaults(handler=run_study_ablation)

    report = commands.add_parser("report", help="one self-contained HTML page for a run, a study or a sweep folder")
    report.add_argument("folder", type=Path, metavar="DIR", help="the folder pantocat run, study or sweep wrote")
    report.add_argument("--html", type=Path, metavar="FILE", help="where to write the page (default DIR/report.html)")
    report.set_defaults(handler=run_report)

    aero.add_command(commands, add_set)
    sweep.add_command(commands)
    return parser


def main(argv=None) -> int:
    with handling_signals():
        try:
            args = build_parser().parse_args(argv)
            return args.handler(args)
        except (UsageError, ValueError, ShapeFindingError, ScenarioError) as err:
            # ParameterError and OutputFolderError are ValueErrors; the model raises ValueError for
            # non-physical input.
            say(f"pantocat: error: {err}")
            return EXIT_UNUSABLE_INPUT
        except KeyboardInterrupt as interrupt:
            say(f"pantocat: {interrupt or 'interrupted'}")
            return exit_status(interrupt)
        except BrokenPipeError:  # the reader of our output went away (e.g. `| head`): stop quietly
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return EXIT_BROKEN_PIPE
        except Exception:
            interrupt = received()  # an interrupt that C code turned into another exception
            if interrupt is None:
                raise
            say(f"pantocat: {interrupt}")
            return exit_status(interrupt)

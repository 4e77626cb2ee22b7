"""``pantocat aero``: the aerodynamic force table and its calibration (``aero_fmu``).

    pantocat aero table --out FILE.csv [--set NAME=VALUE ...]   calibrate, then write the table
    pantocat aero calibrate [--set NAME=VALUE ...]              print the calibration and its residuals
    pantocat aero sensitivity [--set NAME=VALUE ...]            the README's table of the open values

``--set`` names carry the parameter file as a prefix: ``aero.head.drag_coefficient=1.0`` (the
aerodynamic parameters), ``multibody.drive.static_contact_force_N=108`` (the multibody
pantograph's: geometry, drive, working range).

>>> from pantocat.cli import main
>>> main(["aero", "calibrate", "--set", "aero.head.nope=1"])
2
"""
from __future__ import annotations

from pathlib import Path

from modelkit.parameters import ParameterError, parse_assignment

# The models are imported by the commands that use them: every pantocat command builds this
# command's parser, and the multibody pantograph and the calibration take ~0.7 s to import.


def parameter_sets(assignments) -> tuple:
    """The aerodynamic and multibody parameter sets with the ``--set file.name=value`` overrides."""
    from aero_fmu.parameters import default_parameters as aero_defaults
    from pantograph_fmu.multibody.pantograph import default_parameters as multibody_defaults

    sets = {"aero": aero_defaults(), "multibody": multibody_defaults()}
    for text in assignments:
        try:
            name, value = parse_assignment(text)
        except ParameterError:
            raise ParameterError(f"--set {text!r}: expected NAME=VALUE, e.g. aero.head.drag_coefficient=1.0") from None
        prefix, _, key = name.partition(".")
        if prefix not in sets or not key:
            raise ParameterError(f"--set {text}: '{name}' must start with aero. or multibody.")
        try:
            sets[prefix].override(key, value)
        except ParameterError as err:
            raise ParameterError(f"--set {text}: {err}") from None
    return sets["aero"], sets["multibody"]


def run_table(args) -> int:
    from aero_fmu.calibration import StaticContact, calibrate
    from aero_fmu.table import build_table, write_table

    p, multibody = parameter_sets(args.set)
    if not args.out.parent.is_dir():
        raise ParameterError(f"--out {args.out}: the directory {args.out.parent} does not exist")
    result = calibrate(p, multibody, StaticContact(multibody))
    print(result.report())
    table = build_table(p, multibody, result)
    try:
        write_table(table, args.out, p)
    except OSError as err:
        raise ParameterError(f"--out {args.out}: cannot write ({err.strerror})") from None
    print(f"{args.out}: {table.loads.shape[1]} air speeds x {table.loads.shape[2]} working heights x 2 directions")
    return 0


def run_calibrate(args) -> int:
    from aero_fmu.calibration import calibrate

    p, multibody = parameter_sets(args.set)
    print(calibrate(p, multibody).report())
    return 0


def run_sensitivity(args) -> int:
    from aero_fmu import sensitivity

    print(sensitivity.markdown(*sensitivity.run(*parameter_sets(args.set))))
    return 0


def add_command(commands, add_set) -> None:
    """The ``aero`` subcommand on the ``pantocat`` parser's ``commands``."""
    aero = commands.add_parser("aero", help="the aerodynamic force table and its calibration")
    actions = aero.add_subparsers(dest="aero_command", required=True, metavar="COMMAND")
    table = actions.add_parser("table", help="calibrate on the wind-tunnel uplift and write the force table (CSV)")
    table.add_argument("--out", type=Path, required=True, metavar="FILE", help="the table's CSV file")
    calibration = actions.add_parser("calibrate", help="the calibration's free factor and residuals per speed")
    study = actions.add_parser("sensitivity", help="how each open value moves the static force at 160 km/h (Markdown)")
    for sub, handler in ((table, run_table), (calibration, run_calibrate), (study, run_sensitivity)):
        add_set(sub)
        sub.set_defaults(handler=handler)

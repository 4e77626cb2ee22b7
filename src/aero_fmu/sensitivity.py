"""Which open value moves the static contact force at 160 km/h by how much (the README's table;
``pantocat aero sensitivity``).

Each case changes one value and computes the multibody pantograph's static contact force at its
nominal working height at 160 km/h, knee leading, twice: with the default calibration's factor
held (what the value does to the model as calibrated; the head's lift coefficient is the prior
times that factor) and recalibrated (what the calibration
makes of it: the factor it finds and its largest residual). The calibration pins the force at the
wind-tunnel speeds, so the recalibrated force moves by a fraction of a newton at most, while the
held one shows the value's weight.
"""
from __future__ import annotations

from dataclasses import dataclass

from .calibration import KMH, CalibrationError, StaticContact, calibrate
from .parts import part_loads

SPEED_KMH = 160.0
# (what changes, aerodynamic overrides, multibody overrides)
CASES = (
    ("head lift coefficient +10 %", {"head.lift_coefficient": 0.11}, {}),
    ("head frontal area 0.2 -> 0.24 m2", {"head.frontal_area_m2": 0.24}, {}),
    ("head drag coefficient 1.2 -> 1.6", {"head.drag_coefficient": 1.6}, {}),
    ("head moment coefficient 0 -> 0.05", {"head.moment_coefficient": 0.05}, {}),
    ("head centre of pressure 0.03 -> 0 m below the strip top", {"head.pressure_centre_below_strip_top_m": 0.0}, {}),
    ("tubes' normal-force coefficient 1.1 -> 1.2", {"tubes.normal_force_coefficient": 1.2}, {}),
    ("tubes' axial coefficient 0.02 -> 0.04", {"tubes.axial_force_coefficient": 0.04}, {}),
    ("lower arm diameter 0.09 -> 0.1 m", {"lower_arm.diameter_m": 0.1}, {}),
    ("upper arm diameter 0.08 -> 0.1 m", {"upper_arm.diameter_m": 0.1}, {}),
    ("guide rods not modelled", {"guide_rods.included": False}, {}),
    ("calibration knee trailing", {"calibration.knee_leading": False}, {}),
    ("calibration: one factor on all lift", {"calibration.free_factor": "all_lift"}, {}),
    ("static force 110 -> 108 N", {}, {"drive.static_contact_force_N": 108.0}),
    ("nominal working height 1.7 -> 1.4 m", {}, {"drive.nominal_working_height_m": 1.4}),
)


@dataclass(frozen=True)
class Case:
    label: str
    held_N: float               # the static force at 160 km/h with the default factor
    recalibrated_N: float       # with the factor found for this case (nan if the calibration fails)
    factor: float               # that factor (nan if it fails)
    largest_residual: float     # its largest |residual| (nan if it fails)


def static_force_N(p, contact: StaticContact, multibody, factors: dict, knee_leading: bool = True,
                   speed_kmh: float = SPEED_KMH) -> float:
    loads = part_loads(p, multibody, contact.height_m, speed_kmh * KMH, knee_leading, config=contact.config, **factors)
    return contact.force_N(loads)


def run(p, multibody) -> tuple[float, list[Case], dict]:
    """The default force at 160 km/h, each case, and the default's force in the other direction of travel
    and without the arms' loads (``{"knee trailing": F, "head only": F}``)."""
    contact = StaticContact(multibody)
    default = calibrate(p, multibody, contact)
    base = static_force_N(p, contact, multibody, default.factors())
    cases = []
    for label, aero, mechanical in CASES:
        changed_p, changed_multibody = p.with_overrides(aero), multibody.with_overrides(mechanical)
        changed_contact = contact if not mechanical else StaticContact(changed_multibody)
        held = static_force_N(changed_p, changed_contact, changed_multibody, default.factors())
        try:
            result = calibrate(changed_p, changed_multibody, changed_contact)
            recalibrated = static_force_N(changed_p, changed_contact, changed_multibody, result.factors())
            cases.append(Case(label, held, recalibrated, result.factor, max(abs(r) for r in result.residuals)))
        except CalibrationError:
            cases.append(Case(label, held, float("nan"), float("nan"), float("nan")))
    arms_off = part_loads(p, multibody, contact.height_m, SPEED_KMH * KMH, True, config=contact.config,
                          **default.factors())
    arms_off = {name: (value if name.startswith("head") else 0.0) for name, value in arms_off.items()}
    others = {"knee trailing": static_force_N(p, contact, multibody, default.factors(), knee_leading=False),
              "head only": contact.force_N(arms_off)}
    return base, cases, others


def markdown(base: float, cases: list[Case], others: dict) -> str:
    """The README's table."""
    lines = [f"Static contact force at {SPEED_KMH:g} km/h, knee leading, at the nominal working height: "
             f"{base:.2f} N with the default parameters (knee trailing with the same table: "
             f"{others['knee trailing']:.2f} N; the head's loads alone: {others['head only']:.2f} N).", "",
             "| open value changed | force, factor held [N] | change [N] | recalibrated factor | force, recalibrated [N] | largest residual |",
             "|---|---|---|---|---|---|"]
    for case in cases:
        lines.append(f"| {case.label} | {case.held_N:.2f} | {case.held_N - base:+.2f} | {case.factor:.4f} | "
                     f"{case.recalibrated_N:.2f} | {100 * case.largest_residual:.2f} % |")
    return "\n".join(lines)

"""Studies: runs of the standalone model with some parameters changed, side by side.

The sensitivity study behind the README's table changes one open ("choose")
value or modelling choice at a time from the chosen parameter set and reports
how each EN 50318 statistic moves.

>>> Variation("stiffer arm", {"catenary.steady_arm.length_m": 0.5}).assignments()
['catenary.steady_arm.length_m=0.5']
"""
from __future__ import annotations

from dataclasses import dataclass, field

from .en50318 import QUANTITIES, check, statistics
from .parameter_sets import parameters_with_overrides
from .standalone import simulate


@dataclass(frozen=True)
class Variation:
    label: str
    overrides: dict = field(default_factory=dict)   # model-prefixed name -> value

    def assignments(self) -> list[str]:
        return [f"{name}={value}" for name, value in self.overrides.items()]


SENSITIVITY = (
    Variation("chosen parameters"),
    Variation("integrator Newmark (no dissipation)", {"catenary.solver.integrator": "newmark"}),
    Variation("integrator HHT-α, α = 0.05", {"catenary.solver.integrator": "hht"}),
    Variation("lumped (HRZ) mass matrix", {"catenary.solver.mass_matrix": "lumped"}),
    Variation("50 elements per span", {"catenary.geometry.elements_per_span": 50}),
    Variation("150 elements per span", {"catenary.geometry.elements_per_span": 150}),
    Variation("messenger support 50 kN/m (cantilever)", {"catenary.messenger_support.vertical_stiffness_N_per_m": 5.0e4}),
    Variation("steady arm 2 kg", {"catenary.steady_arm.mass_kg": 2.0}),
    Variation("steady arm horizontal (no lateral coupling)", {"catenary.steady_arm.inclination_rad": 0.0}),
    Variation("no clamp or dropper masses", {"catenary.droppers.mass_kg": 0.0, "catenary.droppers.contact_clamp_mass_kg": 0.0,
                                            "catenary.droppers.messenger_clamp_mass_kg": 0.0}),
    Variation("contact-wire EI 150 N·m²", {"catenary.contact_wire.bending_stiffness_Nm2": 150.0}),
    Variation("messenger EI 130 N·m²", {"catenary.messenger_wire.bending_stiffness_Nm2": 130.0}),
    Variation("terminations 60 m", {"catenary.geometry.termination_length_m": 60.0}),
    Variation("linear droppers (carry compression)", {"catenary.droppers.linear": True}),
)


def run_variation(variation: Variation, speed_kmh: float, base_assignments=(), progress: bool = False) -> dict:
    params = parameters_with_overrides([*base_assignments, *variation.assignments(),
                                        f"pantograph.run.speed_kmh={speed_kmh}"])
    result = simulate(params["catenary"], params["pantograph"], progress=progress)
    stats = statistics(result)
    checks = check(stats, speed_kmh) or {}
    return {"variation": variation.label, "overrides": dict(variation.overrides), "speed_kmh": speed_kmh,
            "statistics": stats, "in_range": checks, "wall_time_s": result.wall_time_s}


def format_markdown(rows: list[dict]) -> str:
    """One table per speed: each statistic's value, with its change from the first row and ✗ when out of range."""
    header = ["variation", "Fm N", "σ N", "Fm+3σ N", "Fm−3σ N", "max N", "min N", "uplift mm", "loss %"]
    out = []
    for speed in sorted({r["speed_kmh"] for r in rows}):
        block = [r for r in rows if r["speed_kmh"] == speed]
        base = block[0]["statistics"]
        out += [f"**{speed:g} km/h**", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for r in block:
            cells = [r["variation"]]
            for q in QUANTITIES:
                v = r["statistics"][q]
                text = f"{v:.1f}" if r is block[0] else f"{v:.1f} ({v - base[q]:+.1f})"
                cells.append(text + ("" if r["in_range"].get(q, True) else " ✗"))
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)

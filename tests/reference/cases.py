"""The runs whose EN 50318 statistics are committed in ``en50318.json`` (change detectors).

Each case is the argument list of ``pantocat validate en50318`` that produces it, so the
tests, ``make accept-reference`` and a reader at the shell run exactly the same thing.
"""
from __future__ import annotations

import json
from pathlib import Path

REFERENCE_FILE = Path(__file__).with_name("en50318.json")
# A short co-simulated history: the first 0.3 s of the 300 km/h scenario through the FMUs and the
# master, the contact force and the head height at every step (to the same tolerances).
HISTORY_FILE = Path(__file__).with_name("cosim_300kmh_history.csv")
HISTORY_SCENARIO = "en50318_300kmh.ssd"
HISTORY_STOP_S = 0.3
HISTORY_COLUMNS = ["time", "Catenary.contact_force_N", "Pantograph.head_height_m"]

# Relative, with an absolute floor for quantities that are 0 (contact loss): far above the
# round-off a rebuild could bring, far below any change of the physics (README, "Testing").
RELATIVE_TOLERANCE = 1e-9
ABSOLUTE_TOLERANCE = 1e-9

CASES: dict[str, list[str]] = {
    # the EN 50318:2002 reference case, 10 spans, both speeds, through each path
    "standalone": [],
    "fmu": ["--via", "fmu"],
    # four spans, both speeds: a second or two each, for make mutants and quick checks
    "standalone_4_spans": ["--set", "catenary.geometry.n_spans=4"],
}


def validate_argv(case: str, out_dir: Path) -> list[str]:
    return ["validate", "en50318", "--no-progress", "--out", str(out_dir), "--json", str(out_dir / "report.json"),
            *CASES[case]]


def statistics_by_speed(report: dict) -> dict[str, dict[str, float]]:
    """{"250": {quantity: value}, "300": {...}} of a validation report."""
    return {f"{run['speed_kmh']:g}": run["statistics"] for run in report["runs"]}


def load_reference() -> dict:
    return json.loads(REFERENCE_FILE.read_text(encoding="utf-8"))


def differences(reference: dict[str, dict[str, float]], current: dict[str, dict[str, float]]):
    """(speed, quantity, reference, current) for every statistic beyond the tolerance."""
    out = []
    for speed in sorted(set(reference) | set(current)):
        ref, now = reference.get(speed, {}), current.get(speed, {})
        for key in sorted(set(ref) | set(now)):
            a, b = ref.get(key), now.get(key)
            if a is None or b is None or abs(a - b) > ABSOLUTE_TOLERANCE + RELATIVE_TOLERANCE * abs(a):
                out.append((speed, key, a, b))
    return out


def cosim_history(scenarios: Path, out_dir: Path):
    """The history the file pins, run now: ``scenarios/en50318_300kmh.ssd`` for HISTORY_STOP_S."""
    import pandas as pd

    from pantocat.cosim import run_scenario

    run_scenario(scenarios / HISTORY_SCENARIO, out_dir, stop_time=HISTORY_STOP_S, progress=False)
    return pd.read_csv(out_dir / "results.csv")[HISTORY_COLUMNS]


def history_differences(reference, current) -> list[tuple[str, int, float, float]]:
    """(column, row, reference, current) for every value beyond the tolerance, and a length mismatch."""
    if len(reference) != len(current):
        return [("rows", -1, float(len(reference)), float(len(current)))]
    out = []
    for column in HISTORY_COLUMNS:
        for row, (a, b) in enumerate(zip(reference[column], current[column])):
            if abs(a - b) > ABSOLUTE_TOLERANCE + RELATIVE_TOLERANCE * abs(a):
                out.append((column, row, float(a), float(b)))
    return out

"""Review and accept a deliberate change of the committed EN 50318 reference results.

    make accept-reference          # (builds the FMUs first) runs every case, prints what moved, rewrites the file

Prints, per case, every statistic that moved beyond the tolerance (old, new, relative change),
then writes tests/reference/en50318.json; `git diff tests/reference` shows it for the commit,
whose message should say why the numbers changed.
"""
from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pantocat.cli import main  # noqa: E402
from reference.cases import (ABSOLUTE_TOLERANCE, CASES, HISTORY_FILE, REFERENCE_FILE,  # noqa: E402
                             RELATIVE_TOLERANCE, cosim_history, differences, history_differences,
                             statistics_by_speed, validate_argv)

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def run_case(case: str) -> dict:
    with tempfile.TemporaryDirectory() as scratch:
        out = Path(scratch) / case
        code = main(validate_argv(case, out))
        if code not in (0, 1):
            raise SystemExit(f"case {case}: pantocat validate exited {code}")
        return statistics_by_speed(json.loads((out / "report.json").read_text()))


def main_accept() -> int:
    old = json.loads(REFERENCE_FILE.read_text()) if REFERENCE_FILE.exists() else {"cases": {}}
    new_cases = {case: run_case(case) for case in CASES}
    moved = 0
    for case, current in new_cases.items():
        for speed, key, a, b in differences(old["cases"].get(case, {}), current):
            moved += 1
            change = "new" if a is None or b is None else f"{(b - a) / abs(a) if a else b - a:+.3e}"
            print(f"{case:>20} {speed:>4} km/h {key:<24} {a!s:>22} -> {b!s:<22} {change}")
    reference = {
        "what": "EN 50318:2002 statistics of `pantocat validate en50318` per case (tests/reference/cases.py); "
                "change detectors, accepted with `make accept-reference`",
        "relative_tolerance": RELATIVE_TOLERANCE, "absolute_tolerance": ABSOLUTE_TOLERANCE,
        "cases": new_cases,
    }
    REFERENCE_FILE.write_text(json.dumps(reference, indent=2) + "\n", encoding="utf-8")
    print(f"{moved} statistic(s) moved beyond the tolerance; wrote {REFERENCE_FILE} (review: git diff tests/reference)")
    with tempfile.TemporaryDirectory() as scratch:
        history = cosim_history(SCENARIOS, Path(scratch) / "history")
    if HISTORY_FILE.exists():
        import pandas as pd

        changed = history_differences(pd.read_csv(HISTORY_FILE), history)
        worst = max((abs(b - a) for _, _, a, b in changed), default=0.0)
        print(f"{len(changed)} value(s) of the co-simulated history moved beyond the tolerance (largest {worst:.3e})")
    history.to_csv(HISTORY_FILE, index=False, float_format="%.17g")
    print(f"wrote {HISTORY_FILE}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main_accept())

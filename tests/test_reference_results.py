"""Change detectors: the EN 50318 statistics of the cases in tests/reference/cases.py against the
committed results in tests/reference/en50318.json, to the tolerance stated there (1e-9 relative).

These tests do not say the physics is right (the range and agreement tests do); they say it has
not moved. A deliberate change of the model moves them: review and accept it with
`make accept-reference`, and say in the commit why the numbers changed.
"""
from __future__ import annotations

import pytest

from reference.cases import (CASES, HISTORY_FILE, cosim_history, differences, history_differences, load_reference,
                             statistics_by_speed)

pytestmark = pytest.mark.reference


def check_case(case: str, validation) -> None:
    moved = differences(load_reference()["cases"][case], statistics_by_speed(validation.report))
    assert not moved, (f"{case}: the EN 50318 statistics moved from tests/reference/en50318.json "
                       f"(speed, quantity, reference, now): {moved}; if deliberate, run make accept-reference")


def test_the_reference_file_holds_every_case_at_both_speeds():
    reference = load_reference()
    assert set(reference["cases"]) == set(CASES)
    for case in reference["cases"].values():
        assert sorted(case) == ["250", "300"]
    assert reference["relative_tolerance"] <= 1e-9


@pytest.mark.full_run
def test_standalone_statistics_are_the_reference(standalone_validation):
    check_case("standalone", standalone_validation)


@pytest.mark.full_run
def test_fmu_statistics_are_the_reference(fmu_validation):
    check_case("fmu", fmu_validation)


def test_four_span_statistics_are_the_reference(small_validation):
    check_case("standalone_4_spans", small_validation)


def test_a_moved_statistic_is_reported():
    reference = {"250": {"std_N": 28.0, "mean_N": 116.0}}
    assert differences(reference, {"250": {"std_N": 28.0 * (1 + 2e-9), "mean_N": 116.0}}) == [
        ("250", "std_N", 28.0, 28.0 * (1 + 2e-9))]
    assert differences(reference, {"250": {"std_N": 28.0 * (1 + 5e-10), "mean_N": 116.0}}) == []
    assert differences(reference, {"250": {"std_N": 28.0}}) == [("250", "mean_N", 116.0, None)]


def test_the_cosimulated_history_is_the_reference(project_tree, tmp_path):
    """0.3 s of the 300 km/h scenario through the FMUs and the master, every step's contact force and
    head height, against tests/reference/cosim_300kmh_history.csv (the same tolerances)."""
    import pandas as pd

    reference = pd.read_csv(HISTORY_FILE)
    moved = history_differences(reference, cosim_history(project_tree / "scenarios", tmp_path / "history"))
    assert not moved, (f"the co-simulated history moved from {HISTORY_FILE.name} (column, row, reference, now): "
                       f"{moved[:5]} ({len(moved)} in all); if deliberate, run make accept-reference")
    assert len(reference) == 301 and reference["Catenary.contact_force_N"].between(20.0, 250.0).all()

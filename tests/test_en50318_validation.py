"""The full EN 50318:2002 validation, end to end through the command line: 10 spans, 1 ms, both
speeds, by the standalone solver and through the FMUs and the master (a few seconds per run)."""
from __future__ import annotations

import pandas as pd
import pytest

from pantocat.en50318 import RANGES
from pantocat.validation import output_files, validate_en50318

SPEEDS = (250.0, 300.0)
# README, "EN 50318:2002 validation": the co-simulation's statistics agree with the standalone
# solver's to 4e-5 (relative) at the scenarios' settings; contact loss (0 %) to 1e-12 absolute.
AGREEMENT = 4e-5

pytestmark = pytest.mark.full_run


def runs_by_speed(validation):
    return {run["speed_kmh"]: run for run in validation.report["runs"]}


@pytest.mark.parametrize("path", ["standalone", "fmu"])
def test_every_statistic_lies_in_the_standards_range(path, request):
    validation = request.getfixturevalue(f"{path}_validation")
    assert validation.exit_code == 0 and validation.report["pass"] is True
    runs = runs_by_speed(validation)
    assert sorted(runs) == list(SPEEDS)
    for speed, run in runs.items():
        assert run["via"] == path
        for key, (lo, hi) in RANGES[int(speed)].items():
            assert lo <= run["statistics"][key] <= hi, f"{speed:g} km/h {key} = {run['statistics'][key]:.2f}"
        assert run["pass"] and all(run["checks"].values())


def test_standalone_run_writes_its_history_and_figures(standalone_validation):
    for speed in SPEEDS:
        files = output_files(standalone_validation.out_dir, speed)
        history = pd.read_csv(files["history"])
        assert history.columns[0] == "time"
        # the run goes from the first to the last support, 600 m, one row per millisecond
        assert history["position_m"].iloc[-1] == pytest.approx(600.0, abs=speed / 3.6 * 1e-3)
        assert len(history) == int(600.0 / (speed / 3.6) / 1e-3 + 1e-9) + 1
        for figure in ("contact_force", "support_uplift"):
            assert files[figure].read_bytes().startswith(b"\x89PNG")


@pytest.mark.parametrize("speed", SPEEDS)
def test_co_simulation_agrees_with_the_standalone_solver_as_the_readme_claims(standalone_validation,
                                                                              fmu_validation, speed):
    standalone, fmu = runs_by_speed(standalone_validation)[speed], runs_by_speed(fmu_validation)[speed]
    for key, reference in standalone["statistics"].items():
        value = fmu["statistics"][key]
        assert abs(value - reference) <= AGREEMENT * abs(reference) + 1e-12, f"{key}: {value} against {reference}"
    assert fmu["simulated_time_s"] == pytest.approx(standalone["simulated_time_s"], abs=1e-9)
    # the scenarios' coupling: about one iteration per step, nothing rejected (README)
    assert fmu["rejected_steps"] == 0 and fmu["iterations_per_step"]["mean"] < 1.01
    assert fmu["steps"] == round(fmu["simulated_time_s"] / 1e-3)
    assert (fmu_validation.out_dir / f"en50318_{speed:g}kmh_fmu" / "results.csv").stat().st_size > 0


@pytest.mark.slow
def test_linear_droppers_fail_the_validation(catenary_params, pantograph_params):
    """The dropper non-linearity is what the case tests: without it, σ and contact loss leave their ranges."""
    report = validate_en50318(catenary_params.with_overrides({"droppers.linear": True}), pantograph_params, [250.0])
    run = report["runs"][0]
    assert not run["pass"]
    assert run["statistics"]["std_N"] > RANGES[250]["std_N"][1]
    assert run["statistics"]["contact_loss_percent"] > 0.0

"""The README's sensitivity study, row by row where it decides a choice: full 10-span runs of the
options that are not the default (slow: `make test-all`). Values to the table's 0.1 N."""
from __future__ import annotations

import pytest

from pantocat.en50318 import RANGES
from pantocat.validation import validate_en50318

pytestmark = pytest.mark.slow


def statistics(catenary_params, pantograph_params, speed, **overrides):
    report = validate_en50318(catenary_params.with_overrides(overrides), pantograph_params, [speed])
    return report["runs"][0]["statistics"]


def test_lumped_mass_lowers_sigma_at_300_kmh_out_of_its_range(catenary_params, pantograph_params):
    """README: "With HRZ-lumped mass σ at 300 km/h is 3.7 N lower and four statistics leave their ranges"."""
    stats = statistics(catenary_params, pantograph_params, 300.0, **{"solver.mass_matrix": "lumped"})
    assert stats["std_N"] == pytest.approx(29.3, abs=0.05)
    assert stats["std_N"] < RANGES[300]["std_N"][0]


@pytest.mark.parametrize("integrator, minimum", [("newmark", 30.7), ("hht", 33.0)])
def test_less_dissipative_integrators_lower_the_300_kmh_minimum(catenary_params, pantograph_params,
                                                               integrator, minimum):
    """README: Newmark's 300 km/h minimum (30.7 N) sits at the edge of its range; HHT-α 33.0 N."""
    stats = statistics(catenary_params, pantograph_params, 300.0, **{"solver.integrator": integrator})
    assert stats["min_N"] == pytest.approx(minimum, abs=0.05)
    assert stats["min_N"] >= RANGES[300]["min_N"][0]

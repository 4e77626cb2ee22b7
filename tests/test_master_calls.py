"""The FMI calls of a co-simulation step: the EN 50318 scenario on stub FMUs (``tests/toy_models/stub_fmu``,
the Catenary's and the Pantograph's variables over next to no arithmetic; ``benchmarks/fmi_overhead.py``
builds them and counts the calls for ``make bench``).

Iterated Gauss–Seidel over Catenary then Pantograph, converging at once: per step each FMU gets its inputs
(fmi2SetReal), steps (fmi2DoStep) and gives its outputs (fmi2GetReal) once, and the recorded row costs no
call of its own; the FMU states are saved every checkpointInterval steps, the previous ones freed.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import fmi_overhead  # noqa: E402

STOP_TIME_S = 0.2
CHECKPOINT_INTERVAL = 10  # the scenario's checkpointInterval


@pytest.fixture(scope="module")
def stub_scenario(tmp_path_factory):
    return fmi_overhead.stub_scenario(tmp_path_factory.mktemp("stubs"))


@pytest.fixture(scope="module")
def counted(stub_scenario):
    return fmi_overhead.counted_run(stub_scenario, STOP_TIME_S)


def test_a_step_makes_six_fmi_calls_and_a_checkpoint_every_tenth(stub_scenario, counted):
    """The calls of the steps between 0.1 s and 0.2 s (those of a run to 0.2 s less those of a run to
    0.1 s): all converge at once (the first ones need a second iteration, before the extrapolation has
    its four points), so 100 steps make 200 calls of each function and save the states 10 times."""
    shorter = fmi_overhead.counted_run(stub_scenario, STOP_TIME_S / 2)
    steps = counted["summary"].steps - shorter["summary"].steps
    assert steps == 100 and counted["summary"].iterations - shorter["summary"].iterations == steps
    calls = {function: n - shorter["calls"].get(function, 0) for function, n in counted["calls"].items()}
    checkpoints = steps // CHECKPOINT_INTERVAL
    assert {function: n for function, n in calls.items() if n} == {
        "fmi2SetReal": 2 * steps, "fmi2DoStep": 2 * steps, "fmi2GetReal": 2 * steps,
        "fmi2GetFMUstate": 2 * checkpoints, "fmi2FreeFMUstate": 2 * checkpoints}


def test_the_stubs_exchange_their_values_through_the_master(counted):
    """The catenary stub answers the head height it was given with k·height: the recorded force is the
    pantograph stub's head height at the end of each step times k, within the iteration's tolerance
    (the catenary steps first, from the extrapolated head height)."""
    rows = counted["summary"].results
    k, mean, amplitude, omega = 50000.0, 0.045, 0.02, 2.0 * math.pi * 1.16
    times, forces = rows.column("time"), rows.column("Catenary.contact_force_N")
    heights = rows.column("Pantograph.head_height_m")
    for t, force, height in list(zip(times, forces, heights))[1:]:
        assert height == pytest.approx(mean + amplitude * math.sin(omega * t), abs=1e-12)
        assert abs(force - k * height) <= k * (1e-6 + 1e-8 * height)
    assert rows.column("Pantograph.pantograph_position_m")[-1] == pytest.approx(250.0 / 3.6 * STOP_TIME_S)

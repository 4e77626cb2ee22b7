"""Our scenario and FMUs in a third-party importer: OSP's libcosim (libcosimpy) reads the .ssd and runs it.

libcosim steps fixed-step Jacobi without iteration and does not solve the
algebraic loop at initialization. The scenario runs in it as it is
(``from_ssp_file`` with no other argument: the step is the SSD's OSP annotation):
the pantograph FMU's default starts it at rest under ``initial.contact_force_N``
and the catenary in static contact with the head so placed, whatever the
importer's initialization (our master's scenarios opt into the iterated start in
their own annotation, which libcosim does not read).

Two comparisons over the same second of the 300 km/h scenario:

- our master with ``algorithm="jacobi"`` does what libcosim does: the same
  contact force to 1e-6 N (the last digits differ because libcosim counts time
  in integer nanoseconds);
- our iterated master (the scenario's settings) against libcosim's Jacobi:
  Jacobi without iteration lags the coupling by one step (the catenary sees
  the head of the step before), which pumps energy into the contact, so the
  tolerances are those of an explicit coupling at 1 ms: mean within 1 %,
  standard deviation within 12 % (libcosim's is larger), and the EN 50318
  20 Hz low-passed forces within 15 % of their standard deviation (RMS).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

libcosim = pytest.importorskip("libcosimpy.CosimExecution")
from libcosimpy.CosimEnums import CosimVariableType  # noqa: E402
from libcosimpy.CosimExecution import CosimExecution  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402

from pantocat.cosim import run_scenario  # noqa: E402
from pantocat.en50318 import lowpass  # noqa: E402

NS = 1_000_000_000
STEP_S = 1e-3
DURATION_S = 1.0
TRANSIENT_S = 0.2  # the first steps differ most (the start is static, the run is not)
OVERRIDES = {"Pantograph.initial.use_contact_force_input": False}


def variables(execution, slave):
    return {(v.name.decode() if isinstance(v.name, bytes) else v.name): v.reference
            for v in execution.slave_variables(slave)}


def libcosim_forces(scenario: Path, duration_s: float):
    """libcosim's run of ``scenario`` (an .ssd or a packed .ssp) as it is: the catenary's contact force
    at t = 0, 1 ms, ..., and the pantograph's last speed and position."""
    execution = CosimExecution.from_ssp_file(str(scenario))
    catenary = execution.slave_index_from_instance_name("Catenary")
    pantograph = execution.slave_index_from_instance_name("Pantograph")
    force_ref = variables(execution, catenary)["contact_force_N"]
    pan = variables(execution, pantograph)
    series = CosimObserver.create_time_series()
    last = CosimObserver.create_last_value()
    execution.add_observer(series)
    execution.add_observer(last)
    series.start_time_series(catenary, value_reference=force_ref, variable_type=CosimVariableType.REAL)
    assert execution.simulate_until(target_time=int(duration_s * NS))
    samples = int(round(duration_s / STEP_S)) + 1
    *_, forces = series.time_series_real_samples(catenary, force_ref, from_step=0, sample_count=samples)
    speed, position = last.last_real_values(pantograph, [pan["speed_m_per_s"], pan["pantograph_position_m"]])
    return np.asarray(forces), speed, position


@pytest.fixture(scope="module")
def libcosim_run(project_tree):
    scenario = project_tree / "scenarios" / "en50318_300kmh.ssd"
    forces, speed, position = libcosim_forces(scenario, DURATION_S)
    return {"scenario": scenario, "force": forces, "speed": speed, "position": position}


def test_libcosim_runs_the_packed_scenario_as_the_loose_one(libcosim_run, built_fmus):
    forces, speed, _ = libcosim_forces(built_fmus["Catenary"].parent / "en50318_300kmh.ssp", 0.2)
    assert speed == pytest.approx(300 / 3.6) and forces.size >= 200
    assert np.array_equal(forces, libcosim_run["force"][:forces.size])


def ours(scenario: Path, out: Path, **settings) -> np.ndarray:
    run_scenario(scenario, out, OVERRIDES, stop_time=DURATION_S, progress=False, settings=settings or None)
    return pd.read_csv(out / "results.csv")["Catenary.contact_force_N"].to_numpy()


def test_libcosim_reads_the_scenario_and_runs_our_fmus(libcosim_run):
    assert libcosim_run["speed"] == pytest.approx(300 / 3.6)                    # the SSD's binding reached the FMU
    assert libcosim_run["position"] == pytest.approx(300 / 3.6 * DURATION_S, rel=1e-9)  # and it moved for 1 s
    forces = libcosim_run["force"]
    assert forces.size >= 1000 and np.all(np.isfinite(forces))  # t = 0, 1 ms, ... (the observer may stop short of 1 s)
    assert forces[0] == pytest.approx(116.6, abs=0.1)  # a static start, not the 2.4 m drop of the unset input
    assert 80.0 < forces.mean() < 150.0


def test_our_jacobi_master_reproduces_libcosim(libcosim_run, tmp_path):
    jacobi = ours(libcosim_run["scenario"], tmp_path, algorithm="jacobi")
    theirs = libcosim_run["force"]
    assert jacobi.size == 1001 and theirs.size >= 1000
    assert np.abs(jacobi[:theirs.size] - theirs).max() < 1e-6


def test_libcosim_jacobi_agrees_with_our_iterated_coupling_within_explicit_coupling_error(libcosim_run, tmp_path):
    theirs = libcosim_run["force"]
    iterated = ours(libcosim_run["scenario"], tmp_path)[:theirs.size]
    window = slice(int(TRANSIENT_S / STEP_S), theirs.size)
    a, b = theirs[window], iterated[window]
    assert a.mean() == pytest.approx(b.mean(), rel=0.01)
    assert b.std() < a.std() < 1.12 * b.std()
    filtered_a, filtered_b = lowpass(theirs, STEP_S)[window], lowpass(iterated, STEP_S)[window]
    assert np.sqrt(np.mean((filtered_a - filtered_b) ** 2)) < 0.15 * filtered_b.std()
    # and they are not the same run: the lag of the explicit coupling is visible
    assert np.abs(a - b).max() > 1.0


MULTIDOMAIN_S = 2.0


def test_libcosim_runs_the_multidomain_scenario_with_a_sound_contact_force(project_tree, tmp_path):
    """The four-FMU scenario (catenary, pantograph-vehicle, aerodynamics, electromagnetics) in libcosim as
    it is, 2 s at 160 km/h: its Jacobi steps the two force tables (direct feedthrough) one step behind.
    The pantograph starts at rest under initial.contact_force_N without the air's lift; once the loads
    arrive the contact force settles about the static force under the air (calibrated: 135.4 N at
    160 km/h, less the pantograph's 50 N/m quasi-static stiffness over its uplift), with no contact loss,
    and it agrees with our iterated master's over the same seconds."""
    scenario = project_tree / "scenarios" / "multidomain_160kmh.ssd"
    execution = CosimExecution.from_ssp_file(str(scenario))
    catenary = execution.slave_index_from_instance_name("Catenary")
    aerodynamics = execution.slave_index_from_instance_name("Aerodynamics")
    force_ref = variables(execution, catenary)["contact_force_N"]
    lift_ref = variables(execution, aerodynamics)["head_force_z_N"]
    series, last = CosimObserver.create_time_series(), CosimObserver.create_last_value()
    execution.add_observer(series)
    execution.add_observer(last)
    series.start_time_series(catenary, value_reference=force_ref, variable_type=CosimVariableType.REAL)
    assert execution.simulate_until(target_time=int(MULTIDOMAIN_S * NS))
    samples = int(round(MULTIDOMAIN_S / STEP_S)) + 1
    *_, forces = series.time_series_real_samples(catenary, force_ref, from_step=0, sample_count=samples)
    forces = np.asarray(forces)
    (lift,) = last.last_real_values(aerodynamics, [lift_ref])
    assert forces.size >= samples - 1 and np.all(np.isfinite(forces))  # the observer may stop one short
    assert lift > 5.0                                   # the air lifts the head at 160 km/h
    settled = forces[int(0.5 / STEP_S):]
    assert settled.min() > 0.0                          # no contact loss
    assert 115.0 < settled.mean() < 150.0

    run_scenario(scenario, tmp_path, stop_time=MULTIDOMAIN_S, progress=False)
    our_forces = pd.read_csv(tmp_path / "results.csv")["Catenary.contact_force_N"].to_numpy()[int(0.5 / STEP_S):]
    assert settled.mean() == pytest.approx(our_forces.mean(), rel=0.03)

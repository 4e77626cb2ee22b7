"""Our FMUs and scenarios outside pantocat: a Python host without pantocat, Ecos, fmpy's SSP runner, a C host.

Each runs the shipped scenario (or the FMUs) as it is, and its contact force is compared
with our master's Jacobi run over the same time, with the pantograph started as those
importers start it (at rest under ``initial.contact_force_N``: they do not solve the
initialization loop, which our master's scenarios do). libcosim: ``test_libcosim.py``.

- A Python host without pantocat (the base interpreter with ``-I -S`` and this environment's
  site-packages on its path but not its ``.pth`` files, so not pantocat's editable install;
  a clean ``HOME``): the FMUs run three times in a row, from the compile cache the first run
  wrote, and again after ``pantocat run`` used the same cache, and ``pantocat run`` after them.
- Ecos (``ecospy``) and the C host step Jacobi like our master's ``algorithm="jacobi"``: the
  same contact force to 1e-9 N.
- fmpy's SSP runner sets every input to 0 for the first step and ignores the parameter
  bindings (it runs the FMUs' start values: the 250 km/h case): one step of zero inputs, then
  a start-up transient against our Jacobi run (at most 14.4 N apart, 5.1 N RMS over the first
  0.1 s) that decays (0.38 N RMS over 0.4-0.5 s, 1 % of the force's standard deviation).
"""
from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from fmpy import read_model_description

from pantocat.cosim import run_scenario

ROOT = Path(__file__).resolve().parents[1]
SITE_PACKAGES = sysconfig.get_paths()["purelib"]
STEP_S = 1e-3
STATIC_START = {"Pantograph.initial.use_contact_force_input": False}


def jacobi_force(scenario: Path, out: Path, stop_time: float) -> np.ndarray:
    run_scenario(scenario, out, STATIC_START, stop_time=stop_time, progress=False, settings={"algorithm": "jacobi"})
    return pd.read_csv(out / "results.csv")["Catenary.contact_force_N"].to_numpy()


@pytest.fixture(scope="module")
def packed(built_fmus):
    """The packed scenarios that ``make fmus`` writes beside the FMUs."""
    folder = built_fmus["Catenary"].parent
    return {speed: folder / f"en50318_{speed}kmh.ssp" for speed in (250, 300)}


def clean_environment(home: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "PANTOCAT_"))}
    env.update(HOME=str(home), MALLOC_CHECK_="3")  # glibc aborts on a corrupted heap, also at exit
    return env


FOREIGN_HOST = textwrap.dedent("""
    import importlib.util, json, sys
    sys.path.append(sys.argv[1])
    leaked = [n for n in ("pantocat", "catenary_fmu", "pantograph_fmu", "modelkit", "master")
              if importlib.util.find_spec(n) is not None]
    assert not leaked, f"pantocat's packages are importable: {leaked}"
    from fmpy.ssp.simulation import simulate_ssp
    result = simulate_ssp(sys.argv[2], stop_time=float(sys.argv[3]), step_size=1e-3)
    print(json.dumps(result["Catenary.contact_force_N"].tolist()))
""")


def run_foreign_host(ssp: Path, home: Path, stop_time: float) -> np.ndarray:
    run = subprocess.run([sys._base_executable, "-I", "-S", "-c", FOREIGN_HOST, SITE_PACKAGES, str(ssp),
                          str(stop_time)], capture_output=True, text=True, env=clean_environment(home), timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    return np.array(json.loads(run.stdout.strip().splitlines()[-1]))


@pytest.fixture(scope="module")
def foreign_runs(packed, tmp_path_factory):
    """fmpy's SSP runner in a Python without pantocat: three runs, ``pantocat run``, a fourth run."""
    home = tmp_path_factory.mktemp("home")
    runs = [run_foreign_host(packed[250], home, 0.5) for _ in range(3)]
    out = tmp_path_factory.mktemp("pantocat-run")
    pantocat = subprocess.run([str(Path(sys.executable).parent / "pantocat"), "run", str(packed[250]), "--stop-time",
                               "0.1", "--out", str(out)], capture_output=True, text=True,
                              env=clean_environment(home), timeout=600)
    rows = len(pd.read_csv(out / "results.csv")) if (out / "results.csv").is_file() else 0
    runs.append(run_foreign_host(packed[250], home, 0.5))
    bundles = sorted(p.name for p in (home / ".cache" / "pantocat" / "fmu-bundles").iterdir())
    return {"runs": runs, "pantocat": pantocat, "pantocat_rows": rows, "bundles": bundles, "home": home}


def test_fmus_run_again_and_again_in_a_host_without_pantocat(foreign_runs):
    first, *others = foreign_runs["runs"]
    for run in others:
        assert np.array_equal(run, first)  # the same numbers from a cache that loads again
    assert len(foreign_runs["bundles"]) == 2  # one persistent copy per FMU build, shared by all the runs
    assert foreign_runs["pantocat"].returncode == 0, foreign_runs["pantocat"].stderr[-3000:]
    assert foreign_runs["pantocat_rows"] == 101  # pantocat's master ran on the same cache, t = 0 .. 0.1 s


def test_a_damaged_compile_cache_is_rebuilt(foreign_runs, packed):
    """numba's cache files cut short (as a full disk might leave them): the FMU deletes them, compiles
    anew and runs on, with the same numbers; the next load has a sound cache again."""
    cached = sorted((foreign_runs["home"] / ".cache").rglob("__pycache__/*.nb[ic]"))
    assert len(cached) >= 10
    for path in cached:
        path.write_bytes(path.read_bytes()[:20])
    assert np.array_equal(run_foreign_host(packed[250], foreign_runs["home"], 0.5), foreign_runs["runs"][0])
    rebuilt = sorted((foreign_runs["home"] / ".cache").rglob("__pycache__/*.nb[ic]"))
    assert len(rebuilt) >= 10 and all(path.stat().st_size > 20 for path in rebuilt if path.suffix == ".nbc")


def test_fmpy_ssp_runner_gives_a_physical_contact_force(foreign_runs, project_tree, tmp_path):
    theirs = foreign_runs["runs"][0]
    ours = jacobi_force(project_tree / "scenarios" / "en50318_250kmh.ssd", tmp_path, 0.5)[1:theirs.size + 1]
    assert theirs[0] == 0.0  # the first step with every input at 0 (the head at the nominal height)
    assert 100.0 < theirs[1] < 130.0 and 50.0 < theirs[1:].min() and theirs.max() < 200.0
    difference = theirs - ours  # (fmpy records the values at t + h at t)

    def rms(window):
        return np.sqrt(np.mean(window ** 2))

    assert np.abs(difference[1:]).max() < 20.0  # the start-up transient of its first step (14.4 N seen)
    assert rms(difference[-100:]) < 0.1 * rms(difference[1:100])  # which decays (5.1 N RMS, then 0.38 N)


ECOS = textwrap.dedent("""
    import json, sys
    from ecospy import EcosSimulation
    sim = EcosSimulation(ssp_path=sys.argv[1], step_size=1e-3)
    sim.init(parameter_set="initialValues")
    forces = [sim.get_real("Catenary::contact_force_N")]
    for _ in range(int(round(float(sys.argv[2]) / 1e-3))):
        sim.step()
        forces.append(sim.get_real("Catenary::contact_force_N"))
    speed = sim.get_real("Pantograph::speed_m_per_s")
    sim.terminate()
    print(json.dumps({"force": forces, "speed": speed}))
""")


def test_ecos_runs_the_packed_scenario_as_our_jacobi_master(packed, project_tree, tmp_path):
    pytest.importorskip("ecospy")
    run = subprocess.run([sys.executable, "-c", ECOS, str(packed[300]), "0.5"], capture_output=True, text=True,
                         env=clean_environment(tmp_path), timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    result = json.loads(run.stdout.strip().splitlines()[-1])
    theirs = np.array(result["force"])
    assert result["speed"] == pytest.approx(300 / 3.6)  # the scenario's parameter set reached the FMU
    ours = jacobi_force(project_tree / "scenarios" / "en50318_300kmh.ssd", tmp_path / "ours", 0.5)
    assert theirs.size == ours.size == 501
    assert np.abs(theirs - ours).max() < 1e-9


def test_pantocat_runs_the_packed_scenario_as_the_loose_one(packed, project_tree, tmp_path):
    run_scenario(packed[300], tmp_path / "packed", stop_time=0.1, progress=False)
    run_scenario(project_tree / "scenarios" / "en50318_300kmh.ssd", tmp_path / "loose", stop_time=0.1, progress=False)
    packed_run, loose = (pd.read_csv(tmp_path / name / "results.csv") for name in ("packed", "loose"))
    pd.testing.assert_frame_equal(packed_run, loose, check_exact=True)
    with zipfile.ZipFile(packed[300]) as zf:
        assert sorted(zf.namelist()) == ["SystemStructure.ssd", "resources/Catenary.fmu", "resources/Pantograph.fmu"]


# -- a C host -----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def c_host(tmp_path_factory):
    import fmpy

    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        pytest.skip("no C compiler")
    binary = tmp_path_factory.mktemp("c-host") / "fmi2_host"
    build = subprocess.run([compiler, "-O1", "-Wall", "-Werror", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                            "-o", str(binary), str(ROOT / "tests" / "c_host" / "fmi2_host.c"), "-ldl"],
                           capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    return binary


def test_c_host_runs_both_fmus_and_exits_cleanly(c_host, built_fmus, project_tree, tmp_path):
    """The plain FMI 2.0 C API through dlopen: one second of the coupled EN 50318 case, three times."""
    dirs, refs, guids = {}, {}, {}
    for model, path in built_fmus.items():
        dirs[model] = tmp_path / model
        with zipfile.ZipFile(path) as zf:
            zf.extractall(dirs[model])
        md = read_model_description(str(path))
        guids[model], refs[model] = md.guid, {v.name: v.valueReference for v in md.modelVariables}
    cat, pan = refs["Catenary"], refs["Pantograph"]
    args = [str(c_host), str(dirs["Catenary"]), guids["Catenary"], str(dirs["Pantograph"]), guids["Pantograph"],
            "1.0", str(STEP_S)] + [str(v) for v in (
        cat["pantograph_position_m"], cat["head_height_m"], cat["head_velocity_m_per_s"], cat["contact_force_N"],
        pan["contact_force_N"], pan["head_height_m"], pan["head_velocity_m_per_s"], pan["pantograph_position_m"])]
    env = clean_environment(tmp_path / "home")
    env["PYTHONPATH"] = SITE_PACKAGES  # numpy, scipy, numba: not pantocat (no .pth files are read from there)
    outputs = []
    for _ in range(3):
        run = subprocess.run(args, capture_output=True, text=True, env=env, timeout=600)
        assert run.returncode == 0, run.stderr[-3000:]
        outputs.append(run.stdout)
    assert outputs[0] == outputs[1] == outputs[2]
    theirs = pd.read_csv(io.StringIO(outputs[0]))["contact_force_N"].to_numpy()
    ours = jacobi_force(project_tree / "scenarios" / "en50318_250kmh.ssd", tmp_path / "ours", 1.0)
    assert theirs.size == ours.size == 1001
    assert np.abs(theirs - ours).max() < 1e-8  # (its clock is (n + 1) h, the master's start + n h)


def test_c_host_is_told_why_an_fmu_cannot_load(c_host, built_fmus, tmp_path):
    """Where the loader cannot load pythonfmu's library, fmi2Instantiate fails with the reason in the host's log."""
    md = read_model_description(str(built_fmus["Catenary"]))
    folder = tmp_path / "Catenary"
    with zipfile.ZipFile(built_fmus["Catenary"]) as zf:
        zf.extractall(folder)
    (folder / "binaries" / "linux64" / "Catenary.pythonfmu.so").unlink()
    run = subprocess.run([str(c_host), str(folder), md.guid, str(folder), md.guid, "0.001", "0.001"] + ["0"] * 8,
                         capture_output=True, text=True, env=clean_environment(tmp_path), timeout=120)
    assert run.returncode == 1
    assert "cannot load" in run.stderr and "Catenary.pythonfmu.so" in run.stderr


def test_the_catenarys_head_start_value_is_where_the_pantograph_starts(built_fmus):
    """An importer that does not set the inputs before initialization (fmpy's SSP runner) starts the
    catenary with the head at its start value: where the pantograph FMU's defaults start the head."""
    from pantograph_fmu.lumped import LumpedPantograph
    from pantograph_fmu.parameters import default_parameters

    pantograph = default_parameters()
    assert pantograph["initial.use_contact_force_input"] is False
    head = LumpedPantograph.from_parameters(pantograph).static_position(pantograph["initial.contact_force_N"])[0]
    start = {v.name: v.start for v in read_model_description(str(built_fmus["Catenary"])).modelVariables}
    assert float(start["head_height_m"]) == pytest.approx(head, rel=1e-12)

"""Shared fixtures: parameter sets, small catenaries that keep the suite fast, the built FMUs, and the
end-to-end validations (one run of each case per session, shared by the tests that read it)."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from catenary_fmu.parameters import default_parameters as catenary_defaults
from pantograph_fmu.parameters import default_parameters as pantograph_defaults


@pytest.fixture
def catenary_params():
    return catenary_defaults()


@pytest.fixture
def pantograph_params():
    return pantograph_defaults()


@pytest.fixture
def small_catenary_params():
    """Four spans: enough for the central-span evaluation, a fraction of the full model's cost."""
    return catenary_defaults().with_overrides({"geometry.n_spans": 4})


ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def built_fmus(tmp_path_factory):
    """Catenary.fmu, Pantograph.fmu, PantographVehicle.fmu and Electromagnetics.fmu, built once per session
    by the same command as ``make fmus``."""
    os.environ.setdefault("PANTOCAT_FMU_CACHE", str(ROOT / "build" / "fmu-cache"))
    out = tmp_path_factory.mktemp("fmus")
    run = subprocess.run([sys.executable, "-m", "pantocat.fmubuild", "--out", str(out)], cwd=ROOT,
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    return {name: out / f"{name}.fmu" for name in ("Catenary", "Pantograph", "PantographVehicle", "Electromagnetics")}


@pytest.fixture(scope="session")
def project_tree(built_fmus, tmp_path_factory):
    """A copy of scenarios/ beside the built FMUs, as the scenarios reference them (../fmus/*.fmu)."""
    tree = tmp_path_factory.mktemp("tree")
    shutil.copytree(ROOT / "scenarios", tree / "scenarios")
    (tree / "fmus").mkdir()
    for path in built_fmus.values():
        shutil.copy(path, tree / "fmus" / path.name)
    return tree


@dataclass(frozen=True)
class Validation:
    """One `pantocat validate en50318` run of a case of tests/reference/cases.py, end to end."""
    exit_code: int
    report: dict
    out_dir: Path


def _validate(case: str, tmp_path_factory, *extra: str) -> Validation:
    from pantocat.cli import main
    from reference.cases import validate_argv
    out = tmp_path_factory.mktemp(f"validate_{case}")
    code = main([*validate_argv(case, out), *extra])
    return Validation(code, json.loads((out / "report.json").read_text()), out)


@pytest.fixture(scope="session")
def standalone_validation(tmp_path_factory):
    """`pantocat validate en50318`: the full reference case at 250 and 300 km/h, standalone."""
    return _validate("standalone", tmp_path_factory)


@pytest.fixture(scope="session")
def fmu_validation(project_tree, tmp_path_factory):
    """`pantocat validate en50318 --via fmu`: the same through the FMUs and the master."""
    return _validate("fmu", tmp_path_factory, "--scenario", str(project_tree / "scenarios" / "en50318_250kmh.ssd"))


@pytest.fixture(scope="session")
def small_validation(tmp_path_factory):
    """Four spans at 250 and 300 km/h, standalone (a second or two each)."""
    return _validate("standalone_4_spans", tmp_path_factory)

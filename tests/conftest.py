"""Shared fixtures: parameter sets and small catenaries that keep the suite fast."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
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
    """Catenary.fmu, Pantograph.fmu and PantographVehicle.fmu, built once per session by the same command
    as ``make fmus``."""
    os.environ.setdefault("PANTOCAT_FMU_CACHE", str(ROOT / "build" / "fmu-cache"))
    out = tmp_path_factory.mktemp("fmus")
    run = subprocess.run([sys.executable, "-m", "pantocat.fmubuild", "--out", str(out)], cwd=ROOT,
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    return {name: out / f"{name}.fmu" for name in ("Catenary", "Pantograph", "PantographVehicle")}


@pytest.fixture(scope="session")
def project_tree(built_fmus, tmp_path_factory):
    """A copy of scenarios/ beside the built FMUs, as the scenarios reference them (../fmus/*.fmu)."""
    tree = tmp_path_factory.mktemp("tree")
    shutil.copytree(ROOT / "scenarios", tree / "scenarios")
    (tree / "fmus").mkdir()
    for path in built_fmus.values():
        shutil.copy(path, tree / "fmus" / path.name)
    return tree

"""Build the pantocat FMUs (FMI 2.0 co-simulation, pythonfmu) and complete their model descriptions.

    python -m pantocat.fmubuild --out fmus               # every model of MODELS (make fmus)
    python -m pantocat.fmubuild --out fmus Pantograph    # one of them

With every model built, the shipped scenarios (``scenarios/*.ssd``) are also packed
as ``.ssp`` archives next to the FMUs (``fmus/en50318_250kmh.ssp``: the SSD and the
FMUs just built under ``resources/``), for importers that read only packed SSPs.

For each model the slave script is staged under a module name no other FMU or build
uses (``pantocat_<model>_<bundle id>``), next to its bundle: the model package and
``modelkit`` (sources, parameter file, readme; their absolute imports of each other
made relative, as the bundle imports them as subpackages of a package of its own),
files the model makes for it at the build (``ModelSpec.generated``: the electromagnetic and aerodynamic force tables), a
manifest of their SHA-256 digests and the bundle id, a digest of all of it. pythonfmu builds the FMU from that; then
``modelDescription.xml`` is rewritten with what pythonfmu leaves out: units and
``UnitDefinitions``, min/max of the parameters, the ``ModelStructure`` (Outputs
with the inputs of their direct feedthrough, none for most, InitialUnknowns with
their dependencies), and the
documentation is added. Finally ``fmpy.validate_fmu`` must report no problem.

All interface facts (names, descriptions, units, bounds, dependencies) come from
the slave classes themselves: this module only writes them into the XML.
"""
from __future__ import annotations

import argparse
import ast
import functools
import hashlib
import html
import importlib.metadata
import importlib.util
import json
import os
import platform
import shutil
import sys
import tempfile
import tomllib
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

SRC = Path(__file__).resolve().parents[1]
SCENARIOS = SRC.parent / "scenarios"
BUNDLED_SUFFIXES = (".py", ".toml", ".md")


class BuildError(RuntimeError):
    """An FMU could not be built or does not validate."""


@dataclass(frozen=True)
class ModelSpec:
    """An FMU to build: a model package (the ``modelkit.model`` protocol, a parameter file) and its
    slave script (a variable table on ``fmuruntime.fmislave.ModelSlave``)."""
    name: str                      # model identifier = slave class name = FMU file name
    slave: str                     # slave script, relative to root
    packages: tuple[str, ...]      # the model's packages (top-level names under root); RUNTIME comes along
    requires: tuple[str, ...]      # third-party modules imported before the bundle (checked on load)
    requirements: tuple[str, ...]  # their distributions, for resources/requirements.txt
    readme: str                    # FMU documentation, relative to root
    root: Path = SRC               # where the model package, slave script and readme are
    # files made for the bundle at each build: (path in the bundle, "module:function" writing it to a path)
    generated: tuple[tuple[str, str], ...] = ()


# Bundled into every FMU with the model's own packages: the models' framework and the FMU runtime.
RUNTIME = ("modelkit", "fmuruntime")

MODELS = {
    "Catenary": ModelSpec("Catenary", "catenary_fmu/fmu/catenary_slave.py", ("catenary_fmu",),
                          ("numpy", "scipy.sparse", "numba"), ("numpy", "scipy", "numba"),
                          "catenary_fmu/fmu/README.md"),
    "Pantograph": ModelSpec("Pantograph", "pantograph_fmu/fmu/pantograph_slave.py", ("pantograph_fmu",),
                            ("numpy", "numba"), ("numpy", "numba"), "pantograph_fmu/fmu/README.md"),
    "PantographVehicle": ModelSpec("PantographVehicle", "pantograph_fmu/fmu/pantograph_vehicle_slave.py",
                                   ("pantograph_fmu",), ("numpy", "scipy.optimize", "numba"),
                                   ("numpy", "scipy", "numba"), "pantograph_fmu/fmu/PantographVehicle.md"),
    # the force table is built from the parameter file at every build (pantocat em table does the same)
    "Electromagnetics": ModelSpec("Electromagnetics", "em_fmu/fmu/electromagnetics_slave.py", ("em_fmu",),
                                  ("numpy", "scipy.interpolate", "numba"), ("numpy", "scipy", "numba"),
                                  "em_fmu/fmu/README.md",
                                  generated=(("em_fmu/force_table.csv", "em_fmu.table:write_default_table"),)),
    "Aerodynamics": ModelSpec("Aerodynamics", "aero_fmu/fmu/aerodynamics_slave.py", ("aero_fmu",),
                              ("numpy", "scipy.interpolate", "numba"), ("numpy", "scipy", "numba"),
                              "aero_fmu/fmu/README.md",
                              generated=(("aero_fmu/aerodynamics_table.csv", "aero_fmu.table:write_default_table"),)),
}


def _version(distribution: str) -> str:
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def pantocat_version() -> str:
    pyproject = SRC.parent / "pyproject.toml"
    if pyproject.is_file():
        return tomllib.loads(pyproject.read_text(encoding="utf-8"))["project"]["version"]
    return _version("pantocat")


# -- staging ----------------------------------------------------------------------------------------
def _bundled_files(root: Path) -> list[Path]:
    files = []
    for path in sorted(root.rglob("*")):
        rel = path.relative_to(root)
        if path.is_file() and path.suffix in BUNDLED_SUFFIXES and "__pycache__" not in rel.parts \
                and rel.parts[0] != "fmu":  # the slave scripts are not part of the model package
            files.append(path)
    return files


def bundled_source(text: str, rel: Path, packages: tuple[str, ...]) -> str:
    """``text`` of the module at ``rel`` (under src/) with its absolute imports of ``packages`` relative.

    In the FMU the bundled packages are subpackages of one package (see ``fmuruntime.bundle.Bundle``),
    so ``from modelkit.integrators import X`` in ``catenary_fmu/dynamics.py`` becomes
    ``from ..modelkit.integrators import X``.

    >>> bundled_source("from modelkit.integrators import X\\nimport numpy\\n",
    ...                Path("catenary_fmu/dynamics.py"), ("catenary_fmu", "modelkit"))
    'from ..modelkit.integrators import X\\nimport numpy\\n'
    """
    lines = text.splitlines(keepends=True)
    dots = "." * len(rel.parent.parts) + "."
    for node in ast.walk(ast.parse(text, filename=str(rel))):
        if isinstance(node, ast.Import) and any(a.name.partition(".")[0] in packages for a in node.names):
            raise BuildError(f"{rel}:{node.lineno}: write 'from {node.names[0].name} import …': a plain "
                             f"import of a bundled package cannot be made relative")
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module.partition(".")[0] in packages:
            line = lines[node.lineno - 1]
            head, tail = line[:node.col_offset], line[node.col_offset:]
            lines[node.lineno - 1] = head + tail.replace(node.module, dots + node.module, 1)
    return "".join(lines)


# Written into each slave script at LOADER_MARK: the one place that knows how a slave script finds
# its bundle. It runs again at every instantiation (pythonfmu's native side re-executes the script).
LOADER_MARK = "# (pantocat.fmubuild writes the bundle loader here: _slave_support())"
BUNDLE_LOADER = '''
if locals() is not globals():
    # pythonfmu's findClass (<= 0.7.0) executes this file again at every instantiation, with this
    # module's namespace as globals, and then releases a reference to that namespace it does not
    # own: give it the one it takes, or the namespace is freed after a few instantiations.
    import ctypes
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(globals()))


def _slave_support():
    """``fmuruntime.fmislave`` of this FMU's bundle, on the pythonfmu the FMU runs on (imported once).

    The bundle's package is made at the folder the FMU was extracted to; ``fmuruntime.bundle``
    may point it at a persistent copy when the slave is instantiated."""
    import importlib
    import sys
    import types
    from pathlib import Path

    package = f"_pantocat_bundle_{BUNDLE_ID}"
    resources = Path(__file__).resolve().parent
    if package not in sys.modules:
        sys.modules[package] = types.ModuleType(package, f"FMU bundle {BUNDLE_ID}")
        sys.modules[package].__path__ = [str(resources / "python-bundle")]
    bundle = importlib.import_module(f"{package}.fmuruntime.bundle")
    return bundle.import_injected(f"{package}.fmuruntime.fmislave",
                                  pythonfmu=bundle.pythonfmu_for(resources, BUNDLE_ID))
'''.strip()


def stage(spec: ModelSpec, workdir: Path) -> tuple[Path, dict]:
    """Write the slave script, its bundle and requirements into ``workdir``; return the script and bundle info."""
    from fmuruntime.bundle import BUNDLE_DIR, BUNDLE_INFO, SOURCE_MTIME_NS

    bundle = workdir / BUNDLE_DIR
    manifest = {}
    packages = tuple(dict.fromkeys((*spec.packages, *RUNTIME)))
    for package in packages:
        base = spec.root if (spec.root / package).is_dir() else SRC
        for path in _bundled_files(base / package):
            rel = path.relative_to(base).as_posix()
            target = bundle / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            if path.suffix == ".py":
                target.write_text(bundled_source(path.read_text(encoding="utf-8"), Path(rel), packages),
                                  encoding="utf-8")
            else:
                shutil.copy2(path, target)
            manifest[rel] = hashlib.sha256(target.read_bytes()).hexdigest()
            os.utime(target, ns=(SOURCE_MTIME_NS, SOURCE_MTIME_NS))
    for rel, writer in spec.generated:
        module, _, function = writer.partition(":")
        target = bundle / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        try:
            getattr(importlib.import_module(module), function)(target)
        except Exception as err:
            raise BuildError(f"{spec.name}: making {rel} with {writer} failed: {type(err).__name__}: {err}") from None
        manifest[rel] = hashlib.sha256(target.read_bytes()).hexdigest()
        os.utime(target, ns=(SOURCE_MTIME_NS, SOURCE_MTIME_NS))
    template = (spec.root / spec.slave).read_text(encoding="utf-8")
    version = pantocat_version()
    identity = json.dumps({"model": spec.name, "manifest": manifest, "version": version,
                           "slave": hashlib.sha256((template + BUNDLE_LOADER).encode()).hexdigest(),
                           "pythonfmu": _version("pythonfmu")}, sort_keys=True)
    bundle_id = hashlib.sha256(identity.encode()).hexdigest()[:12]
    info = {"id": bundle_id, "model": spec.name, "version": version, "packages": list(packages),
            "requires": list(spec.requires), "pythonfmu": _version("pythonfmu"), "manifest": manifest}
    (bundle / BUNDLE_INFO).write_text(json.dumps(info, indent=1), encoding="utf-8")

    if template.count(LOADER_MARK) != 1:
        raise BuildError(f"{spec.slave}: expected the line '{LOADER_MARK}' exactly once")
    script = template.replace(LOADER_MARK, BUNDLE_LOADER)
    for line, value in (("BUNDLE_ID = None", bundle_id), ("PANTOCAT_VERSION = None", version)):
        if script.count(line) != 1:
            raise BuildError(f"{spec.slave}: expected exactly one line starting '{line}'")
        script = script.replace(line, f"{line.split(' = ')[0]} = {value!r}")
    script_path = workdir / f"pantocat_{spec.name.lower()}_{bundle_id}.py"
    script_path.write_text(script, encoding="utf-8")

    built_with = [f"Python {platform.python_version()}"] + [f"{d} {_version(d)}" for d in spec.requirements] \
        + [f"pythonfmu {_version('pythonfmu')}"]
    (workdir / "requirements.txt").write_text(
        f"# Python packages the {spec.name} FMU imports from the host's interpreter (Python >= 3.11):\n"
        "# pythonfmu runs the FMU inside the host's Python, so install them there\n"
        "# (pip install -r requirements.txt). The FMU's own model code is bundled in python-bundle/.\n"
        f"# Built and tested with {', '.join(built_with)}.\n" + "".join(f"{d}\n" for d in spec.requirements),
        encoding="utf-8")
    return script_path, info


def _load_slave_class(script: Path, name: str):
    module_name = script.stem
    module = sys.modules.get(module_name)
    if module is None:
        spec = importlib.util.spec_from_file_location(module_name, script)
        module = importlib.util.module_from_spec(spec)
        sys.modules[module_name] = module
        spec.loader.exec_module(module)
    return getattr(module, name)


# -- the model description --------------------------------------------------------------------------
def _strip_whitespace(root: ET.Element) -> None:
    for element in root.iter():
        if element.text is not None and not element.text.strip():
            element.text = None
        if element.tail is not None and not element.tail.strip():
            element.tail = None


def _number(value, integer: bool) -> str:
    return str(int(value)) if integer else f"{float(value):.16g}"


def complete_model_description(xml: bytes, slave, pythonfmu_version: str) -> bytes:
    """``modelDescription.xml`` of pythonfmu plus units, bounds and the ModelStructure of ``slave``."""
    from fmuruntime.units import UNIT_DEFINITIONS

    root = ET.fromstring(xml)
    _strip_whitespace(root)
    root.set("generationTool", f"PythonFMU {pythonfmu_version} + pantocat.fmubuild")
    cosim = root.find("CoSimulation")
    for flag in ("canHandleVariableCommunicationStepSize", "canGetAndSetFMUstate", "canSerializeFMUstate"):
        cosim.set(flag, "true")

    variables = list(root.find("ModelVariables"))
    index = {sv.get("name"): i for i, sv in enumerate(variables, start=1)}
    units = set()
    for sv in variables:
        name = sv.get("name")
        meta = slave.fmi_meta[name]
        typed = sv[0]
        extra = {}
        if typed.tag == "Real" and meta["unit"]:
            extra["unit"] = meta["unit"]
            units.add(meta["unit"])
        for key in ("min", "max"):
            if meta[key] is not None and typed.tag in ("Real", "Integer"):
                extra[key] = _number(meta[key], typed.tag == "Integer")
        attrib = {**extra, **typed.attrib}
        typed.attrib.clear()
        typed.attrib.update(attrib)

    unknown = sorted(units - set(UNIT_DEFINITIONS))
    if unknown:
        raise BuildError(f"no unit definition for {', '.join(unknown)} (add it to fmuruntime.units.UNIT_DEFINITIONS)")
    definitions = ET.Element("UnitDefinitions")
    for unit in sorted(units):
        exponents = {k: v for k, v in UNIT_DEFINITIONS[unit].items() if k != "factor"}
        base = {k: str(v) for k, v in exponents.items()}
        if "factor" in UNIT_DEFINITIONS[unit]:
            base["factor"] = f"{UNIT_DEFINITIONS[unit]['factor']:.16g}"
        ET.SubElement(ET.SubElement(definitions, "Unit", name=unit), "BaseUnit", base)
    root.insert(list(root).index(cosim) + 1, definitions)

    structure = root.find("ModelStructure")
    structure.clear()
    outputs = ET.SubElement(structure, "Outputs")
    initial = ET.SubElement(structure, "InitialUnknowns")
    for sv in variables:
        causality, name = sv.get("causality"), sv.get("name")
        if causality == "output":
            # The inputs of its direct feedthrough; none: the output changes in doStep only.
            direct = sorted(index[d] for d in slave.direct_dependencies.get(name, ()))
            ET.SubElement(outputs, "Unknown", index=str(index[name]), dependencies=" ".join(map(str, direct)))
        if causality == "calculatedParameter" or (causality == "output" and sv.get("initial", "calculated")
                                                  in ("calculated", "approx")):
            try:
                deps = sorted(index[d] for d in slave.initial_dependencies[name])
            except KeyError as err:
                raise BuildError(f"{name}: unknown initial dependency {err}") from None
            ET.SubElement(initial, "Unknown", index=str(index[name]), dependencies=" ".join(map(str, deps)))
    if not len(initial):
        structure.remove(initial)

    ET.indent(root, space="  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


def variable_table(xml: bytes) -> str:
    """A markdown table of the variables of a model description."""
    root = ET.fromstring(xml)
    rows = ["| name | causality | type | unit | start | description |", "|---|---|---|---|---|---|"]
    for sv in root.find("ModelVariables"):
        typed = sv[0]
        rows.append("| `{}` | {} | {} | {} | {} | {} |".format(
            sv.get("name"), sv.get("causality"), typed.tag, typed.get("unit", ""), typed.get("start", ""),
            (sv.get("description") or "").replace("|", "\\|")))
    return "\n".join(rows)


def documentation(spec: ModelSpec, xml: bytes, info: dict) -> dict[str, str]:
    text = (spec.root / spec.readme).read_text(encoding="utf-8").rstrip()
    text += (f"\n\n## Variables of this build\n\nBundle `{info['id']}`, pantocat {info['version']}, "
             f"pythonfmu {info['pythonfmu']}. Generated from `modelDescription.xml`.\n\n{variable_table(xml)}\n")
    page = (f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{spec.name} FMU</title></head>\n"
            f"<body><pre>\n{html.escape(text)}\n</pre></body></html>\n")
    return {"documentation/README.md": text, "documentation/index.html": page}


# -- the linux64 binary -------------------------------------------------------------------------------
LOADER_SOURCE = Path(__file__).resolve().parent / "native" / "fmi2_loader.c"


def python_library() -> tuple[str, str]:
    """libpython's soname and the path of this interpreter's copy (where a C host loads it from)."""
    import sysconfig

    version = sysconfig.get_config_var("py_version_short")
    soname = f"libpython{version}{sys.abiflags}.so.1.0"
    return soname, str(Path(sysconfig.get_config_var("LIBDIR") or sys.base_prefix) / soname)


@functools.cache
def loader_binary() -> bytes:
    """``native/fmi2_loader.c`` compiled: the linux64 binary of every FMU, in front of pythonfmu's library
    (the same for every model: compiled once per build)."""
    import subprocess
    import sysconfig

    import fmpy

    compiler = (sysconfig.get_config_var("CC") or "cc").split()[0]
    if shutil.which(compiler) is None:
        compiler = "cc"
    soname, path = python_library()
    with tempfile.TemporaryDirectory(prefix="pantocat-loader-") as tmp:
        target = Path(tmp) / "fmi2_loader.so"
        command = [compiler, "-shared", "-fPIC", "-O2", "-Wall", "-Wl,-z,nodelete",
                   f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                   f'-DPANTOCAT_PYTHON_LIBRARY="{soname}"', f'-DPANTOCAT_PYTHON_LIBRARY_PATH="{path}"',
                   "-o", str(target), str(LOADER_SOURCE), "-ldl"]
        try:
            run = subprocess.run(command, capture_output=True, text=True)
        except OSError as err:
            raise BuildError(f"cannot run the C compiler '{compiler}' for the FMU's linux64 binary: {err}") from None
        if run.returncode != 0:
            raise BuildError(f"compiling {LOADER_SOURCE.name} failed:\n{run.stderr}")
        return target.read_bytes()


# -- building ----------------------------------------------------------------------------------------
def build(spec: ModelSpec, out: Path) -> Path:
    """Build ``out/<name>.fmu`` and validate it."""
    from pythonfmu.builder import FmuBuilder

    out.mkdir(parents=True, exist_ok=True)
    target = out / f"{spec.name}.fmu"
    path_before, modules_before = list(sys.path), set(sys.modules)
    with tempfile.TemporaryDirectory(prefix=f"pantocat-{spec.name.lower()}-") as tmp:
        work = Path(tmp)
        staging = work / "stage"
        staging.mkdir()
        script, info = stage(spec, staging)
        try:
            raw = FmuBuilder.build_FMU(script, dest=work / f"{spec.name}.fmu",
                                       project_files=[staging / "python-bundle", staging / "requirements.txt"],
                                       canGetAndSetFMUstate=True, canSerializeFMUstate=True,
                                       canHandleVariableCommunicationStepSize=True)
            slave = _load_slave_class(script, spec.name)(instance_name="fmubuild", resources=str(staging))
        finally:
            sys.path[:] = path_before
            for name in set(sys.modules) - modules_before:
                if name.startswith(("pantocat_", "_pantocat_")):
                    del sys.modules[name]
        loader = loader_binary() if sys.platform.startswith("linux") else None
        linux64 = f"binaries/linux64/{spec.name}.so"
        with zipfile.ZipFile(raw) as zin:
            xml = complete_model_description(zin.read("modelDescription.xml"), slave, info["pythonfmu"])
            partial = target.with_suffix(".fmu.partial")
            with zipfile.ZipFile(partial, "w", compression=zipfile.ZIP_DEFLATED) as zout:
                for item in zin.infolist():
                    data = xml if item.filename == "modelDescription.xml" else zin.read(item)
                    name = item.filename
                    if name == linux64 and loader is not None:  # pythonfmu's library goes behind the loader
                        name = f"binaries/linux64/{spec.name}.pythonfmu.so"
                        zout.writestr(linux64, loader, compress_type=zipfile.ZIP_DEFLATED)
                    zout.writestr(name, data, compress_type=zipfile.ZIP_DEFLATED)
                for name, text in documentation(spec, xml, info).items():
                    zout.writestr(name, text, compress_type=zipfile.ZIP_DEFLATED)
    problems = validate(partial)
    if problems:
        partial.unlink()
        raise BuildError(f"{spec.name}.fmu does not validate:\n  " + "\n  ".join(problems))
    if "numba" in spec.requires:
        try:
            ship_compiled_kernels(partial, info)
        except BuildError:
            partial.unlink()
            raise
    os.replace(partial, target)
    return target


# Two steps of the FMU on its defaults: what makes numba compile every kernel a run uses.
_WARM_UP = """
import sys
from fmpy import simulate_fmu
simulate_fmu(sys.argv[1], stop_time=0.002, step_size=0.001, output_interval=0.001)
"""


def ship_compiled_kernels(fmu: Path, info: dict) -> int:
    """Run ``fmu`` in a fresh interpreter so that numba compiles its kernels into a bundle cache, and
    put the compiled files into the FMU beside the sources they came from; returns their number.

    A first run elsewhere loads them instead of compiling for about 10 s, where numba's version,
    Python's and the processor agree with the build's (numba compiles where they do not).
    """
    import subprocess

    from fmuruntime.bundle import BUNDLE_DIR, CACHE_ENV

    with tempfile.TemporaryDirectory(prefix="pantocat-kernels-") as tmp:
        run = subprocess.run([sys.executable, "-c", _WARM_UP, str(fmu)], env={**os.environ, CACHE_ENV: tmp},
                             capture_output=True, text=True)
        if run.returncode != 0:
            raise BuildError(f"running {fmu.name} to compile its kernels failed:\n{run.stderr[-3000:]}")
        root = Path(tmp) / info["id"]
        compiled = sorted(path for path in root.rglob("__pycache__/*") if path.suffix in (".nbi", ".nbc"))
        with zipfile.ZipFile(fmu, "a", compression=zipfile.ZIP_DEFLATED) as zf:
            for path in compiled:
                zf.write(path, f"resources/{BUNDLE_DIR}/{path.relative_to(root).as_posix()}")
    return len(compiled)


def validate(path: Path) -> list[str]:
    from fmpy.validation import validate_fmu

    return validate_fmu(str(path))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pantocat.fmubuild", description=__doc__.split("\n\n")[0])
    parser.add_argument("models", nargs="*", metavar="MODEL", help=f"models to build ({', '.join(MODELS)}; default all)")
    parser.add_argument("--out", default="fmus", help="output folder (default: fmus)")
    args = parser.parse_args(argv)
    for name in args.models:
        if name not in MODELS:
            parser.error(f"unknown model '{name}' (choose from {', '.join(MODELS)})")
    built = {}
    for name in args.models or list(MODELS):
        try:
            path = built[f"{name}.fmu"] = build(MODELS[name], Path(args.out))
        except BuildError as err:
            print(f"error: {err}", file=sys.stderr)
            return 1
        with zipfile.ZipFile(path) as zf:
            root = ET.fromstring(zf.read("modelDescription.xml"))
        count = len(root.find("ModelVariables"))
        print(f"{path}: {count} variables, {path.stat().st_size / 1024:.0f} KiB, validated")
    if len(built) == len(MODELS) and SCENARIOS.is_dir():
        from master.archive import pack

        from master.errors import ScenarioError

        for ssd in sorted(SCENARIOS.glob("*.ssd")):
            try:
                path = pack(ssd, Path(args.out) / f"{ssd.stem}.ssp", built)
            except (ScenarioError, OSError) as err:
                print(f"error: packing {ssd}: {err}", file=sys.stderr)
                return 1
            print(f"{path}: {ssd.name} with its FMUs, {path.stat().st_size / 1024:.0f} KiB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The Catenary and Pantograph FMUs, built once per session and driven through fmpy's low-level API."""
from __future__ import annotations

import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException, calloc, free  # noqa: E402
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,  # noqa: E402
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.validation import validate_fmu  # noqa: E402

import catenary_fmu  # noqa: E402  (the working tree's copy: the FMUs must not use or disturb it)
from catenary_fmu.parameters import default_parameters as catenary_defaults  # noqa: E402
from pantograph_fmu.parameters import default_parameters as pantograph_defaults  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
X0 = 60.0      # start at the second support of a 4-span catenary
H = 1e-3
FMI_ERROR = 3  # pythonfmu answers fmi2Fatal (4) for every Python exception; both are failures


@pytest.fixture(scope="session")
def fmus(built_fmus):
    """Both FMUs and a folder each is extracted to."""
    return {name: (path, extract(str(path)), read_model_description(str(path))) for name, path in built_fmus.items()}


class Instance:
    """One FMU instance with a logger that keeps the messages and access to variables by name."""

    def __init__(self, fmus, model: str, name: str | None = None):
        path, unzipdir, md = fmus[model]
        self.md, self.messages = md, []
        self.variables = {v.name: v for v in md.modelVariables}
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=name or model.lower())
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)
        self.t = 0.0

    def _log(self, env, instance, status, category, message):
        self.messages.append((status, (category or b"").decode(), message.decode()))

    def set(self, values: dict) -> None:
        for name, value in values.items():
            v = self.variables[name]
            {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger, "Boolean": self.fmu.setBoolean,
             "String": self.fmu.setString}[v.type]([v.valueReference], [value])

    def get(self, *names):
        out = []
        for name in names:
            v = self.variables[name]
            out += {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger, "Boolean": self.fmu.getBoolean,
                    "String": self.fmu.getString}[v.type]([v.valueReference])
        return out if len(out) > 1 else out[0]

    def outputs(self):
        names = [n for n, v in self.variables.items() if v.causality == "output"]
        return np.array([float(x) for x in (self.get(n) for n in names)])

    def initialize(self, values: dict) -> None:
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(values)

    def step(self, h: float = H) -> None:
        self.fmu.doStep(self.t, h, noSetFMUStatePriorToCurrentPoint=False)
        self.t += h

    def errors(self):
        return [m for s, c, m in self.messages if s >= FMI_ERROR and c == "logStatusError"]

    def close(self) -> None:
        try:
            self.fmu.terminate()
        except FMICallException:
            pass
        self.fmu.freeInstance()


@pytest.fixture
def pair(fmus):
    """Catenary (4 spans) and pantograph in coupled static contact at X0, still in initialization mode."""
    cat, pan = Instance(fmus, "Catenary"), Instance(fmus, "Pantograph")
    cat.initialize({"geometry.n_spans": 4, "pantograph_position_m": X0})
    pan.initialize({"run.start_position_m": X0})
    yield cat, pan
    cat.close()
    pan.close()


def static_contact(cat, pan) -> float:
    """Secant iteration on F - F_cat(head(F)) over the two FMUs' initial outputs; returns F.

    The iterated start, as the pantocat master's scenarios have it: the pantograph at rest
    under its contact-force input."""
    pan.set({"initial.use_contact_force_input": True})

    def residual(force):
        pan.set({"contact_force_N": force})
        cat.set({"head_height_m": pan.get("head_height_m")})
        return force - cat.get("contact_force_N")

    f0, f1 = 100.0, 120.0
    r0, r1 = residual(f0), residual(f1)
    for _ in range(20):
        f0, r0, f1 = f1, r1, f1 - r1 * (f1 - f0) / (r1 - r0)
        r1 = residual(f1)
        if abs(r1) < 1e-9:
            return f1
    raise AssertionError("initial static contact did not converge")


def gauss_seidel(cat, pan, n: int, h: float = H) -> np.ndarray:
    """Pantograph with the last contact force, then the catenary with its new position and head."""
    forces = []
    force = cat.get("contact_force_N")
    for _ in range(n):
        pan.set({"contact_force_N": force})
        pan.step(h)
        x, head = pan.get("pantograph_position_m", "head_height_m")
        cat.set({"pantograph_position_m": x, "head_height_m": head})
        cat.step(h)
        force = cat.get("contact_force_N")
        forces.append(force)
    return np.array(forces)


def start(cat, pan) -> float:
    force = static_contact(cat, pan)
    cat.fmu.exitInitializationMode()
    pan.fmu.exitInitializationMode()
    return force


# -- the model descriptions -------------------------------------------------------------------------
@pytest.mark.parametrize("model", ["Catenary", "Pantograph"])
def test_fmus_validate(fmus, model):
    path, _, md = fmus[model]
    assert validate_fmu(str(path)) == []
    cosim = md.coSimulation
    assert cosim.canGetAndSetFMUstate and cosim.canSerializeFMUstate and cosim.canHandleVariableCommunicationStepSize
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
        assert {"resources/requirements.txt", "documentation/index.html", "resources/python-bundle/BUNDLE.json",
                f"binaries/linux64/{model}.so", f"binaries/linux64/{model}.pythonfmu.so"} <= names
        root = ET.fromstring(zf.read("modelDescription.xml"))
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert {u.variable.name for u in md.initialUnknowns} >= {v.name for v in outputs}
    assert all(u.dependencies == [] for u in md.outputs)  # no direct feedthrough
    units = {u.get("name") for u in root.iter("Unit")}
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type == "Real" and v.name.split("[")[0].endswith(("_N", "_m", "_s", "_kg")):
            assert v.unit in units, v.name


def test_every_parameter_is_an_fmu_parameter(fmus):
    for model, defaults in (("Catenary", catenary_defaults()), ("Pantograph", pantograph_defaults())):
        md = fmus[model][2]
        params = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
        expected = set()
        for name, entry in defaults.entries.items():
            if isinstance(entry.value, list):
                expected |= {f"{name}[{i}]" for i in range(1, len(entry.value) + 1)}
                assert [float(params[f"{name}[{i}]"].start) for i in range(1, len(entry.value) + 1)] == entry.value
            else:
                expected.add(name)
                kind = {bool: "Boolean", int: "Integer", float: "Real", str: "String"}[type(entry.value)]
                assert params[name].type == kind and params[name].variability == "fixed"
        assert set(params) == expected
    cat = {v.name: v for v in fmus["Catenary"][2].modelVariables}
    assert cat["contact_wire.tension_N"].unit == "N" and float(cat["contact_wire.tension_N"].start) == 20000.0
    assert cat["contact.penalty_stiffness_N_per_m"].unit == "N/m"
    assert cat["uplift_support_m[21]"].causality == "output"


# -- coupled runs ------------------------------------------------------------------------------------
def test_coupled_run_matches_the_standalone_solver(pair):
    from pantocat.standalone import simulate

    cat, pan = pair
    force0 = start(cat, pan)
    forces = gauss_seidel(cat, pan, 300)
    assert cat.errors() == [] and pan.errors() == []

    reference = simulate(catenary_defaults().with_overrides({"geometry.n_spans": 4}),
                         pantograph_defaults().with_overrides({"run.start_position_m": X0})).history
    assert force0 == pytest.approx(reference["contact_force_N"].iloc[0], rel=1e-12)  # same static contact
    ref = reference["contact_force_N"].to_numpy()[1:301]
    assert 100.0 < forces.mean() < 125.0 and forces.min() > 40.0
    # Gauss-Seidel lags the force by one step; the monolithic solution is within a few newtons.
    assert np.sqrt(np.mean((forces - ref) ** 2)) < 2.0 and np.abs(forces - ref).max() < 5.0
    assert pan.get("pantograph_position_m") == pytest.approx(X0 + 250 / 3.6 * 0.3)
    count = cat.get("support_count")
    uplift = [cat.get(f"uplift_support_m[{k}]") for k in range(1, 22)]
    assert count == 5 and all(u == 0.0 for u in uplift[count:]) and max(uplift[:count]) > 1e-3


def test_slow_run_stays_near_the_static_force(fmus):
    """At 20 km/h the Gauss-Seidel coupled FMUs stay in quasi-static contact, about the static 117 N."""
    cat, pan = Instance(fmus, "Catenary"), Instance(fmus, "Pantograph")
    cat.initialize({"geometry.n_spans": 4, "pantograph_position_m": X0})
    pan.initialize({"run.start_position_m": X0, "run.speed_kmh": 20.0})
    force0 = start(cat, pan)
    forces = gauss_seidel(cat, pan, 300)
    assert 110.0 < force0 < 125.0
    assert forces.min() > 110.0 and forces.max() < 125.0
    cat.close()
    pan.close()


def test_pantograph_external_forces_and_moving_base(fmus):
    """The interface for the vehicle and the force tables: a base raised by 1 cm lifts the pantograph
    at rest by 1 cm; a constant head force and frame force, held with the contact force fixed,
    settle at the static solution K q = (f_h - F, F0 + f_f); a base moving at constant speed is
    followed at that speed once the transient has died out (the damped system's steady state)."""
    from pantograph_fmu.lumped import LumpedPantograph
    from pantograph_fmu.parameters import default_parameters

    model = LumpedPantograph.from_parameters(default_parameters())
    force = 100.0
    plain, raised = Instance(fmus, "Pantograph", name="plain"), Instance(fmus, "Pantograph", name="raised")
    plain.initialize({"contact_force_N": force})
    raised.initialize({"contact_force_N": force, "base_height_m": 0.01})
    for inst in (plain, raised):
        inst.fmu.exitInitializationMode()
    assert raised.get("head_height_m") - plain.get("head_height_m") == pytest.approx(0.01, abs=1e-12)
    assert raised.get("frame_height_m") - plain.get("frame_height_m") == pytest.approx(0.01, abs=1e-12)

    plain.set({"head_force_N": 5.0, "frame_force_N": -3.0})
    for _ in range(20000):  # 20 s: the slowest mode (frame on k2 = 50 N/m, c2) has decayed
        plain.step()
    expected = model.static_position(force, model.external_load(head_force=5.0, frame_force=-3.0))
    assert [plain.get("head_height_m"), plain.get("frame_height_m")] == pytest.approx(expected.tolist(), abs=1e-6)

    speed = 0.02  # m/s
    for _ in range(20000):
        raised.set({"base_height_m": 0.01 + speed * (raised.t + H), "base_velocity_m_per_s": speed})
        raised.step()
    assert raised.get("frame_velocity_m_per_s") == pytest.approx(speed, rel=1e-3)
    assert raised.get("head_velocity_m_per_s") == pytest.approx(speed, rel=1e-3)
    for inst in (plain, raised):
        inst.close()


@pytest.mark.parametrize("serialized", [False, True])
def test_fmu_state_round_trip_is_bit_identical(pair, serialized):
    cat, pan = pair
    start(cat, pan)
    gauss_seidel(cat, pan, 100)
    states = [inst.fmu.getFMUstate() for inst in (cat, pan)]
    if serialized:
        blobs = [inst.fmu.serializeFMUstate(s) for inst, s in zip((cat, pan), states)]
        for inst, s in zip((cat, pan), states):
            inst.fmu.freeFMUstate(s)
        states = [inst.fmu.deSerializeFMUstate(b) for inst, b in zip((cat, pan), blobs)]
    t = cat.t
    first = gauss_seidel(cat, pan, 50)
    outputs = [cat.outputs(), pan.outputs()]
    for round_ in range(2):  # restoring twice: the saved state is not changed by continuing
        for inst, s in zip((cat, pan), states):
            inst.fmu.setFMUstate(s)
            inst.t = t
        again = gauss_seidel(cat, pan, 50)
        assert np.array_equal(first, again)
        assert np.array_equal(outputs[0], cat.outputs()) and np.array_equal(outputs[1], pan.outputs())
    for inst, s in zip((cat, pan), states):
        inst.fmu.freeFMUstate(s)


def test_variable_step_size(pair):
    """A doStep with another h works, and equals the working tree's physics stepped with that h."""
    from catenary_fmu.dynamics import CatenaryDynamics
    from catenary_fmu.static_contact import StaticContactSolver
    from modelkit.integrators import GeneralizedAlpha

    cat, pan = pair
    start(cat, pan)
    head0 = cat.get("head_height_m")
    record, steps = [], [H, H / 2, H / 2, 2 * H, H]
    for h in steps:
        pan.set({"contact_force_N": cat.get("contact_force_N")})
        pan.step(h)
        x, head = pan.get("pantograph_position_m", "head_height_m")
        cat.set({"pantograph_position_m": x, "head_height_m": head})
        cat.step(h)
        record.append((h, x, head))
        assert 50.0 < cat.get("contact_force_N") < 200.0
    assert cat.errors() == [] and any("h = 0.0005" in m for _, _, m in cat.messages)
    assert pan.get("pantograph_position_m") == pytest.approx(X0 + 250 / 3.6 * sum(steps))

    # The same inputs through the working tree's catenary_fmu, head prescribed.
    base = catenary_fmu.build(catenary_defaults().with_overrides({"geometry.n_spans": 4}))
    contact = StaticContactSolver(base).solve(X0, head0)
    state = base.state_at_rest(contact.displacement, contact.force_N, X0)
    for h, x, head in record:
        dyn = CatenaryDynamics(base.structure, base.shape, GeneralizedAlpha.named("houbolt", h), base.contact_stiffness,
                               base.max_active_set_iterations)
        state, result = dyn.step(state, x, head, 0.0)
    assert cat.get("contact_force_N") == pytest.approx(result.force_N, rel=1e-9)
    assert cat.get("wire_height_m") == pytest.approx(result.wire_height_m, rel=1e-9)


# -- errors ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name, value, words", [
    ("contact_wire.tension_N", -20000.0, "parameter 'contact_wire.tension_N' must be positive"),
    ("solver.integrator", "euler", "parameter 'solver.integrator' must be one of houbolt, hht, newmark"),
    ("geometry.dropper_positions_m[2]", 70.0, "parameter 'geometry.dropper_positions_m' must increase"),
    ("geometry.n_spans", 25, "parameter 'geometry.n_spans' must be <= 20"),
])
def test_bad_parameter_is_refused_with_its_name(fmus, name, value, words):
    cat = Instance(fmus, "Catenary")
    cat.initialize({"geometry.n_spans": 4, "pantograph_position_m": X0, name: value})
    with pytest.raises(FMICallException) as err:
        cat.fmu.exitInitializationMode()
    assert err.value.status >= FMI_ERROR
    assert any(words in m and m.startswith("catenary: exitInitializationMode") for m in cat.errors()), cat.messages
    cat.close()  # the host survives: freeing the failed instance is safe, and the next test runs


def test_bad_pantograph_parameter(fmus):
    pan = Instance(fmus, "Pantograph")
    pan.initialize({"head.mass_kg": 0.0})
    with pytest.raises(FMICallException):
        pan.fmu.exitInitializationMode()
    assert any("parameter 'head.mass_kg' must be positive" in m for m in pan.errors())
    pan.close()


def test_failed_step_is_reported_and_leaves_the_state(pair):
    """A doStep that fails (pantograph off the wires) reports why and changes nothing: rolled back, it goes on."""
    cat, pan = pair
    start(cat, pan)
    gauss_seidel(cat, pan, 20)
    saved, t = cat.fmu.getFMUstate(), cat.t
    inputs, reference = [], []
    for _ in range(5):
        pan.set({"contact_force_N": cat.get("contact_force_N")})
        pan.step()
        inputs.append(pan.get("pantograph_position_m", "head_height_m"))
        cat.set(dict(zip(("pantograph_position_m", "head_height_m"), inputs[-1])))
        cat.step()
        reference.append(cat.get("contact_force_N"))

    cat.fmu.setFMUstate(saved)
    cat.t = t
    cat.set({"pantograph_position_m": 1000.0})
    with pytest.raises(FMICallException) as err:
        cat.step()
    assert err.value.status >= FMI_ERROR
    assert any("pantograph_position_m = 1000.0 m lies outside the catenary" in m for m in cat.errors())
    # pythonfmu calls every failure fatal, but the instance is intact: a master may roll back and go on.
    cat.fmu.setFMUstate(saved)
    cat.fmu.freeFMUstate(saved)
    cat.t = t
    replay = []
    for x, head in inputs:
        cat.set({"pantograph_position_m": x, "head_height_m": head})
        cat.step()
        replay.append(cat.get("contact_force_N"))
    assert replay == reference


def test_host_survives_many_failures(fmus):
    for i in range(5):
        pan = Instance(fmus, "Pantograph", name=f"bad{i}")
        pan.initialize({"uplift.static_force_N": -1.0})
        with pytest.raises(FMICallException):
            pan.fmu.exitInitializationMode()
        pan.close()
    import gc

    gc.collect()
    good = Instance(fmus, "Pantograph")
    good.initialize({})
    good.fmu.exitInitializationMode()
    good.step()
    assert good.get("head_height_m") == pytest.approx(0.0443, abs=1e-4)  # at rest under initial.contact_force_N
    good.close()


# -- isolation ---------------------------------------------------------------------------------------
def test_fmus_run_their_bundled_copies(fmus, monkeypatch):
    import modelkit
    from catenary_fmu import dynamics as host_dynamics

    host = {name: sys.modules[name] for name in ("catenary_fmu", "catenary_fmu.dynamics", "modelkit")}
    assert Path(host_dynamics.__file__).is_relative_to(ROOT / "src")

    def broken(*args, **kwargs):
        raise AssertionError("an FMU used the host's catenary_fmu")

    monkeypatch.setattr(host_dynamics.CatenaryDynamics, "step", broken)
    cat, pan = Instance(fmus, "Catenary"), Instance(fmus, "Pantograph")
    cat.initialize({"geometry.n_spans": 4, "pantograph_position_m": X0})
    pan.initialize({"run.start_position_m": X0})
    start(cat, pan)
    forces = gauss_seidel(cat, pan, 10)
    assert forces.min() > 50.0
    cat.close()
    pan.close()

    for name, module in host.items():
        assert sys.modules[name] is module  # the host's entries are untouched
    bundles = {}
    for model in ("Catenary", "Pantograph"):
        with zipfile.ZipFile(fmus[model][0]) as zf:
            import json

            info = json.loads(zf.read("resources/python-bundle/BUNDLE.json"))
        alias = f"_pantocat_bundle_{info['id']}"
        package = info["packages"][0]
        module = sys.modules[f"{alias}.{package}"]
        assert not Path(module.__file__).is_relative_to(ROOT / "src")
        assert module is not sys.modules.get(package)
        bundles[model] = sys.modules[f"{alias}.modelkit"]
        assert sys.modules[f"pantocat_{model.lower()}_{info['id']}"]  # the slave script's unique name
    assert len({id(bundles["Catenary"]), id(bundles["Pantograph"]), id(modelkit)}) == 3


def test_process_exits_cleanly(fmus):
    """Load both FMUs, step, free, leave: the host's pythonfmu and sys.path are untouched, and the exit
    (with the atexit reset) is clean under ``-X dev``."""
    code = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        import test_fmus as t
        from fmpy import read_model_description
        fmus = {{m: (p, d, read_model_description(p)) for m, p, d in {[(m, str(v[0]), str(v[1])) for m, v in fmus.items()]!r}}}
        cat, pan = t.Instance(fmus, "Catenary"), t.Instance(fmus, "Pantograph")
        cat.initialize({{"geometry.n_spans": 4, "pantograph_position_m": t.X0}})
        pan.initialize({{"run.start_position_m": t.X0}})
        t.start(cat, pan)
        t.gauss_seidel(cat, pan, 5)
        cat.close(); pan.close()
        # pythonfmu's copy in the FMUs stays private: the host's sys.path and 'import pythonfmu' are its own.
        assert "pythonfmu" not in sys.modules and any(k.startswith("_pantocat_pythonfmu_") for k in sys.modules)
        assert not any("resources" in p for p in sys.path), sys.path
        import pythonfmu, pathlib
        assert (pathlib.Path(pythonfmu.__file__).parent / "resources" / "binaries").is_dir()
        print("done")
    """)
    run = subprocess.run([sys.executable, "-X", "dev", "-c", code], capture_output=True, text=True, cwd=ROOT,
                         timeout=300)
    assert run.returncode == 0 and run.stdout.strip().endswith("done"), run.stderr[-2000:]


def test_every_instance_leaves_the_hosts_import_path_alone(fmus):
    """The native side puts resources/ on sys.path at each instantiation, also for a second
    extraction of the same build, whose slave script is already imported."""
    import importlib.util
    host = importlib.util.find_spec("pythonfmu").origin
    path, _, md = fmus["Catenary"]
    elsewhere = {"Catenary": (path, extract(str(path)), md)}
    before = list(sys.path)
    instances = [Instance(fmus, "Catenary", name="first"), Instance(elsewhere, "Catenary", name="second")]
    try:
        assert sys.path == before
        assert importlib.util.find_spec("pythonfmu").origin == host
    finally:
        for instance in instances:
            instance.close()


@pytest.mark.parametrize("model", ["Catenary", "Pantograph"])
def test_many_instances_keep_the_slave_modules_namespace(fmus, model):
    """pythonfmu executes the slave script again at every instantiation and releases a reference to its
    module's namespace that it does not own; the script gives it back. Forty instances in one process
    all start, and the namespace's reference count never falls (without the fix the Pantograph's runs
    down by one per instance and its namespace is freed at the third)."""
    counts = []
    for i in range(40):
        instance = Instance(fmus, model, name=f"many{i}")
        module = next(m for n, m in sys.modules.items() if n.startswith(f"pantocat_{model.lower()}_"))
        counts.append(sys.getrefcount(module.__dict__))
        instance.close()
    assert all(later >= earlier for earlier, later in zip(counts, counts[1:])), counts

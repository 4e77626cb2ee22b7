"""Section 5 of ``make bench``, its overhead part: what the master and the FMI calls cost per step.

``scenarios/en50318_250kmh.ssd`` run on two stub FMUs (``tests/toy_models/stub_fmu``: the
Catenary's and the Pantograph's variables over next to no arithmetic, built here with
``pantocat.fmubuild``): its time loop per step is the co-simulation's overhead alone (the
master, ctypes, pythonfmu's wrapper, the slaves' runtime), with the same connections, recorded
variables, algorithm and settings. Counted in the time loop only (``iterate_steps``): the FMI
calls per step by function and the time in them (``master.fmi2.Slave._call``, as section 9
times the FMUs); the master's own time is the rest, less what the timing itself costs.
"""
from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "en50318_250kmh.ssd"
TOY = ROOT / "tests" / "toy_models"
STOP_TIME_S = 1.0
REPEATS = 7
# the scenario's FMUs and the stubs that stand in for them: (model identifier, slave script)
STUB_FOR = {"Catenary": ("StubCatenary", "stub_fmu/fmu/stub_catenary_slave.py"),
            "Pantograph": ("StubPantograph", "stub_fmu/fmu/stub_pantograph_slave.py")}


def stub_specs():
    from pantocat import fmubuild
    return [fmubuild.ModelSpec(stub, slave, ("stub_fmu",), (), (), "stub_fmu/fmu/README.md", root=TOY)
            for stub, slave in STUB_FOR.values()]


def stub_scenario(folder: Path) -> Path:
    """The EN 50318 scenario in ``folder/scenarios`` with its FMUs replaced by the stubs (built into
    ``folder/fmus``): the same relative layout as the repository's."""
    from pantocat import fmubuild
    for spec in stub_specs():
        fmubuild.build(spec, folder / "fmus")
    text = SCENARIO.read_text(encoding="utf-8")
    for name, (stub, _slave) in STUB_FOR.items():
        source = f'source="../fmus/{name}.fmu"'
        if text.count(source) != 1:
            raise RuntimeError(f"{SCENARIO}: expected one component with {source}")
        text = text.replace(source, f'source="../fmus/{stub}.fmu"')
    path = folder / "scenarios" / SCENARIO.name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def _timed(call, calls: dict, spent: dict, by_component: dict, calls_by_component: dict, counting: list):
    """``call`` (``Slave._call``'s signature) with each call's time and count added up while ``counting``."""
    def timed(slave, function, method, *args):
        if not counting:
            return call(slave, function, method, *args)
        start = time.perf_counter()
        try:
            return call(slave, function, method, *args)
        finally:
            seconds = time.perf_counter() - start
            spent[function] = spent.get(function, 0.0) + seconds
            calls[function] = calls.get(function, 0) + 1
            by_component[slave.name] = by_component.get(slave.name, 0.0) + seconds
            calls_by_component[slave.name] = calls_by_component.get(slave.name, 0) + 1
    return timed


def timing_cost_s(batch: int = 20000, batches: int = 7) -> float:
    """What the timing of one call adds outside the time it measures (charged to the master's share
    otherwise): a timed no-op call against the plain one, median of ``batches``."""
    class Named:
        name = "probe"

    def plain(slave, function, method, *args):
        return None

    timed = _timed(plain, {}, {}, {}, {}, [True])
    probe, costs = Named(), []
    for _ in range(batches):
        start = time.perf_counter()
        for _ in range(batch):
            plain(probe, "f", None)
        middle = time.perf_counter()
        for _ in range(batch):
            timed(probe, "f", None)
        costs.append((time.perf_counter() - middle - (middle - start)) / batch)
    return statistics.median(costs)


def counted_run(scenario: Path, stop_time: float | None, **simulate_options) -> dict:
    """One run (``master.simulate`` with ``simulate_options``) with every FMI call of the time loop
    counted and timed (``stop_time`` None: the scenario's): ``calls`` and ``spent_s`` by function,
    ``by_component_s`` and ``calls_by_component`` by component, ``loop_s`` the time loop's wall time
    (the summary's ``time_loop_s``), ``timing_s`` what the timing added outside the calls
    (:func:`timing_cost_s` per call)."""
    import master
    from master import fmi2, simulation

    calls: dict[str, int] = {}
    spent: dict[str, float] = {}
    by_component: dict[str, float] = {}
    calls_by_component: dict[str, int] = {}
    counting = []
    original_call, original_loop = fmi2.Slave._call, simulation.iterate_steps
    timed = _timed(original_call, calls, spent, by_component, calls_by_component, counting)

    def loop(*args, **kwargs):
        counting.append(True)
        try:
            return original_loop(*args, **kwargs)
        finally:
            counting.clear()

    fmi2.Slave._call, simulation.iterate_steps = timed, loop
    try:
        summary = master.simulate(scenario, stop_time=stop_time, **simulate_options)
    finally:
        fmi2.Slave._call, simulation.iterate_steps = original_call, original_loop
    return {"summary": summary, "calls": calls, "spent_s": spent, "by_component_s": by_component,
            "calls_by_component": calls_by_component, "loop_s": summary.time_loop_s,
            "timing_s": sum(calls.values()) * timing_cost_s()}


def loop_seconds_per_step(summary) -> float:
    return summary.time_loop_s / summary.steps


def measure(scenario: Path | None = None) -> dict:
    """The stub co-simulation: its time loop per step (median of REPEATS plain runs), then one counted run."""
    import master

    with tempfile.TemporaryDirectory(prefix="pantocat_bench_stubs_") as tmp:
        scenario = scenario or stub_scenario(Path(tmp))
        master.simulate(scenario, stop_time=0.05)
        per_step = [loop_seconds_per_step(master.simulate(scenario, stop_time=STOP_TIME_S)) for _ in range(REPEATS)]
        counted = counted_run(scenario, STOP_TIME_S)
    summary = counted["summary"]
    return {"per_step_s": statistics.median(per_step), "runs_s": per_step, "steps": summary.steps,
            "iterations_mean": summary.iterations_per_step_mean, "calls": counted["calls"],
            "spent_s": counted["spent_s"], "counted_per_step_s": counted["loop_s"] / summary.steps,
            "timing_s": counted["timing_s"]}


def report(stubs: dict, table) -> None:
    """The rows of section 5 that show the overhead (``table``: benchmarks/run.py's)."""
    steps = stubs["steps"]
    total_calls = sum(stubs["calls"].values())
    in_calls = sum(stubs["spent_s"].values())
    rows = [("stub FMUs, time loop", f"{stubs['per_step_s'] * 1e6:8.1f} us per step   (median of {REPEATS} runs of "
                                     f"{STOP_TIME_S:g} s: " + ", ".join(f"{s * 1e6:.1f}" for s in stubs["runs_s"])
                                     + f" us; {stubs['iterations_mean']:.3f} iterations per step)"),
            ("  FMI calls per step", f"{total_calls / steps:8.2f}     (counted run: "
                                     f"{stubs['counted_per_step_s'] * 1e6:.1f} us per step with the counting)")]
    for function, count in sorted(stubs["calls"].items(), key=lambda item: -item[1]):
        seconds = stubs["spent_s"][function]
        rows.append((f"    {function}", f"{count / steps:8.2f}     {seconds / count * 1e6:6.2f} us per call, "
                                         f"{seconds / steps * 1e6:6.1f} us per step"))
    own = stubs["counted_per_step_s"] - (in_calls + stubs["timing_s"]) / steps
    rows.append(("  master's own time", f"{own * 1e6:8.1f} us per step   (the counted time loop outside the FMI calls, "
                                        f"less the timing's own {stubs['timing_s'] / steps * 1e6:.1f} us)"))
    table(rows)

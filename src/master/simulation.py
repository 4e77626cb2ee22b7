"""The run: scenario -> instantiate -> initialize -> iterate steps -> results.

:func:`simulate` is the whole of it; each stage is a small function below. While it
runs, a SIGINT/SIGTERM arriving during an FMI call is delivered when the call returns
(:mod:`master.signals`): the run stops in the master's code, as after any other
exception, with the rows so far in the sink and every instance freed.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import gc
import time as _time
from fnmatch import fnmatchcase
from operator import itemgetter
from pathlib import Path
from typing import Any, Callable, Sequence

from .algorithms import ALGORITHMS, Coupling, Link, Rejected
from .errors import (FMUError, SettingsError, SimulationError,
                     StepSizeError, UnknownParameterError)
from .feedthrough import direct_inputs, refuse_algebraic_loops, step_order
from .fmi2 import Slave, discard_cached
from .results import Summary, as_sink
from .signals import deferred, holding_signals
from .settings import MasterSettings, check_settings
from .ssp import Scenario, read_scenario
from .values import coerce, settable_variable


def simulate(scenario: Scenario | str | Path, stop_time: float | None = None, *,
             start_time: float | None = None,
             parameter_overrides: dict[str, Any] | None = None,
             settings: MasterSettings | dict[str, Any] | None = None,
             sink=None,
             progress: Callable[[float, float], Any] | None = None) -> Summary:
    """Run ``scenario`` (a :class:`Scenario`, or the path of an ``.ssd``/``.ssp``).

    ``stop_time``/``start_time`` default to the ``ssd:DefaultExperiment``.
    ``parameter_overrides``: ``{"Component.variable": value}`` (or a system connector
    name), applied after the SSD's parameter bindings.
    ``settings``: a :class:`MasterSettings`, or a dict of changes to the scenario's
    (field names like ``step_size`` or SSD attribute names like ``stepSize``).
    ``sink``: where rows go (see :mod:`master.results`); default a ``MemorySink``,
    then available as ``summary.results``.
    ``progress(time, stop_time)`` is called after every accepted step.

    Returns the :class:`Summary`. A failure raises a :class:`SimulationError` (or
    :class:`ScenarioError` before the run starts); the rows computed so far are in the
    sink, which is closed with the summary (``complete=False``), also found as the
    exception's ``summary`` attribute.
    """
    if not isinstance(scenario, Scenario):
        with read_scenario(scenario) as owned:
            return simulate(owned, stop_time, start_time=start_time,
                            parameter_overrides=parameter_overrides, settings=settings,
                            sink=sink, progress=progress)
    with holding_signals():
        return _simulate(scenario, stop_time, start_time, parameter_overrides, settings, sink, progress)


def _simulate(scenario: Scenario, stop_time, start_time, parameter_overrides, settings, sink, progress) -> Summary:
    settings, start, stop = settings_for_run(scenario, settings, start_time, stop_time)
    parameters, system_values = parameters_for_run(scenario, parameter_overrides)
    # an order the feedthrough forbids is refused here, with the other settings, before anything is opened
    order = step_order_for_run(scenario, settings, links_for(scenario, system_values)[0])
    sink_obj = as_sink(sink)
    summary = Summary(scenario=str(scenario.path), algorithm=settings.algorithm,
                      start_time=start, stop_time=stop, end_time=start)
    if sink is None:
        summary.results = sink_obj
    wall = _time.perf_counter()
    slaves: list[Slave] = []
    algorithm = None
    fatal: set[str] = set()  # components that answered fmi2Fatal: no further calls

    def accepted(t: float, h: float, iterations: int) -> None:
        row = recorder.row(t)
        with deferred:  # an interrupt comes before or after, so that the summary tells the rows written
            summary.accept(t, h, iterations)
            sink_obj.write(row)
            summary.rows += 1
        if progress is not None:
            progress(t, stop)

    def rejected(rej: Rejected) -> None:
        summary.rejected_steps += 1
        summary.iterations += rej.iterations

    try:
        slaves = instantiate(scenario, start, stop, parameters)
        step_links, init_links = links_for(scenario, system_values)
        initialize(slaves, Coupling(slaves, init_links), order, settings)
        coupling = Coupling(slaves, step_links)
        coupling.exchange()
        recorder = Recorder(scenario, slaves, settings.outputs, refs_for=coupling.refs_including)
        sink_obj.open(recorder.columns)
        sink_obj.write(recorder.row(start))
        summary.rows = 1
        algorithm = make_algorithm(settings, slaves, coupling, order)
        loop_start = _time.perf_counter()
        summary.initialization_time_s = loop_start - wall
        try:
            iterate_steps(algorithm, settings, start, stop, accepted, rejected)
        finally:
            summary.time_loop_s = _time.perf_counter() - loop_start
        summary.complete = True
        return summary
    except BaseException as err:
        summary.error = f"{type(err).__name__}: {err}"
        if isinstance(err, FMUError) and err.status == 4:  # fmi2Fatal
            fatal.add(err.component)
        if isinstance(err, (SimulationError, KeyboardInterrupt)):
            err.summary = summary
        raise
    finally:
        try:  # (an interrupt here must not keep the sink from being closed)
            if algorithm is not None:
                summary.replayed_steps = algorithm.replayed_steps
                algorithm.close(skip=fatal)
            terminate(slaves, fatal)
        finally:
            summary.wall_time_s = _time.perf_counter() - wall
            sink_obj.close(summary)


# --------------------------------------------------------------------------- stages

def settings_for_run(scenario: Scenario, settings, start_time, stop_time):
    """The settings of this run (scenario's + changes), checked; start and stop time."""
    if isinstance(settings, MasterSettings):
        chosen = settings
    else:
        chosen = scenario.settings.updated(settings, origin="settings argument")
    check_settings(scenario, chosen)
    start = scenario.default_experiment.start_time if start_time is None else float(start_time)
    stop = scenario.default_experiment.stop_time if stop_time is None else float(stop_time)
    if stop is None:
        raise SettingsError("no stop time: give stop_time or ssd:DefaultExperiment stopTime",
                            file=scenario.ssd_path, element="ssd:DefaultExperiment",
                            name="stopTime")
    if not stop > start:
        raise SettingsError(f"stop time {stop:g} is not after start time {start:g}", file=scenario.path,
                            element="ssd:DefaultExperiment", name="stopTime")
    chosen = chosen.resolved(start, stop)
    if chosen.algorithm == "iterated":
        for comp in scenario.components.values():
            if not comp.can_get_and_set_fmu_state:
                raise SettingsError(
                    f"algorithm 'iterated' needs fmi2GetFMUstate/fmi2SetFMUstate; component "
                    f"'{comp.name}' (FMU '{comp.source}') does not declare canGetAndSetFMUstate",
                    element="master settings", name=comp.name)
    return chosen, start, stop


def step_order_for_run(scenario: Scenario, settings: MasterSettings, links: Sequence[Link]) -> list[int]:
    """The components' indices in the order they step (Gauss–Seidel, the sweeps of ``iterated``) and
    initialization passes: ``order`` as given, else document order with every FMU of direct
    feedthrough after the sources of its inputs (:func:`master.feedthrough.step_order`).

    Gauss–Seidel needs that: a given order that steps an FMU before a source of its feedthrough,
    or components that feed each other through feedthrough, are refused naming them, as is an
    algebraic loop of feedthrough (:func:`master.feedthrough.refuse_algebraic_loops`) for an
    algorithm that does not iterate."""
    names = list(scenario.components)
    given = [names.index(n) for n in settings.order] if settings.order else list(range(len(names)))
    feedthrough = [direct_inputs(c.model_description) for c in scenario.components.values()]
    if settings.algorithm != "iterated":
        refuse_algebraic_loops(settings.algorithm, links, feedthrough, names)
    try:
        ordered = step_order(links, feedthrough, given, names)
    except ValueError as err:
        if settings.algorithm == "gauss-seidel":
            raise SettingsError(f"{err}; use algorithm=\"iterated\"", element="master settings",
                                name="order") from None
        return given
    if settings.order and settings.algorithm == "gauss-seidel":
        position = {c: k for k, c in enumerate(given)}
        for link in links:
            if (link.source is not None and position[link.source] > position[link.target]
                    and any(link.variable in inputs for inputs in feedthrough[link.target].values())):
                raise SettingsError(
                    f"order steps '{names[link.target]}' before '{names[link.source]}', which feeds "
                    f"{link.target_name} that outputs of '{names[link.target]}' depend on directly (an "
                    f"order that works: {', '.join(names[i] for i in ordered)})",
                    element="master settings", name="order")
    return given if settings.order else ordered


def parameters_for_run(scenario: Scenario, overrides: dict[str, Any] | None):
    """Per component {variable: value} from the bindings, then ``overrides``."""
    parameters = {name: {v: b.value for v, b in comp.parameters.items()}
                  for name, comp in scenario.components.items()}
    system_values = {n: b.value for n, b in scenario.system_values.items()}
    for key, value in (overrides or {}).items():
        where = "parameter_overrides"
        if key in scenario.connectors:
            conn = scenario.connectors[key]
            system_values[key] = coerce(value, conn.type or "Real", what=key, element=where)
            continue
        split = scenario.split_name(key)
        if split is None:
            raise UnknownParameterError(
                f"'{key}' is not 'component.variable' of a known component "
                f"(components: {', '.join(scenario.components)}) nor a system connector",
                element=where, name=key)
        comp, var_name = split
        var = settable_variable(comp, var_name, qualified=key, element=where)
        parameters[comp.name][var_name] = coerce(value, var.type, what=key, element=where)
    return parameters, system_values


def instantiate(scenario: Scenario, start: float, stop: float,
                parameters: dict[str, dict[str, Any]]) -> list[Slave]:
    """Load and instantiate every FMU, set up the experiment, set start values."""
    slaves = []
    copies: dict[Path, int] = {}
    try:
        for comp in scenario.components.values():
            key = comp.path.resolve()
            copies[key] = copies.get(key, -1) + 1
            slave = Slave.from_fmu(comp.name, comp.path, comp.model_description, copies[key])
            slaves.append(slave)
            slave.instantiate()
            slave.setupExperiment(startTime=start, stopTime=stop)
            slave.set(parameters[comp.name])
    except BaseException:
        terminate(slaves, set())
        raise
    return slaves


def links_for(scenario: Scenario, system_values: dict[str, Any]):
    """Connections as links: (step links: component inputs; init links: + parameters)."""
    index = {name: i for i, name in enumerate(scenario.components)}
    step, init = [], []
    for c in scenario.connections:
        if c.end_element is None:
            continue  # a system output: recorded, not fed to anything
        end = scenario.components[c.end_element].connectors[c.end_connector]
        link = Link(target=index[c.end_element], target_name=c.end, variable=c.end_connector,
                    type=end.type, factor=c.factor, offset=c.offset)
        if c.start_element is None:
            if c.start_connector not in system_values:
                continue  # an unbound system connector: the input keeps its start value
            value = system_values[c.start_connector]
            if end.type == "Real":
                value = c.factor * float(value) + c.offset
            link.constant = value
        else:
            link.source = index[c.start_element]
            link.source_variable = c.start_connector
        init.append(link)
        if end.kind == "input":
            step.append(link)
    return step, init


def initialize(slaves: Sequence[Slave], coupling: Coupling, order: Sequence[int], settings: MasterSettings) -> None:
    """Initialization mode: propagate outputs to inputs (and connected parameters) in
    Gauss–Seidel passes in ``order`` until nothing changes (at most n + 1 passes); an
    algebraic loop that these passes leave unsolved is then solved by Newton's method
    (:func:`solve_initial_loop`)."""
    coupling.write_constants()  # bound system connectors: like start values
    for slave in slaves:
        slave.enterInitializationMode()
    for _ in range(len(slaves) + 1):
        changed = False
        for i in order:
            changed |= coupling.update(i)
        if not changed:
            break
    else:
        solve_initial_loop(coupling, settings.absolute_tolerance, settings.relative_tolerance)
    for slave in slaves:
        slave.exitInitializationMode()


NEWTON_ITERATIONS = 30


def solve_initial_loop(coupling: Coupling, atol: float, rtol: float) -> None:
    """Solve u = g(u) on the Real links fed by outputs, in initialization mode.

    g writes u to the inputs and reads what the outputs then give. Gauss–Seidel
    passes diverge when the loop gain exceeds one (a soft spring in contact with
    a stiff one, say); Newton's method with a forward-difference Jacobian does
    not care. The convergence test is the iteration's: |g(u) − u| ≤ atol + rtol·|u|.
    """
    import numpy as np

    loop = [i for i, link in enumerate(coupling.links) if link.source is not None and link.type == "Real"]
    if not loop:
        return

    def residual(u):
        values = list(coupling.values)
        for k, i in enumerate(loop):
            values[i] = float(u[k])
        coupling.write(values)
        out = coupling.read()
        return np.array([out[i] for i in loop]) - u

    u = np.array([coupling.values[i] for i in loop], dtype=float)
    r = residual(u)
    for _ in range(NEWTON_ITERATIONS):
        if np.all(np.abs(r) <= atol + rtol * np.abs(u)):
            return
        jacobian = np.empty((u.size, u.size))
        for k in range(u.size):
            du = 1e-7 * max(1.0, abs(u[k]))
            probe = u.copy()
            probe[k] += du
            jacobian[:, k] = (residual(probe) - r) / du
        try:
            u = u + np.linalg.solve(jacobian, -r)
        except np.linalg.LinAlgError:
            break
        r = residual(u)
    if not np.all(np.abs(r) <= atol + rtol * np.abs(u)):
        names = ", ".join(f"{coupling.slaves[coupling.links[i].target].name}.{coupling.links[i].variable}"
                          for i in loop)
        raise SimulationError(f"the algebraic loop at initialization ({names}) was not solved: "
                              f"largest residual {np.abs(r).max():.3g}")


class Recorder:
    """The recorded variables (``component.variable``, system outputs by name).

    Variables with variability ``constant`` or ``fixed`` cannot change after
    initialization: they are read for the first row only.
    """

    FIXED = ("constant", "fixed")

    def __init__(self, scenario: Scenario, slaves: Sequence[Slave],
                 patterns: Sequence[str] | None, refs_for: Callable | None = None):
        comps = list(scenario.components)
        system_outputs = {}
        for c in scenario.connections:
            if c.end_element is None and c.start_element is not None:
                system_outputs[c.end_connector] = (comps.index(c.start_element),
                                                   c.start_connector, c.factor, c.offset)
        candidates = [(f"{name}.{v.name}", i, v.name, 1.0, 0.0, v.type)
                      for i, name in enumerate(comps)
                      for v in scenario.components[name].model_description.modelVariables]
        candidates += [(n, *spec, scenario.connectors[n].type) for n, spec in system_outputs.items()]
        if patterns is None:
            outputs = set(scenario.output_names()) | set(system_outputs)
            chosen = [c for c in candidates if c[0] in outputs]
        else:
            chosen, seen = [], set()
            for pattern in patterns:
                for cand in candidates:
                    if cand[0] not in seen and fnmatchcase(cand[0], pattern):
                        chosen.append(cand)
                        seen.add(cand[0])
        self.columns = ["time"] + [c[0] for c in chosen]
        self._slaves = slaves
        # per slave: (names read at every row, names read once)
        per_slave: dict[int, tuple[list[str], list[str]]] = {}
        for _name, i, var, *_ in chosen:
            fixed = slaves[i].variables[var].variability in self.FIXED
            names = per_slave.setdefault(i, ([], []))[fixed]
            if var not in names:
                names.append(var)
        # the varying ones with refs_for(slave, names) (what the coupling reads anyway, see
        # Coupling.refs_including), so that a row costs no fmi2Get call of its own
        refs_for = refs_for or (lambda i, names: slaves[i].refs(names))
        self._refs = {i: refs_for(i, varying) for i, (varying, _fixed) in per_slave.items() if varying}
        self._reads = [(slaves[i], refs) for i, refs in self._refs.items()]  # what a row reads, in order
        self._fixed_refs = {i: slaves[i].refs(fixed) for i, (_varying, fixed) in per_slave.items() if fixed}
        self._fixed_values: list | None = None
        # a row is [t] + the values read of each slave + the fixed ones, picked in column order
        offset, start = 1, {}
        for key, refs in [((i, False), r) for i, r in self._refs.items()] + \
                         [((i, True), r) for i, r in self._fixed_refs.items()]:
            start[key] = offset
            offset += len(refs)
        picks, self._transforms = [0], []
        for column, (_name, i, var, factor, offset_, type_) in enumerate(chosen, start=1):
            varying, _fixed = per_slave[i]
            refs, fixed = (self._refs[i], False) if var in varying else (self._fixed_refs[i], True)
            picks.append(start[(i, fixed)] + refs.names.index(var))
            if type_ == "Real" and (factor != 1.0 or offset_ != 0.0):
                self._transforms.append((column, factor, offset_))
        self._pick = itemgetter(*picks) if len(picks) > 1 else (lambda flat: (flat[0],))

    def row(self, t: float) -> tuple:
        if self._fixed_values is None:
            self._fixed_values = [v for i, refs in self._fixed_refs.items()
                                  for v in self._slaves[i].getValues(refs)]
        flat = [t]
        for slave, refs in self._reads:
            flat += slave.getValues(refs)
        flat += self._fixed_values
        out = self._pick(flat)
        if self._transforms:
            out = list(out)
            for column, factor, offset in self._transforms:
                out[column] = factor * out[column] + offset
            out = tuple(out)
        return out


def make_algorithm(settings: MasterSettings, slaves: Sequence[Slave], coupling: Coupling,
                   order: Sequence[int]):
    rollback = all(s.canGetAndSetFMUstate for s in slaves)
    cls = ALGORITHMS[settings.algorithm]
    if settings.algorithm == "iterated":
        checked = None
        if settings.convergence_variables is not None:
            wanted = set(settings.convergence_variables)
            checked = [i for i, link in enumerate(coupling.links) if link.target_name in wanted]
        return cls(slaves, coupling, settings, rollback=rollback, order=order, checked=checked)
    return cls(slaves, coupling, settings, rollback=rollback, order=order)


def iterate_steps(algorithm, settings: MasterSettings, start: float, stop: float,
                  accepted: Callable[[float, float, int], None],
                  rejected: Callable[[Rejected], None]) -> None:
    """Step from ``start`` to ``stop`` with step-size control.

    A rejected step is retried with half the step (not below ``min_step_size``); after
    an accepted step the step grows by ``step_growth`` up to ``max_step_size``. A step
    rejected at the minimum step size ends the run with :class:`StepSizeError`.

    A communication point that lies on the grid start + n·step_size is computed as
    that product, not as a running sum of steps (which drifts: 1.0000000000000007).
    """
    h = settings.step_size
    hmin, hmax, growth = settings.min_step_size, settings.max_step_size, settings.step_growth
    grid = settings.step_size
    t = start
    while t < stop:
        h_try = min(h, stop - t)
        last = stop - (t + h_try) <= 1e-6 * h_try  # absorb round-off slivers at the end
        if last:
            h_try = stop - t
        try:
            iterations = algorithm.step(t, h_try)
        except Rejected as rej:
            rejected(rej)
            if h_try <= hmin * (1 + 1e-9):
                raise StepSizeError(
                    f"the step at t={t:.9g} could not be taken even at the minimum step size "
                    f"{hmin:.6g}: {rej.reason}", component=rej.component, time=t) from rej.error
            h = max(h_try / 2, hmin)
            continue
        if last:
            t = stop
        else:
            t += h_try
            n = round((t - start) / grid)
            if abs(t - (start + n * grid)) <= 1e-9 * grid:
                t = start + n * grid
        accepted(t, h_try, iterations)
        h = min(h * growth, hmax)


def terminate(slaves: Sequence[Slave], fatal: set[str]) -> None:
    """fmi2Terminate and fmi2FreeInstance for every instance.

    After fmi2Fatal the standard allows no further call to any instance of that FMU
    (its library): those instances are left alone (and leaked). Calling
    fmi2FreeInstance on a pythonfmu instance that reported fmi2Fatal corrupts the
    interpreter (a crash in the next garbage collection, seen here).
    """
    dead = {s.unzip_directory for s in slaves if s.name in fatal}
    for folder in dead:
        discard_cached(folder)
    for slave in slaves:
        if slave.unzip_directory in dead:
            continue
        try:
            slave.terminate()
        except FMUError:
            pass
        try:
            slave.freeInstance()
        except Exception:  # pragma: no cover - nothing more to do for this instance
            pass
    if slaves:
        release_freed_memory()


def _malloc_trim():
    libc = ctypes.util.find_library("c")
    function = getattr(ctypes.CDLL(libc), "malloc_trim", None) if libc else None
    if function is not None:
        function.argtypes = [ctypes.c_size_t]
    return function


_MALLOC_TRIM = _malloc_trim()


def release_freed_memory() -> None:
    """Reclaim what the freed instances held, now rather than at some later full collection.

    A pythonfmu slave is a reference cycle (its variables' getters and setters close over
    the slave), so a freed instance, and all it holds (the catenary: its model's matrices,
    about 5 MB), waits for the garbage collector's rare full collection: a process running
    runs one after another grew by 5 MB per run, measured up to +390 MB over 100 EN 50318
    runs, before a collection gave it back. Then glibc's malloc_trim gives the freed heap
    back to the system (elsewhere than glibc: nothing to do).
    """
    gc.collect()
    if _MALLOC_TRIM is not None:
        _MALLOC_TRIM(0)

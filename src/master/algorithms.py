"""Co-simulation algorithms: how one communication step [t, t+h] is taken.

- :class:`Jacobi`: every FMU steps from the inputs of the previous exchange, then all
  outputs are exchanged.
- :class:`GaussSeidel`: the FMUs step one after the other in the given order; each
  gets the freshest outputs (those of FMUs already stepped to t+h) just before it steps.
- :class:`Iterated`: fixed-point (block Jacobi) iteration at frozen time: save every
  FMU's state, step all, exchange, restore and redo until the coupling inputs agree
  between two iterations, with constant under-relaxation or Aitken's Δ² (vector form,
  Irons–Tuck / Küttler & Wall 2008).

The master holds inputs constant over a step (FMI 2.0 without input derivatives).

An attempt that must be undone (an FMU answers fmi2Discard or fmi2Error, gives NaN or
±Inf for a coupling output, or the iteration does not converge) rolls every FMU back to the step start with
``fmi2SetFMUstate`` (from the last checkpoint, replaying the steps since, see
:class:`Algorithm`) and raises :class:`Rejected`; the caller (``simulation``)
chooses a smaller step. A fmi2Fatal, or any failure when the FMUs cannot roll
back, raises :class:`~master.errors.FMUError`.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from math import isfinite
from operator import itemgetter, mul
from typing import Any, Collection, Sequence

from .errors import FMUError, NonFiniteValueError, SimulationError
from .feedthrough import direct_inputs, link_dependencies, refuse_algebraic_loops, stages
from .fmi2 import Slave


@dataclass
class Link:
    """A coupling: the value of a source fed into one component input (or parameter)."""
    target: int                    # index of the slave that receives
    target_name: str               # 'component.variable'
    variable: str                  # the variable of the target
    type: str
    source: int | None = None      # index of the slave that provides (None: a constant)
    source_variable: str | None = None
    constant: Any = None
    factor: float = 1.0
    offset: float = 0.0


class Coupling:
    """The exchange of coupling variables for a set of links.

    ``values[i]`` is what was last written to the input of ``links[i]``. A target
    whose inputs would not change is not written again, unless :meth:`invalidate`
    said that its inputs may differ from ``values`` (after ``fmi2SetFMUstate``).

    Outputs of direct feedthrough (:mod:`master.feedthrough`, read from each FMU's model
    description) make the exchange go in stages: a link is read once the inputs its
    source's output depends on are written (the links of an algebraic loop, which only an
    iteration solves, in one stage).
    """

    def __init__(self, slaves: Sequence[Slave], links: Sequence[Link]):
        self.slaves = list(slaves)
        self.links = list(links)
        self.values: list = [link.constant for link in self.links]
        # sources: slave -> (refs, [(link index, position in refs)], the Real links' indices (checked to
        # be finite), [(link index, factor, offset)] of the Real links with a factor or offset)
        self._sources: dict[int, tuple[Any, list[tuple[int, int]], list[int], list[tuple[int, float, float]]]] = {}
        names_of: dict[int, list[str]] = {}
        for i, link in enumerate(self.links):
            if link.source is None:
                continue
            names = names_of.setdefault(link.source, [])
            if link.source_variable not in names:
                names.append(link.source_variable)
        for s, names in names_of.items():
            fed = [i for i, link in enumerate(self.links) if link.source == s]
            self._sources[s] = (self.slaves[s].refs(names),
                                [(i, names.index(self.links[i].source_variable)) for i in fed],
                                [i for i in fed if self.links[i].type == "Real"],
                                [(i, self.links[i].factor, self.links[i].offset) for i in fed
                                 if self.links[i].type == "Real"
                                 and (self.links[i].factor != 1.0 or self.links[i].offset != 0.0)])
        # targets: slave -> (refs, [link indices], its links' entries of a value list as a tuple)
        self._targets: dict[int, tuple[Any, list[int], Any]] = {}
        for t in sorted({link.target for link in self.links}):
            idx = [i for i, link in enumerate(self.links) if link.target == t]
            pick = itemgetter(*idx) if len(idx) > 1 else (lambda values, i=idx[0]: (values[i],))
            self._targets[t] = (self.slaves[t].refs([self.links[i].variable for i in idx]), idx, pick)
        self._feeds = {t: sorted({self.links[i].source for i in idx} - {None})
                       for t, (_r, idx, _p) in self._targets.items()}
        self._unknown = set(self._targets)  # targets whose inputs may differ from ``values``
        self.feedthrough = [direct_inputs(slave.model_description) for slave in self.slaves]
        graph = link_dependencies(self.links, self.feedthrough)
        # the links fed by outputs that change in doStep only
        self.stepped = [i for i, link in enumerate(self.links) if link.source is not None
                        and link.source_variable not in self.feedthrough[link.source]]
        # the exchange's stages: (the sources to read, the targets to write); one stage without feedthrough
        self._stages = [(sorted({self.links[i].source for i in stage} - {None}),
                         sorted({self.links[i].target for i in stage}))
                        for stage in stages(self.links, graph)]

    def refs_including(self, slave: int, names: Sequence[str]):
        """Refs of ``slave`` that hold ``names``: for a source, its coupling refs extended by
        them, so that one fmi2Get call serves both the coupling and whoever asked."""
        if slave not in self._sources:
            return self.slaves[slave].refs(names)
        refs, *rest = self._sources[slave]
        missing = [n for n in names if n not in refs.names]
        if missing:
            refs = self.slaves[slave].refs(refs.names + missing)
            self._sources[slave] = (refs, *rest)
        return refs

    def accept(self, values: Sequence) -> None:
        """Take ``values`` as the coupling values without setting them yet: they reach the
        FMUs with the next write (the inputs of the next step), which then sets them."""
        current = self.values
        for t, (_refs, _idx, pick) in self._targets.items():
            if pick(values) != pick(current):
                self._unknown.add(t)
        self.values = list(values)

    def read(self, sources: Sequence[int] | None = None, others: Sequence | None = None) -> list:
        """Candidate input values from the current outputs of ``sources`` (all); the other
        links take ``others`` (default: the values last written). A Real output that is NaN
        or ±Inf raises :class:`NonFiniteValueError` (NaN would even pass the convergence test)."""
        out = list(self.values if others is None else others)
        for s in (self._sources if sources is None else sources):
            refs, pairs, real, transforms = self._sources[s]
            current = self.slaves[s].getValues(refs)
            for i, pos in pairs:
                out[i] = current[pos]
            for i in real:
                if not isfinite(out[i]):
                    slave = self.slaves[s]
                    raise NonFiniteValueError(slave.name, self.links[i].source_variable, out[i], slave.time)
            for i, factor, offset in transforms:
                out[i] = factor * out[i] + offset
        return out

    def write(self, values: Sequence, targets: Sequence[int] | None = None) -> None:
        """Set the inputs of ``targets`` (all) to ``values`` (indexed like ``links``)."""
        current, by_target, unknown = self.values, self._targets, self._unknown
        for t in (by_target if targets is None else targets):
            entry = by_target.get(t)
            if entry is None:
                continue
            refs, idx, pick = entry
            chosen = pick(values)
            if t not in unknown and chosen == pick(current):
                continue
            self.slaves[t].setValues(refs, chosen)
            unknown.discard(t)
            for i, v in zip(idx, chosen):
                current[i] = v

    def invalidate(self) -> None:
        """The FMUs' inputs may no longer be ``values`` (a state was restored): write all next time."""
        self._unknown = set(self._targets)

    def write_constants(self) -> None:
        """Set the inputs fed by constants (bound system connectors)."""
        for t, (_refs, idx, _pick) in self._targets.items():
            const = [i for i in idx if self.links[i].source is None]
            if const:
                refs = self.slaves[t].refs([self.links[i].variable for i in const])
                self.slaves[t].setValues(refs, [self.values[i] for i in const])

    def exchange(self) -> None:
        """Read every source, write every input; with direct feedthrough stage by stage, so that an
        output of feedthrough is read after the inputs it depends on are written."""
        if len(self._stages) <= 1:
            self.write(self.read())
            return
        # A target of an early stage may also have inputs of later stages: they start from the
        # sources' current outputs (never unset), and are written again once their stage is read.
        values = self.read()
        for k, (sources, targets) in enumerate(self._stages):
            if k:
                values = self.read(sources, values)
            self.write(values, targets)

    def update(self, target: int) -> bool:
        """Set the inputs of one slave from the freshest outputs; True if a value changed."""
        if target not in self._targets:
            return False
        values = self.read(self._feeds[target])
        _refs, idx, _pick = self._targets[target]
        changed = any(values[i] != self.values[i] for i in idx)
        if changed:
            self.write(values, [target])
        return changed


def lagrange_weights(times: Sequence[float], target: float) -> list[float]:
    """Weights w_j with p(target) = Σ w_j p(times[j]) for every polynomial p of degree < len(times).

    >>> w = lagrange_weights([0.0, 0.001, 0.0025, 0.004], 0.005)   # uneven steps
    >>> cubic = lambda t: 2 - 3 * t + 40 * t ** 2 + 7e3 * t ** 3
    >>> abs(sum(wj * cubic(tj) for wj, tj in zip(w, [0.0, 0.001, 0.0025, 0.004])) - cubic(0.005)) < 1e-12
    True
    >>> [round(x, 12) for x in lagrange_weights([1.0, 2.0, 3.0], 4.0)]   # even steps: EVEN_STEP_WEIGHTS
    [1.0, -3.0, 3.0]
    >>> all(lagrange_weights([0.0, 1.0, 2.0, 3.0][-n:], 4.0) == list(EVEN_STEP_WEIGHTS[n]) for n in (2, 3, 4))
    True
    """
    weights = []
    for j, tj in enumerate(times):
        w = 1.0
        for m, tm in enumerate(times):
            if m != j:
                w *= (target - tm) / (tj - tm)
        weights.append(w)
    return weights


# lagrange_weights for evenly spaced points, by their number (oldest first): binomial coefficients
EVEN_STEP_WEIGHTS = {2: (-1.0, 2.0), 3: (1.0, -3.0, 3.0), 4: (-1.0, 4.0, -6.0, 4.0)}


class Rejected(Exception):
    """A step attempt was undone (the FMUs are back at the step start)."""

    def __init__(self, reason: str, *, component: str | None = None,
                 error: Exception | None = None, iterations: int = 1):
        super().__init__(reason)
        self.reason = reason
        self.component = component
        self.error = error
        self.iterations = iterations


class Algorithm:
    """Common part: FMU states saved as checkpoints, roll back on a recoverable failure.

    With rollback, the FMUs' states are saved (``fmi2GetFMUstate``) at the start of a step
    every ``checkpoint_interval`` steps (1: at every step). Undoing a step restores the
    last checkpoint and, if it lies further back, *replays* the accepted steps since with
    the inputs they were taken with (:meth:`rewind`), which brings deterministic FMUs back
    to the step start bit for bit; the replayed coupling outputs are checked against those
    accepted, so an FMU that does not continue identically from a restored state stops
    the run with a message instead of changing the results. After a step that was undone
    the next step saves again (iterating steps come in runs). Where the iteration
    converges at once, a step is rarely undone, and most steps skip two FMI calls per FMU.
    """

    name = "?"

    def __init__(self, slaves: Sequence[Slave], coupling: Coupling, settings, *,
                 rollback: bool, order: Sequence[int] | None = None):
        self.slaves = list(slaves)
        self.coupling = coupling
        self.settings = settings
        self.rollback = rollback
        self.order = list(order) if order is not None else list(range(len(self.slaves)))
        # fmi2DoStep's flag: True only when no fmi2SetFMUstate can follow
        self.no_set_prior = not rollback
        self.checkpoint_interval = settings.checkpoint_interval
        self._checkpoint: list | None = None    # the FMUs' states at _checkpoint_time
        self._checkpoint_time: float | None = None
        self._replay: list[tuple[float, float, list]] = []  # accepted steps since: (t, h, inputs used)
        self._start_values: list | None = None  # the coupling values at the start of the step under way
        self._undone = False                    # rewound during the last step
        self.replayed_steps = 0

    def step(self, t: float, h: float) -> int:
        """Take the step [t, t+h]; return the iterations it took, or raise Rejected."""
        if not self.rollback:
            return self.attempt(t, h)[0]
        # a new checkpoint every checkpoint_interval steps, and after a step that had to be undone
        # (the next one is likely to be undone too, and should not replay it)
        if self._checkpoint is None or (self._replay and (self._undone or
                                                          len(self._replay) >= self.checkpoint_interval)):
            self.save(t)
        self._undone = False
        inputs = list(self.coupling.values)
        self._start_values = inputs
        try:
            iterations, used = self.attempt(t, h)
        except Rejected:
            self.rewind(t, inputs)
            raise
        except NonFiniteValueError as err:
            self.rewind(t, inputs)
            raise Rejected(f"{err} (h={h:.6g})", component=err.component, error=err) from None
        except FMUError as err:
            if not err.recoverable:
                if err.status == 4:  # fmi2Fatal: no more calls to it
                    self.close(skip={err.component})
                raise
            self.rewind(t, inputs)
            note = ("; the FMU also reports fmi2Terminated"
                    if getattr(err, "terminated", False) else "")
            raise Rejected(f"{err} (h={h:.6g}){note}", component=err.component,
                           error=err) from None
        self._replay.append((t, h, used))
        return iterations

    def attempt(self, t: float, h: float) -> tuple[int, list]:  # pragma: no cover - abstract
        """Take the step once (or iterate it): (iterations, the inputs of the accepted sweep)."""
        raise NotImplementedError

    def save(self, t: float) -> None:
        """Checkpoint: every FMU's state at ``t``, the start of the next step (frees the last one)."""
        old = self._checkpoint
        self._checkpoint = [s.getFMUstate() for s in self.slaves]
        self._checkpoint_time = t
        self._replay = []
        if old is not None:
            self._free(old)

    def rewind(self, t: float, inputs: Sequence | None = None) -> None:
        """Set every FMU back to the start of the step at ``t``; with ``inputs``, also the
        coupling inputs. A checkpoint further back is restored and the steps since replayed
        (their outputs checked), and becomes a checkpoint at ``t``."""
        self._undone = True
        for slave, state in zip(self.slaves, self._checkpoint):
            slave.setFMUstate(state, time=self._checkpoint_time)
        self.coupling.invalidate()
        if self._replay:
            for ts, hs, used in self._replay:
                for i in self.order:
                    self.coupling.write(used, [i])
                    self.slaves[i].doStep(ts, hs, False)
            self.replayed_steps += len(self._replay)
            self._check_replay(t)
            self.save(t)
        if inputs is not None:
            self.coupling.write(inputs)

    def _check_replay(self, t: float) -> None:
        expected = self._start_values
        replayed = self.coupling.read()
        # (an output of direct feedthrough follows the inputs of the last step replayed, not yet
        # those of the step start: the outputs it depends on are compared instead)
        differ = [i for i in self.coupling.stepped if replayed[i] != expected[i]]
        if differ:
            i = differ[0]
            link = self.coupling.links[i]
            source = self.slaves[link.source]
            raise SimulationError(
                f"component '{source.name}' is not deterministic: replaying its steps from the state saved "
                f"at t={self._checkpoint_time:.9g} gave {link.source_variable} = {replayed[i]!r} at "
                f"t={t:.9g} instead of {expected[i]!r}; run with checkpointInterval=\"1\"",
                component=source.name, time=t)

    def close(self, skip: Collection[str] = ()) -> None:
        """Free the checkpoint (at the end of the run; ``skip``: components that answered fmi2Fatal)."""
        if self._checkpoint is not None:
            self._free(self._checkpoint, skip)
            self._checkpoint = None

    def _free(self, states, skip: Collection[str] = ()) -> None:
        for slave, state in zip(self.slaves, states):
            if slave.name in skip:
                continue
            try:
                slave.freeFMUstate(state)
            except FMUError:  # the instance may be unusable already; nothing to free then
                pass

    def do_steps(self, t: float, h: float, which: Sequence[int]) -> None:
        for i in which:
            self.slaves[i].doStep(t, h, self.no_set_prior)


class Jacobi(Algorithm):
    """All FMUs step from the same inputs (those of the previous exchange); the exchange after the
    step is staged by direct feedthrough (:meth:`Coupling.exchange`). An algebraic loop of
    feedthrough is refused."""

    name = "jacobi"

    def __init__(self, slaves, coupling, settings, *, rollback, order=None):
        refuse_algebraic_loops(self.name, coupling.links, coupling.feedthrough, [s.name for s in slaves])
        super().__init__(slaves, coupling, settings, rollback=rollback, order=order)

    def attempt(self, t, h):
        used = list(self.coupling.values)
        self.do_steps(t, h, self.order)
        self.coupling.exchange()
        return 1, used


class GaussSeidel(Algorithm):
    """FMUs step in ``order``; each first takes the freshest outputs. ``order`` must step an FMU
    with direct feedthrough after the sources of its inputs (``simulation`` chooses such an order,
    :func:`master.feedthrough.step_order`); an algebraic loop of feedthrough is refused."""

    name = "gauss-seidel"

    def __init__(self, slaves, coupling, settings, *, rollback, order=None):
        refuse_algebraic_loops(self.name, coupling.links, coupling.feedthrough, [s.name for s in slaves])
        super().__init__(slaves, coupling, settings, rollback=rollback, order=order)

    def attempt(self, t, h):
        for i in self.order:
            self.coupling.update(i)
            self.slaves[i].doStep(t, h, self.no_set_prior)
        used = list(self.coupling.values)
        self.coupling.exchange()
        return 1, used


class Iterated(Algorithm):
    """Fixed-point iteration of the coupling inputs at frozen time.

    Iteration k: restore the step-start states (k > 1), step every FMU over [t, t+h]
    with inputs u_k, read ũ_k (the inputs that the outputs at t+h imply) and the
    residual r_k = ũ_k − u_k. With ``sweep="jacobi"`` every FMU steps with u_k; with
    ``sweep="gauss-seidel"`` the FMUs step in ``order`` and an input fed by an FMU that
    already stepped in this iteration takes its fresh value (its residual is then 0):
    only the *torn* inputs (fed by the FMU itself or by one later in the order) carry
    the iteration. u_1: the values of the last exchange, except that with
    ``extrapolation`` = p > 0 the iterated Real inputs (torn, or all for the Jacobi
    sweep) start from the polynomial of degree p through their accepted values at
    the last p + 1 communication points, evaluated at t + h: a smooth input then
    needs fewer iterations, often one.

    Converged when, for every checked input i, |r_k,i| <= atol + rtol·|ũ_k,i| (other
    types: equality): the step is accepted with the states computed from u_k, and ũ_k
    become the coupling values (set as inputs with the next step's inputs).
    Otherwise, on the relaxed inputs (checked, Real, and torn for
    the Gauss–Seidel sweep) u_{k+1} = u_k + ω_k r_k, the others take ũ_k; constant
    ω_k = relaxation_factor, or Aitken's Δ² in vector form (Irons–Tuck, Küttler & Wall 2008)
    ω_k = −ω_{k−1} · r_{k−1}·(r_k − r_{k−1}) / |r_k − r_{k−1}|², ω_1 = relaxation_factor.
    """

    name = "iterated"

    def __init__(self, slaves, coupling, settings, *, rollback, order=None,
                 checked: Sequence[int] | None = None):
        if not rollback:
            raise ValueError("the iterated algorithm needs fmi2GetFMUstate/fmi2SetFMUstate")
        super().__init__(slaves, coupling, settings, rollback=rollback, order=order)
        links = coupling.links
        self.checked = list(range(len(links))) if checked is None else list(checked)
        self.gauss_seidel = settings.sweep == "gauss-seidel"
        position = {slave: p for p, slave in enumerate(self.order)}
        torn = {i for i, link in enumerate(links)
                if link.source is not None and position[link.source] >= position[link.target]}
        self.relaxed = [i for i in self.checked if links[i].type == "Real"
                        and (i in torn or not self.gauss_seidel)]
        self._checked_real = [i for i in self.checked if links[i].type == "Real"]
        self._checked_other = [i for i in self.checked if links[i].type != "Real"]
        self.extrapolated = [i for i, link in enumerate(links) if link.type == "Real"
                             and link.source is not None and (i in torn or not self.gauss_seidel)]
        # the history: the last accepted communication points, the extrapolated inputs' values there
        points = settings.extrapolation + 1
        self.history_times: deque[float] = deque(maxlen=points)
        self.history_values = [deque(maxlen=points) for _ in self.extrapolated]  # per extrapolated input
        self.spacings: deque[float] = deque(maxlen=points - 1)  # between the points of history_times
        # the Gauss–Seidel sweep's plan: per slave in order, (its index as a list of targets, the Slave,
        # its fresh links, their sources: stepped before it)
        self._sweep_plan = []
        for slave in self.order:
            idx = [i for i, link in enumerate(links) if link.target == slave
                   and link.source is not None and i not in torn]
            self._sweep_plan.append(([slave], self.slaves[slave], idx, sorted({links[i].source for i in idx})))
        # what to read after a sweep: every source (Jacobi sweep), or those of the torn inputs
        # (the fresh ones were read after their source stepped, and nothing has stepped since)
        self._sources_after_sweep = (sorted({links[i].source for i in torn}) if self.gauss_seidel
                                     else None)
        self.aitken = settings.relaxation == "aitken"

    def sweep(self, t, h, u) -> list:
        """Step every FMU once from inputs ``u``; return the inputs actually used."""
        coupling = self.coupling
        if not self.gauss_seidel:
            coupling.write(u)
            self.do_steps(t, h, self.order)
            return u
        used = list(u)
        no_set_prior = self.no_set_prior
        for target, slave, fresh_links, fresh_sources in self._sweep_plan:
            if fresh_links:
                fresh = coupling.read(fresh_sources)
                for i in fresh_links:
                    used[i] = fresh[i]
            coupling.write(used, target)
            slave.doStep(t, h, no_set_prior)
        return used

    def extrapolate(self, u: list, t: float, target: float) -> None:
        """Set the extrapolated entries of ``u`` (the inputs at ``t``) to their Lagrange
        extrapolation at ``target`` through the accepted values at the points in the history."""
        times, spacings = self.history_times, self.spacings
        # the first step, or the run was not stepped from here (the caller may have rounded t + h
        # to its grid: that is the same point)
        if not times or abs(times[-1] - t) > 1e-9 * (target - t):
            times.clear()
            spacings.clear()
            for column in self.history_values:
                column.clear()
            self.remember(t, u, None)
        if len(times) == 1:
            return
        step = target - t
        if max(spacings) - step <= 1e-9 * step and step - min(spacings) <= 1e-9 * step:
            weights = EVEN_STEP_WEIGHTS[len(times)]
        else:
            weights = lagrange_weights(list(times), target)
        for i, column in zip(self.extrapolated, self.history_values):
            u[i] = sum(map(mul, weights, column))

    def remember(self, t: float, y: Sequence, h: float | None) -> None:
        """Add the accepted values ``y`` at ``t`` (reached by a step ``h``) to the history."""
        self.history_times.append(t)
        if h is not None:
            self.spacings.append(h)
        for i, column in zip(self.extrapolated, self.history_values):
            column.append(y[i])

    def converged(self, u: Sequence, y: Sequence) -> bool:
        """The convergence test on the checked inputs (see the class docstring)."""
        atol, rtol = self.settings.absolute_tolerance, self.settings.relative_tolerance
        for i in self._checked_real:
            if abs(y[i] - u[i]) > atol + rtol * abs(y[i]):
                return False
        for i in self._checked_other:
            if y[i] != u[i]:
                return False
        return True

    def worst(self, u: Sequence, y: Sequence) -> tuple[str | None, str]:
        """The checked input furthest from converging, and how far (for the rejection's message)."""
        atol, rtol = self.settings.absolute_tolerance, self.settings.relative_tolerance
        links = self.coupling.links
        worst_ratio, name, detail = -1.0, None, ""
        for i in self._checked_real:
            delta, bound = abs(y[i] - u[i]), atol + rtol * abs(y[i])
            ratio = delta / bound if bound > 0 else (float("inf") if delta > 0 else 0.0)
            if ratio > worst_ratio:
                worst_ratio, name = ratio, links[i].target_name
                detail = f"'{name}' changed by {delta:.3g} > tolerance {bound:.3g}"
        for i in self._checked_other:
            if y[i] != u[i] and worst_ratio < float("inf"):
                worst_ratio, name = float("inf"), links[i].target_name
                detail = f"'{name}' changed from {u[i]!r} to {y[i]!r}"
        return name, detail

    def attempt(self, t, h):
        s = self.settings
        u = list(self.coupling.values)
        if s.extrapolation and self.extrapolated:
            self.extrapolate(u, t, t + h)
        omega = s.relaxation_factor
        r_prev = None
        for k in range(1, s.max_iterations + 1):
            if k > 1:
                self.rewind(t)
            u = self.sweep(t, h, u)
            y = self.coupling.read(self._sources_after_sweep, u)
            if self.converged(u, y):
                self.coupling.accept(y)
                if s.extrapolation:
                    self.remember(t + h, y, h)
                return k, u
            if k == s.max_iterations:
                break
            r = [y[i] - u[i] for i in self.relaxed]
            if self.aitken and r_prev is not None:
                dr = [a - b for a, b in zip(r, r_prev)]
                den = sum(d * d for d in dr)
                if den > 0.0:
                    omega = -omega * sum(a * d for a, d in zip(r_prev, dr)) / den
                if not math.isfinite(omega):
                    omega = s.relaxation_factor
            r_prev = r
            u_next = list(y)
            for j, i in enumerate(self.relaxed):
                u_next[i] = u[i] + omega * r[j]
            u = u_next
        name, detail = self.worst(u, y)
        raise Rejected(f"no convergence within {s.max_iterations} iterations at t={t:.9g}, "
                       f"h={h:.6g}: {detail}", component=name.split(".")[0] if name else None,
                       iterations=s.max_iterations)


ALGORITHMS = {"jacobi": Jacobi, "gauss-seidel": GaussSeidel, "iterated": Iterated}

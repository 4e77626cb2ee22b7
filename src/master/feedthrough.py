"""Direct feedthrough between components: which coupling values depend on which at one instant.

An FMU output with direct feedthrough (its ``ModelStructure/Outputs/Unknown`` names inputs in
``dependencies``) changes as soon as one of those inputs is set, with no ``fmi2DoStep``. A
link i (output ``s.y`` → an input) then depends on every link j that feeds an input of ``s``
that ``y`` depends on: j's value must be set before i's is read. These dependencies decide

- the exchange (:meth:`Exchange order <master.algorithms.Coupling.exchange>`): links read
  and written in *stages*, each after the ones it depends on;
- the order the FMUs step in with Gauss–Seidel: an FMU after the sources of the inputs its
  outputs feed through (:func:`step_order`);
- the algebraic loops (links that depend on themselves through feedthrough only): no
  exchange order resolves them, only an iteration (initialization's Newton solve, the
  ``iterated`` algorithm).

An Output with no ``dependencies`` attribute may, by FMI 2.0, depend on every input. It is
taken here as having no direct feedthrough: pythonfmu writes no attribute for any output,
and most co-simulation FMUs step their outputs in ``fmi2DoStep`` only; an FMU that feeds
through must say so (the pantocat FMUs do).

>>> from master.algorithms import Link
>>> links = [Link(target=1, target_name="G.u", variable="u", type="Real", source=0, source_variable="x"),
...          Link(target=0, target_name="L.target", variable="target", type="Real", source=1,
...               source_variable="y")]
>>> feedthrough = [{}, {"y": frozenset({"u"})}]      # L: none; G: y depends on u
>>> link_dependencies(links, feedthrough)            # link 1 (G.y -> L) after link 0 (L.x -> G.u)
[set(), {0}]
>>> stages(links, link_dependencies(links, feedthrough))
[[0], [1]]
>>> step_order(links, feedthrough, [1, 0], ["L", "G"])  # G after L, whatever was asked
[0, 1]
"""
from __future__ import annotations

from typing import Mapping, Sequence

from .errors import SettingsError

Feedthrough = Mapping[str, frozenset]  # output name -> the inputs it depends on directly


def direct_inputs(model_description) -> dict[str, frozenset]:
    """The outputs of an FMU (fmpy's model description) that feed through: {output: its inputs}."""
    out = {}
    for unknown in model_description.outputs:
        names = frozenset(v.name for v in (unknown.dependencies or ()) if v.causality == "input")
        if names:
            out[unknown.variable.name] = names
    return out


def link_dependencies(links: Sequence, feedthrough: Sequence[Feedthrough]) -> list[set[int]]:
    """For each link, the links whose value its value depends on at the same instant."""
    feeding: dict[tuple[int, str], list[int]] = {}
    for j, link in enumerate(links):
        feeding.setdefault((link.target, link.variable), []).append(j)
    out = []
    for link in links:
        depends: set[int] = set()
        if link.source is not None:
            for name in feedthrough[link.source].get(link.source_variable, ()):
                depends.update(feeding.get((link.source, name), ()))
        out.append(depends)
    return out


def _strongly_connected(graph: Sequence[set[int]]) -> list[list[int]]:
    """Tarjan's components of ``graph`` (node -> the nodes it depends on), dependencies first."""
    index: dict[int, int] = {}
    low: dict[int, int] = {}
    on_stack: set[int] = set()
    stack: list[int] = []
    out: list[list[int]] = []

    def visit(node: int) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for other in sorted(graph[node]):
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in on_stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            out.append(sorted(component))

    for node in range(len(graph)):
        if node not in index:
            visit(node)
    return out


def algebraic_loops(graph: Sequence[set[int]]) -> list[list[int]]:
    """The sets of links that depend on themselves through direct feedthrough only."""
    return [c for c in _strongly_connected(graph) if len(c) > 1 or c[0] in graph[c[0]]]


def refuse_algebraic_loops(algorithm: str, links: Sequence, feedthrough: Sequence[Feedthrough],
                           names: Sequence[str]) -> None:
    """``SettingsError`` naming the first algebraic loop of direct feedthrough, if there is one: an
    algorithm that does not iterate (``algorithm``) cannot solve it."""
    loops = algebraic_loops(link_dependencies(links, feedthrough))
    if loops:
        chain = ", ".join(f"{names[links[i].source]}.{links[i].source_variable} -> {links[i].target_name}"
                          for i in loops[0])
        raise SettingsError(f"the algorithm '{algorithm}' cannot solve the algebraic loop of direct "
                            f"feedthrough {chain} (each value depends on itself at the same instant); "
                            f"use algorithm=\"iterated\"", element="master settings", name="algorithm")


def stages(links: Sequence, graph: Sequence[set[int]]) -> list[list[int]]:
    """The links in exchange stages: each stage's links depend only on earlier stages' (the
    links of an algebraic loop share a stage, after what the loop depends on)."""
    level: dict[int, int] = {}
    for component in _strongly_connected(graph):
        members = set(component)
        below = [level[j] for i in component for j in graph[i] if j not in members]
        for i in component:
            level[i] = 1 + max(below) if below else 0
    out: list[list[int]] = [[] for _ in range(1 + max(level.values(), default=-1))]
    for i in range(len(links)):
        out[level[i]].append(i)
    return out


def step_order(links: Sequence, feedthrough: Sequence[Feedthrough], preferred: Sequence[int],
               names: Sequence[str]) -> list[int]:
    """The components in ``preferred`` order, except that a component whose outputs feed through
    from an input comes after the component that feeds that input.

    A cycle of such components cannot be ordered: ``ValueError`` names them."""
    after: dict[int, set[int]] = {i: set() for i in preferred}
    # only outputs that feed something count: an input feeding through to an unconnected output
    # does not tie its component to the input's source
    connected = {(link.source, link.source_variable) for link in links if link.source is not None}
    for link in links:
        feeds_through = any(link.variable in inputs for output, inputs in feedthrough[link.target].items()
                            if (link.target, output) in connected)
        if link.source is not None and link.source != link.target and feeds_through:
            after[link.target].add(link.source)
    order: list[int] = []
    left = list(preferred)
    while left:
        ready = next((i for i in left if after[i] <= set(order)), None)
        if ready is None:
            cycle = _a_cycle(after, left)
            raise ValueError("the components " + " -> ".join(names[i] for i in cycle) + " feed each other "
                             "through outputs of direct feedthrough: no order steps each after its sources")
        order.append(ready)
        left.remove(ready)
    return order


def _a_cycle(after: Mapping[int, set[int]], left: Sequence[int]) -> list[int]:
    """A cycle among ``left`` (each has a predecessor left), as a path that closes on itself."""
    path, node = [], left[0]
    while node not in path:
        path.append(node)
        node = min(after[node] & set(left))
    cycle = path[path.index(node):]
    return list(reversed(cycle)) + [cycle[-1]]

"""The master with direct feedthrough: the toy ``Lag`` (x' = (u − x)/τ, no feedthrough) in a loop
with toy ``Gain`` FMUs (y = k·u + b, output of direct feedthrough), whose coupled solutions are
known exactly for each algorithm:

- Jacobi and Gauss–Seidel exchange in stages (an output of feedthrough is read after the inputs
  it depends on are set), so the lag steps from u_n = G(x_n), the gains' outputs for its value
  at the step start: x_{n+1} = u_n + (x_n − u_n)·E, E = exp(−h/τ);
- the fixed-point iteration at frozen time converges to the implicit coupling u = G(x_{n+1});
- a loop of gains alone (an algebraic loop) is refused by Jacobi and Gauss–Seidel, solved at
  initialization and in every step by ``iterated``, and refused at initialization when it has
  no solution.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import master
from master.algorithms import Link
from master.errors import SettingsError, SimulationError
from master.feedthrough import step_order
from master_fmus import rel, write_ssd
from pantocat import fmubuild
from test_toy_fmu import GAIN, SPEC as LAG

TAU, X0, H, STOP = 0.5, 1.0, 0.05, 1.0
GAINS = {"G1": (0.6, 0.2), "G2": (-0.5, 0.3)}  # k, b
LAG_CONNECTORS = [("target_m", "input", "Real"), ("value_m", "output", "Real")]
GAIN_CONNECTORS = [("input_m", "input", "Real"), ("output_m", "output", "Real")]


@pytest.fixture(scope="module")
def toys(tmp_path_factory):
    out = tmp_path_factory.mktemp("feedthrough_toys")
    return {"Lag": fmubuild.build(LAG, out), "Gain": fmubuild.build(GAIN, out)}


def _gain(name, toys, folder, k, b):
    return {"name": name, "source": rel(toys["Gain"], folder), "connectors": GAIN_CONNECTORS,
            "bindings": [{"values": {"gain.factor": ("Real", k), "gain.offset_m": ("Real", b)}}]}


def lag_loop_ssd(folder, toys, settings=None, extra_components=(), extra_connections=()):
    """L.value -> G1 -> G2 -> L.target, the gains listed first (the order must put them after L)."""
    components = [_gain(name, toys, folder, *GAINS[name]) for name in ("G2", "G1")]
    components.append({"name": "L", "source": rel(toys["Lag"], folder), "connectors": LAG_CONNECTORS,
                       "bindings": [{"values": {"lag.time_constant_s": ("Real", TAU),
                                                "initial.value_m": ("Real", X0)}}]})
    connections = [("L.value_m", "G1.input_m"), ("G1.output_m", "G2.input_m"), ("G2.output_m", "L.target_m")]
    return write_ssd(folder / "lag_loop.ssd", components + list(extra_components),
                     connections + list(extra_connections),
                     settings={"stepSize": str(H), **(settings or {})}, stop=STOP)


def gains_of(x):
    (k1, b1), (k2, b2) = GAINS["G1"], GAINS["G2"]
    return k2 * (k1 * x + b1) + b2


def run(path, **settings):
    summary = master.simulate(path, settings={"outputs": ("*_m",), **settings})
    assert summary.complete, summary.error
    return summary, summary.results


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_the_exchange_reads_feedthrough_after_its_inputs(toys, tmp_path, algorithm):
    summary, results = run(lag_loop_ssd(tmp_path, toys), algorithm=algorithm)
    x = np.array(results.column("L.value_m"))
    e = math.exp(-H / TAU)
    expected = [X0]
    for _ in range(round(STOP / H)):
        u = gains_of(expected[-1])
        expected.append(u + (expected[-1] - u) * e)
    assert np.allclose(x, expected, rtol=1e-13, atol=0)
    # the gains' outputs are those of the lag's value at the same instant, at every row
    assert np.allclose(results.column("G2.output_m"), [gains_of(v) for v in x], rtol=1e-13, atol=1e-15)
    # and the coupled lag is the ODE x' = (G(x) - x)/tau, first order in h
    k = GAINS["G2"][0] * GAINS["G1"][0]
    x_inf = gains_of(0.0) / (1 - k)
    exact = x_inf + (X0 - x_inf) * np.exp(-(1 - k) * np.array(results.column("time")) / TAU)
    assert 1e-3 < np.abs(x - exact).max() < 0.05


@pytest.mark.parametrize("sweep", ["jacobi", "gauss-seidel"])
def test_iteration_at_frozen_time_converges_to_the_implicit_coupling(toys, tmp_path, sweep):
    path = lag_loop_ssd(tmp_path, toys)
    summary, results = run(path, algorithm="iterated", sweep=sweep, absolute_tolerance=1e-13,
                           relative_tolerance=1e-12, max_iterations=50)
    x = np.array(results.column("L.value_m"))
    e = math.exp(-H / TAU)
    (k1, b1), (k2, b2) = GAINS["G1"], GAINS["G2"]
    k, b = k1 * k2, k2 * b1 + b2
    expected = [X0]
    for _ in range(round(STOP / H)):  # x_{n+1} = (k x_{n+1} + b)(1 - E) + x_n E
        expected.append((expected[-1] * e + b * (1 - e)) / (1 - k * (1 - e)))
    assert np.allclose(x, expected, rtol=1e-10, atol=1e-12)
    assert summary.to_dict()["iterations_per_step"]["max"] > 1  # it did iterate


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_a_replay_from_an_older_checkpoint_gives_the_same_run(toys, tmp_path_factory, algorithm):
    """A step limiter fed by the gains' output refuses long steps for a while: each rejected step
    rolls back to a checkpoint up to 4 steps old and replays the steps since; the gains' outputs
    then follow the replayed inputs (not yet the step start's), which the replay's check allows."""
    from master_fmus import LIMITER, build_fmus

    folder = tmp_path_factory.mktemp("replay")
    limiter = build_fmus(folder / "fmus")["PcmStepLimiter"]
    step_limiter = {"name": "S", "source": rel(limiter, folder), "connectors": LIMITER,
                    "bindings": [{"values": {"max_step": ("Real", 0.02), "refuse_from": ("Real", 0.4),
                                             "refuse_until": ("Real", 0.6)}}]}
    path = lag_loop_ssd(folder, toys, extra_components=[step_limiter], extra_connections=[("G2.output_m", "S.u")])
    runs = [run(path, algorithm=algorithm, checkpoint_interval=interval, outputs=("*_m", "S.y"))
            for interval in (1, 4)]
    (every, rows), (sparse, sparse_rows) = runs
    assert every.rejected_steps == sparse.rejected_steps > 0 and sparse.replayed_steps > 0
    assert sparse_rows.rows == rows.rows  # bit-identical


def test_gauss_seidel_steps_an_fmu_after_the_sources_of_its_feedthrough(toys, tmp_path):
    path = lag_loop_ssd(tmp_path, toys)
    with master.read_scenario(path) as scenario:
        names = list(scenario.components)
        from master.simulation import links_for, step_order_for_run
        settings = scenario.settings.updated({"algorithm": "gauss-seidel"}, origin="test")
        assert [names[i] for i in step_order_for_run(scenario, settings, links_for(scenario, {})[0])] == \
            ["L", "G1", "G2"]
    with pytest.raises(SettingsError, match="order steps 'G1' before 'L', which feeds G1.input_m"):
        master.simulate(path, settings={"algorithm": "gauss-seidel", "order": ("G1", "L", "G2")})
    # the iteration takes any order (the link is torn and iterated)
    summary, _results = run(path, algorithm="iterated", order=("G1", "L", "G2"))
    assert summary.complete


def test_components_feeding_each_other_through_feedthrough_cannot_be_ordered():
    """B's z feeds through from u, which A's y1 feeds: B after A. A's input v feeds through only to
    y2: while y2 is not connected, A may step first; once it feeds B, no order steps each after its
    sources."""
    def link(source, output, target, variable):
        return Link(target=target, target_name=f"{'AB'[target]}.{variable}", variable=variable, type="Real",
                    source=source, source_variable=output)
    feedthrough = [{"y1": frozenset({"w"}), "y2": frozenset({"v"})}, {"z": frozenset({"u"})}]
    links = [link(0, "y1", 1, "u"), link(1, "z", 0, "v")]
    assert step_order(links, feedthrough, [1, 0], ["A", "B"]) == [0, 1]
    with pytest.raises(ValueError, match="the components B -> A -> B feed each other"):
        step_order(links + [link(0, "y2", 1, "u2")], feedthrough, [0, 1], ["A", "B"])


def gain_loop_ssd(folder, toys, gains):
    """G1.output -> G2.input, G2.output -> G1.input: an algebraic loop of feedthrough."""
    components = [_gain(name, toys, folder, *gains[name]) for name in ("G1", "G2")]
    connections = [("G1.output_m", "G2.input_m"), ("G2.output_m", "G1.input_m")]
    return write_ssd(folder / "gain_loop.ssd", components, connections, settings={"stepSize": str(H)},
                     stop=0.2)


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_an_algebraic_loop_of_feedthrough_is_refused_by_the_non_iterating_algorithms(toys, tmp_path, algorithm):
    path = gain_loop_ssd(tmp_path, toys, GAINS)
    with pytest.raises(SettingsError, match=f"the algorithm '{algorithm}' cannot solve the algebraic loop of "
                                            f"direct feedthrough G1.output_m -> G2.input_m, G2.output_m -> "
                                            f"G1.input_m .*use algorithm=\"iterated\""):
        master.simulate(path, settings={"algorithm": algorithm})


def test_an_algebraic_loop_of_feedthrough_is_solved_by_the_iteration(toys, tmp_path):
    summary, results = run(gain_loop_ssd(tmp_path, toys, GAINS), algorithm="iterated",
                           absolute_tolerance=1e-12, relative_tolerance=1e-12)
    (k1, b1), (k2, b2) = GAINS["G1"], GAINS["G2"]
    u1 = (k2 * b1 + b2) / (1 - k1 * k2)   # u1 = k2 (k1 u1 + b1) + b2
    assert np.allclose(results.column("G2.output_m"), u1, rtol=1e-11, atol=0)  # the first row too
    assert np.allclose(results.column("G1.output_m"), k1 * u1 + b1, rtol=1e-11, atol=0)


def test_an_algebraic_loop_without_a_solution_is_refused_at_initialization(toys, tmp_path):
    path = gain_loop_ssd(tmp_path, toys, {"G1": (1.0, 0.5), "G2": (1.0, 0.0)})  # u1 = u1 + 0.5
    with pytest.raises(SimulationError, match=r"the algebraic loop at initialization \(G2.input_m, "
                                              r"G1.input_m\) was not solved"):
        master.simulate(path, settings={"algorithm": "iterated"})

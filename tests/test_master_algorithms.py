"""The co-simulation master's algorithms on a two-mass oscillator split over two FMUs.

A: mass 1 on a spring to ground, input the coupling force F, output its position x.
B: mass 2 on a spring to ground and the coupling spring, input x_in = A.x, output
F = kc (x2 − x_in) (the force on mass 1). Both integrate with the trapezoidal rule,
the input interpolated linearly over the step from the value it had at the step start.

- iterated coupling converges to the monolithic trapezoidal solution (same integrator
  on the coupled ODE) and is second order against the exact solution (matrix exponential);
- Jacobi and Gauss–Seidel (no iteration) are first order;
- Aitken needs fewer iterations than constant relaxation on a stiff coupling;
- step rejection, growth back, failure at the minimum step; streaming of results.
"""
from __future__ import annotations

import csv
import gc
import json
import math

import numpy as np
import pytest
from scipy.linalg import expm

import master
from master.errors import FMUError, SettingsError, StepSizeError
from master_fmus import build_fmus, oscillator_ssd

M1 = M2 = 1.0
K1, K2, KC = 10.0, 10.0, 5.0
X10 = 0.1
T_END = 2.0


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    return build_fmus(tmp_path_factory.mktemp("master_fmus"))


@pytest.fixture(scope="session")
def oscillator(fmus, tmp_path_factory):
    path = oscillator_ssd(tmp_path_factory.mktemp("oscillator"), fmus,
                          settings={"stepSize": "0.01"}, stop=T_END)
    with master.read_scenario(path) as scenario:
        yield scenario


def system_matrix(kc=KC):
    return np.array([[0.0, 1.0, 0.0, 0.0],
                     [-(K1 + kc) / M1, 0.0, kc / M1, 0.0],
                     [0.0, 0.0, 0.0, 1.0],
                     [kc / M2, 0.0, -(K2 + kc) / M2, 0.0]])


Z0 = np.array([X10, 0.0, 0.0, 0.0])


def exact(times):
    """z(t) = exp(A t) z0, by the eigen-decomposition of A (checked against expm)."""
    a = system_matrix()
    lam, vec = np.linalg.eig(a)
    coef = np.linalg.solve(vec, Z0)
    z = (vec[None, :, :] * (np.exp(np.outer(times, lam)) * coef)[:, None, :]).sum(axis=2).real
    assert np.allclose(z[-1], expm(a * times[-1]) @ Z0, atol=1e-12)
    return z


def monolithic_trapezoidal(h, n):
    """The FMUs' own integrator on the coupled system, z = (x1, v1, x2, v2)."""
    a, eye = system_matrix(), np.eye(4)
    step = np.linalg.solve(eye - 0.5 * h * a, eye + 0.5 * h * a)
    out = [Z0]
    for _ in range(n):
        out.append(step @ out[-1])
    return np.array(out)


def run(scenario, **settings):
    summary = master.simulate(scenario, settings=settings)
    assert summary.complete
    r = summary.results
    return summary, np.array(r.column("time")), np.array(r.column("A.x")), np.array(r.column("B.x"))


TIGHT = dict(absolute_tolerance=1e-12, relative_tolerance=1e-10, max_iterations=50)


@pytest.mark.parametrize("sweep,relaxation", [("gauss-seidel", "aitken"),
                                              ("jacobi", "constant")])
def test_iterated_converges_to_the_monolithic_solution(oscillator, sweep, relaxation):
    h = 0.01
    summary, t, x1, x2 = run(oscillator, algorithm="iterated", step_size=h, sweep=sweep,
                             relaxation=relaxation, **TIGHT)
    ref = monolithic_trapezoidal(h, len(t) - 1)
    assert t[-1] == T_END and len(t) == round(T_END / h) + 1
    assert np.max(np.abs(x1 - ref[:, 0])) < 1e-9
    assert np.max(np.abs(x2 - ref[:, 2])) < 1e-9
    assert summary.iterations_per_step_mean > 1
    assert summary.rejected_steps == 0


def observed_orders(scenario, steps, **settings):
    errors = []
    for h in steps:
        _s, t, x1, x2 = run(scenario, step_size=h, **settings)
        ref = exact(t)
        errors.append(max(np.max(np.abs(x1 - ref[:, 0])), np.max(np.abs(x2 - ref[:, 2]))))
    return [math.log(errors[i] / errors[i + 1]) / math.log(steps[i] / steps[i + 1])
            for i in range(len(steps) - 1)], errors


STEPS = (0.02, 0.01, 0.005)


def test_extrapolated_first_iterate_saves_iterations_and_keeps_the_answer(oscillator):
    """Order B, A tears A's position (B.x_in), which is smooth: a cubic through the last accepted
    values starts the iteration so close to its end that one iteration meets a 1e-6 tolerance,
    where the last value needs more; both stay as close to the monolithic solution."""
    h = 0.01
    loose = dict(absolute_tolerance=1e-6, relative_tolerance=0.0)
    plain, t, x1, _ = run(oscillator, algorithm="iterated", step_size=h, order="B A", **loose)
    cubic, _t, x1_3, _ = run(oscillator, algorithm="iterated", step_size=h, order="B A", extrapolation=3, **loose)
    ref = monolithic_trapezoidal(h, len(t) - 1)
    assert cubic.iterations_per_step_mean < 1.2 < 2.0 <= plain.iterations_per_step_mean
    assert np.max(np.abs(x1 - ref[:, 0])) < 1e-5 and np.max(np.abs(x1_3 - ref[:, 0])) < 1e-5
    # iterated to a tight tolerance, the predictor changes nothing but the iteration count
    _s, _t, tight, _ = run(oscillator, algorithm="iterated", step_size=h, order="B A", extrapolation=3, **TIGHT)
    assert np.max(np.abs(tight - ref[:, 0])) < 1e-9


def test_extrapolation_degree_is_checked(oscillator):
    with pytest.raises(SettingsError, match="extrapolation"):
        master.simulate(oscillator, settings={"extrapolation": 4})


def test_recording_costs_no_fmi_call_of_its_own(oscillator, monkeypatch):
    """Every variable of both FMUs recorded, parameters included: one fmi2GetReal per FMU and
    iteration (the coupling's read, which also fetches what the row records), fixed
    parameters read once."""
    from master import fmi2

    calls = []
    real_call = fmi2.Slave._call

    def counting(self, function, method, *args):
        calls.append((self.name, function))
        return real_call(self, function, method, *args)

    monkeypatch.setattr(fmi2.Slave, "_call", counting)
    summary = master.simulate(oscillator, settings={"algorithm": "iterated", "outputs": ("A.*", "B.*")})
    gets = [c for c in calls if c[1].startswith("fmi2Get") and c[1] != "fmi2GetFMUstate"]
    columns = summary.results.columns
    assert "A.m" in columns and "B.kc" in columns and "A.x" in columns
    assert len(gets) <= 2 * summary.iterations + 20  # + initialization and the first row
    assert summary.results.column("A.m") == [1.0] * (summary.steps + 1)


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_non_iterative_coupling_is_first_order(oscillator, algorithm):
    orders, errors = observed_orders(oscillator, STEPS, algorithm=algorithm)
    print(algorithm, "errors", errors, "orders", orders)
    assert all(0.85 < p < 1.2 for p in orders), orders


def test_iterated_coupling_recovers_second_order(oscillator):
    orders, errors = observed_orders(oscillator, STEPS, algorithm="iterated", **TIGHT)
    print("iterated errors", errors, "orders", orders)
    assert all(1.85 < p < 2.15 for p in orders), orders
    # and it is much more accurate than the non-iterative coupling at the same step
    _orders_j, errors_j = observed_orders(oscillator, STEPS[1:2], algorithm="jacobi")
    assert errors[1] < errors_j[0] / 20


def sequential_coupling(first, h, n):
    """The two oscillator FMUs' own steps (tests/master_fmus) coupled by hand, no master:
    Jacobi (``first=None``) sets both inputs from the outputs at the step start; Gauss–Seidel
    steps ``first`` and hands its new output to the other before that one steps."""
    trapezoid = lambda x, v, a0, f1, stiffness, m=1.0: _trapezoid(x, v, a0, f1, stiffness, h, m)
    x1, v1, x2, v2 = X10, 0.0, 0.0, 0.0
    f_start, xin_start = KC * (x2 - x1), x1  # the initialization's consistent inputs
    out = [x1]
    for _ in range(n):
        if first == "B":
            x2_new, v2 = trapezoid(x2, v2, (KC * xin_start - (K2 + KC) * x2) / M2, KC * x1, K2 + KC, M2)
            force = KC * (x2_new - x1)
        else:  # Jacobi reads B's force before B's input moves on: with the input it stepped with
            force = KC * (x2 - (x1 if first == "A" else xin_start))
        x1_new, v1 = trapezoid(x1, v1, (f_start - K1 * x1) / M1, force, K1, M1)
        if first != "B":
            x_in = x1_new if first == "A" else x1
            x2_new, v2 = trapezoid(x2, v2, (KC * xin_start - (K2 + KC) * x2) / M2, KC * x_in, K2 + KC, M2)
            xin_start = x_in
        else:
            xin_start = x1
        f_start = force
        x1, x2 = x1_new, x2_new
        out.append(x1)
    return np.array(out)


def _trapezoid(x, v, a0, f1, stiffness, h, m):
    """One trapezoidal step of m x'' = f(t) − k x with the force f1 at the step end, as the FMUs do."""
    x_new = (x + h * v + 0.25 * h * h * (a0 + f1 / m)) / (1.0 + 0.25 * h * h * stiffness / m)
    return x_new, v + 0.5 * h * (a0 + (f1 - stiffness * x_new) / m)


@pytest.mark.parametrize("algorithm, order, first", [("gauss-seidel", ("A", "B"), "A"),
                                                     ("gauss-seidel", "B A", "B"), ("jacobi", None, None)])
def test_each_order_of_the_sweep_is_the_hand_coupled_sequence(oscillator, algorithm, order, first):
    settings = {"algorithm": algorithm} if order is None else {"algorithm": algorithm, "order": order}
    _s, t, x1, _ = run(oscillator, **settings)
    assert np.max(np.abs(x1 - sequential_coupling(first, t[1] - t[0], len(t) - 1))) < 1e-13


def test_aitken_needs_fewer_iterations_than_constant_relaxation_on_a_stiff_coupling(fmus, tmp_path):
    path = oscillator_ssd(tmp_path, fmus, settings={"stepSize": "0.01", "algorithm": "iterated",
                                                     "maxIterations": "200"},
                          params_b={"kc": 1e5}, stop=0.1)
    with master.read_scenario(path) as scenario:
        means = {}
        for relaxation, factor in (("constant", 1.0), ("constant", 0.5), ("aitken", 1.0)):
            s = master.simulate(scenario, settings={"relaxation": relaxation,
                                                    "relaxation_factor": factor})
            assert s.complete and s.rejected_steps == 0
            means[(relaxation, factor)] = s.iterations_per_step_mean
    print(means)
    assert means[("aitken", 1.0)] <= 4
    assert means[("aitken", 1.0)] < means[("constant", 0.5)] / 2
    assert means[("aitken", 1.0)] < means[("constant", 1.0)] / 2


def test_non_convergence_rejects_and_fails_at_the_minimum_step(fmus, tmp_path):
    path = oscillator_ssd(tmp_path, fmus, params_b={"kc": 1e5}, stop=0.05,
                          settings={"stepSize": "0.01", "algorithm": "iterated",
                                    "relaxation": "constant", "maxIterations": "3",
                                    "minStepSize": "0.0025"})
    with pytest.raises(StepSizeError) as info:
        master.simulate(path)
    message = str(info.value)
    assert "minimum step size" in message and "no convergence within 3 iterations" in message
    assert info.value.time == 0.0
    assert info.value.summary.rejected_steps == 3  # 0.01, 0.005, 0.0025
    assert info.value.summary.complete is False


def test_step_rejection_halves_the_step_and_grows_back(fmus, tmp_path):
    """L discards steps longer than 2.5 ms while 0.2 <= t < 0.3."""
    path = oscillator_ssd(tmp_path, fmus, stop=0.5, settings={"stepSize": "0.01"},
                          limiter={"max_step": 0.0025, "refuse_from": 0.2, "refuse_until": 0.3})
    for algorithm in ("jacobi", "gauss-seidel", "iterated"):
        with master.read_scenario(path) as scenario:
            summary = master.simulate(scenario, settings={"algorithm": algorithm},
                                      parameter_overrides={})
        assert summary.complete, algorithm
        assert summary.rejected_steps > 0
        assert summary.min_step_size_used == pytest.approx(0.0025)
        t = np.array(summary.results.column("time"))
        dt = np.diff(t)
        inside = dt[(t[:-1] >= 0.2 - 1e-12) & (t[:-1] < 0.3 - 1e-9)]
        assert np.all(inside <= 0.0025 * (1 + 1e-9))
        after = dt[(t[:-1] >= 0.33) & (t[1:] < 0.5 - 1e-9)]  # the last step ends at stop
        assert np.allclose(after, 0.01), algorithm           # grown back to the nominal step
        assert t[-1] == 0.5
        # the limiter counted only accepted steps: its state was rolled back
        assert summary.results.column("L.n_steps")[-1] == summary.steps


def test_predictor_over_uneven_steps_keeps_the_fixed_point(fmus, tmp_path):
    """Rejections halve the step and growth doubles it back: the predictor's points are
    unevenly spaced there (Lagrange weights, not the even-step ones) and the iteration still
    lands on the same fixed point as without a predictor."""
    path = oscillator_ssd(tmp_path, fmus, stop=0.5, settings={"stepSize": "0.01"},
                          limiter={"max_step": 0.0025, "refuse_from": 0.2, "refuse_until": 0.3})
    runs = {}
    for extrapolation in (0, 3):
        summary = master.simulate(path, settings={"algorithm": "iterated", "order": "B A L",
                                                  "extrapolation": extrapolation, **TIGHT})
        assert summary.complete and summary.rejected_steps > 0
        runs[extrapolation] = summary
    t0, t3 = runs[0].results.column("time"), runs[3].results.column("time")
    assert t0 == t3 and len(set(np.round(np.diff(t3), 9))) >= 3  # 10, 5 and 2.5 ms steps
    assert np.max(np.abs(np.array(runs[0].results.column("A.x")) - runs[3].results.column("A.x"))) < 1e-9
    assert runs[3].iterations < runs[0].iterations


@pytest.mark.parametrize("extrapolation", [0, 3])
def test_rejected_steps_do_not_change_the_result(fmus, tmp_path, extrapolation):
    """A rolled-back attempt leaves no trace (nor in the predictor's history): same answer as
    running at the small step from the start of the window."""
    plain = oscillator_ssd(tmp_path / "plain", fmus, stop=0.3, settings={"stepSize": "0.01"},
                           limiter={})
    picky = oscillator_ssd(tmp_path / "picky", fmus, stop=0.3, settings={"stepSize": "0.01"},
                           limiter={"max_step": 0.005, "refuse_from": 0.0})
    a = master.simulate(plain, settings={"algorithm": "iterated", "step_size": 0.005,
                                         "extrapolation": extrapolation})
    b = master.simulate(picky, settings={"algorithm": "iterated", "max_step_size": 0.01,
                                         "extrapolation": extrapolation})
    assert b.rejected_steps > 0
    assert a.results.column("time") == pytest.approx(b.results.column("time"))
    assert a.results.column("A.x") == pytest.approx(b.results.column("A.x"), abs=1e-12)


def count_state_saves(monkeypatch):
    saves = []
    original = master.fmi2.Slave.getFMUstate
    monkeypatch.setattr(master.fmi2.Slave, "getFMUstate", lambda self: saves.append(self.name) or original(self))
    return saves


@pytest.mark.parametrize("algorithm", ["iterated", "gauss-seidel"])
def test_checkpoints_with_replay_give_the_same_run(fmus, tmp_path, monkeypatch, algorithm):
    """States saved every 7th step only: an undone attempt (an extra iteration, a rejected
    step) restores the checkpoint and replays the accepted steps since; the run is the same
    to the last bit as with a state saved at every step, with far fewer saves."""
    path = oscillator_ssd(tmp_path, fmus, stop=2.0, settings={"stepSize": "0.01"},
                          limiter={"max_step": 0.0025, "refuse_from": 1.2, "refuse_until": 1.25})
    # a cubic predictor and a loose tolerance: most steps converge at once, some iterate
    iterated = {"extrapolation": 3, "absolute_tolerance": 1e-6, "relative_tolerance": 0.0}
    saves = count_state_saves(monkeypatch)
    runs = {}
    for interval in (1, 7):
        saves.clear()
        summary = master.simulate(path, settings={"algorithm": algorithm, "order": "B A L",
                                                  "checkpoint_interval": interval,
                                                  **(iterated if algorithm == "iterated" else {})})
        assert summary.complete and summary.rejected_steps > 0
        runs[interval] = (summary, len(saves))
    (every, saves_every), (sparse, saves_sparse) = runs[1], runs[7]
    if algorithm == "iterated":
        assert 1.0 < every.iterations_per_step_mean < 1.5
    assert every.results.columns == sparse.results.columns
    assert every.results.rows == sparse.results.rows  # bit-identical
    assert (every.steps, every.iterations, every.rejected_steps) == (sparse.steps, sparse.iterations,
                                                                     sparse.rejected_steps)
    assert every.replayed_steps == 0 < sparse.replayed_steps
    assert saves_every == 3 * every.steps  # one per FMU per step (a retry starts from the same one)
    assert saves_sparse < saves_every / 2
    assert sparse.results.column("L.n_steps")[-1] == sparse.steps  # replays leave no trace either


def test_a_slave_that_does_not_replay_identically_stops_the_run(fmus, tmp_path):
    """B's restore is off by 1e-12 m: replaying from a checkpoint gives other outputs than the
    accepted ones, so the run stops, naming B (with a state at every step it cannot be noticed)."""
    path = oscillator_ssd(tmp_path, fmus, stop=2.0, settings={"stepSize": "0.01"},
                          params_b={"restore_drift": 1e-12})
    with pytest.raises(master.errors.SimulationError) as info:
        master.simulate(path, settings={"algorithm": "iterated", "checkpoint_interval": 5, "extrapolation": 3,
                                        "absolute_tolerance": 1e-6, "relative_tolerance": 0.0})
    err = info.value
    assert err.component == "B"
    assert "component 'B' is not deterministic" in str(err) and 'checkpointInterval="1"' in str(err)
    assert not err.summary.complete and err.summary.steps >= 1


def test_a_step_refused_even_at_the_minimum_ends_the_run(fmus, tmp_path):
    path = oscillator_ssd(tmp_path, fmus, stop=1.0, settings={"stepSize": "0.01"},
                          limiter={"max_step": 1e-7, "refuse_from": 0.5})
    with pytest.raises(StepSizeError) as info:
        master.simulate(path)
    err = info.value
    assert err.component == "L"
    assert err.time == pytest.approx(0.5)
    assert "component 'L'" in str(err) and "fmi2Discard" in str(err)
    assert "t=0.5" in str(err)
    assert err.summary.end_time == pytest.approx(0.5)
    assert err.summary.rejected_steps == 11  # 0.01 / 2**10 = minStepSize


def test_fatal_fmu_error_ends_the_run_at_once(fmus, tmp_path):
    """pythonfmu reports an exception in do_step as fmi2Fatal: no retry."""
    path = oscillator_ssd(tmp_path, fmus, stop=1.0, settings={"stepSize": "0.01"},
                          limiter={"max_step": 0.001, "refuse_from": 0.25,
                                   "fail_mode": ("Integer", 1)})
    with pytest.raises(FMUError) as info:
        master.simulate(path)
    err = info.value
    assert err.component == "L" and err.status == 4 and err.function == "fmi2DoStep"
    assert "step size 0.01 > max_step 0.001" in str(err)  # the FMU's own message
    assert err.summary.rejected_steps == 0
    assert err.summary.end_time == pytest.approx(0.25)


def test_runs_after_a_fatal_error_are_unharmed(fmus, tmp_path):
    """Regression: freeing a pythonfmu instance that answered fmi2Fatal corrupted the
    interpreter (segfault in a later garbage collection). The master leaves it alone."""
    fatal = oscillator_ssd(tmp_path / "fatal", fmus, stop=0.1, settings={"stepSize": "0.01"},
                           limiter={"max_step": 0.001, "fail_mode": ("Integer", 1)})
    fine = oscillator_ssd(tmp_path / "fine", fmus, stop=0.1, settings={"stepSize": "0.01"},
                          limiter={})
    for _ in range(2):
        with pytest.raises(FMUError):
            master.simulate(fatal)
        gc.collect()
        assert master.simulate(fine).complete
        gc.collect()


def test_results_are_streamed_and_kept_when_the_run_fails(fmus, tmp_path):
    path = oscillator_ssd(tmp_path, fmus, stop=1.0, settings={"stepSize": "0.01"},
                          limiter={"max_step": 1e-7, "refuse_from": 0.5})
    csv_path, summary_path = tmp_path / "out.csv", tmp_path / "summary.json"
    seen = []

    class Watching(master.CSVWriter):
        def write(self, row):
            super().write(row)
            # flushed per row: what is written so far is on disk already
            seen.append(len(csv_path.read_text().splitlines()))

    with pytest.raises(StepSizeError) as info:
        master.simulate(path, sink=Watching(csv_path, summary_path=summary_path))
    assert seen == list(range(2, len(seen) + 2))
    with open(csv_path) as f:
        rows = list(csv.reader(f))
    assert rows[0][:4] == ["time", "A.x", "A.v", "B.F"]
    assert float(rows[1][0]) == 0.0 and float(rows[-1][0]) == pytest.approx(0.5)
    assert len(rows) - 1 == 51
    summary = json.loads(summary_path.read_text())
    assert summary["complete"] is False and summary["rows"] == 51
    assert summary["end_time"] == pytest.approx(0.5)
    assert "minimum step size" in summary["error"]
    assert info.value.summary.to_dict() == summary


def test_interrupted_run_keeps_its_rows(oscillator, tmp_path):
    csv_path = tmp_path / "out.csv"

    def progress(t, stop):
        if t >= 0.3 - 1e-12:
            raise KeyboardInterrupt

    sink = master.CSVWriter(csv_path, flush_every=10, summary_path=tmp_path / "s.json")
    with pytest.raises(KeyboardInterrupt):
        master.simulate(oscillator, sink=sink, progress=progress)
    lines = csv_path.read_text().splitlines()
    assert len(lines) == 1 + 31 and lines[-1].startswith("0.3")
    assert json.loads((tmp_path / "s.json").read_text())["complete"] is False


def test_summary_and_progress(oscillator):
    calls = []
    summary = master.simulate(oscillator, stop_time=0.5, progress=lambda t, s: calls.append((t, s)),
                              settings={"algorithm": "iterated"})
    d = summary.to_dict()
    assert d["complete"] and d["steps"] == 50 and d["rows"] == 51 and d["rejected_steps"] == 0
    assert d["iterations_per_step"]["max"] >= d["iterations_per_step"]["mean"] > 1
    assert d["iterations"] == pytest.approx(d["iterations_per_step"]["mean"] * 50)
    assert d["wall_time_s"] > 0 and d["algorithm"] == "iterated"
    assert 0 < d["initialization_time_s"] and 0 < d["time_loop_s"]
    assert d["initialization_time_s"] + d["time_loop_s"] < d["wall_time_s"]  # and then the termination
    assert len(calls) == 50 and calls[-1] == (0.5, 0.5)
    assert all(b[0] > a[0] for a, b in zip(calls, calls[1:]))


def test_csv_matches_memory_and_outputs_selection(oscillator, tmp_path):
    settings = {"outputs": "A.x B.*", "step_size": 0.05}
    memory = master.simulate(oscillator, stop_time=0.5, settings=settings).results
    master.simulate(oscillator, stop_time=0.5, settings=settings,
                    sink=master.CSVWriter(tmp_path / "r.csv", flush_every=4))
    with open(tmp_path / "r.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0] == memory.columns
    assert memory.columns[:2] == ["time", "A.x"] and "B.kc" in memory.columns
    assert [[float(v) for v in r] for r in rows[1:]] == [list(r) for r in memory.rows]


def test_a_callable_sink_gets_dicts(oscillator):
    rows = []
    master.simulate(oscillator, stop_time=0.1, sink=rows.append)
    assert len(rows) == 11 and rows[0]["time"] == 0.0 and rows[0]["A.x"] == X10
    assert rows[0]["B.F"] == pytest.approx(-KC * X10)


def test_parameter_overrides(oscillator):
    """The system is linear: twice the initial displacement is twice the run, exactly as long as
    nothing else changes; the stiffness override then changes the run beyond that."""
    base = np.array(master.simulate(oscillator, stop_time=0.5).results.column("A.x"))
    doubled = master.simulate(oscillator, stop_time=0.5, parameter_overrides={"A.x0": 0.2}).results
    assert np.allclose(doubled.column("A.x"), 2.0 * base, rtol=1e-12, atol=1e-15)
    stiffer = master.simulate(oscillator, stop_time=0.5, parameter_overrides={"A.k": "20", "A.x0": 0.2}).results
    assert stiffer.column("A.x")[0] == 0.2
    assert np.max(np.abs(np.array(stiffer.column("A.x")) - 2.0 * base)) > 1e-3


def test_iterated_needs_fmu_state(tmp_path):
    fmus = build_fmus(tmp_path / "stateless", handle_state=False)
    path = oscillator_ssd(tmp_path, fmus, stop=0.1, settings={"stepSize": "0.01"})
    with pytest.raises(SettingsError, match="component 'A'.*canGetAndSetFMUstate"):
        master.simulate(path, settings={"algorithm": "iterated"})
    assert master.simulate(path).complete  # Jacobi without rollback is fine


def test_docstring_examples():
    import doctest

    from master import algorithms
    failures, tried = doctest.testmod(algorithms)
    assert tried > 0 and failures == 0

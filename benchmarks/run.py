"""Performance figures of pantocat, measured in one run (``make bench``).

Sections:

1. Standalone EN 50318 run at 250 km/h with the full default model (10 spans,
   1 ms step), repeated 3 times after a short warm-up run that loads the numba
   caches: median wall time of the time loop, real-time factor (wall /
   simulated), cost per step, whole and local solves per step; in 3 more runs
   with the catenary's steps timed, the catenary's step and the rest of the run's
   step (the pantograph's step, the recording, the loop), and the one compiled
   call of the pantograph's step and the recording alone. Hard target: real-time
   factor <= 0.5; aim: 0.1 (issue 14; reported, not enforced).
2. Solver floor and the split of the catenary step: one ``BlockTridiagonal.solve``
   of the same catenary, how far the time step is from it, (loop wall time) /
   (solve cost x steps) and (loop wall time) / (solve cost x solves made); the cost
   of one catenary step from a state of the run and of its parts (predictor and
   right-hand side, solve, active set and its response, correction, the compiled
   step whole and of that the passing of its arguments, the Python around it), of a
   step repeated at frozen time, of a local solve (a contact column of a new element) and of
   a whole solve, in turns with the rest: the step against it. Aim: the catenary step within
   2.5 times the solves it makes (reported).
3. Why numba: the block-tridiagonal solve against LAPACK's banded Cholesky
   solve (``dpbtrs``) of the same effective matrix, and the compiled product of
   the mass matrix in chain storage against scipy's CSR product.
4. Peak memory (the child's own VmHWM) of one full 250 km/h run in a child process.
   Hard target: below 400 MiB.
5. The same run co-simulated: ``scenarios/en50318_250kmh.ssd`` through the
   FMUs (``fmus/``, built by ``make fmus``) and the master, in turns with the
   standalone run (9 pairs): the median ratio of the whole runs (build or
   initialization included on both sides), the time loops' ratio, the overhead per
   step in us (co-simulated less standalone time loop, median over the pairs), and the
   master's iterations per step. Hard target: whole-run ratio <= 1.5; aim 1.25 (issue 14).
   Then what the master and the FMI calls cost alone (``benchmarks/fmi_overhead.py``):
   the same scenario on stub FMUs with the same variables and next to no arithmetic, its
   time loop per step, the FMI calls per step by function and the time in them, and the
   master's own time per step (the rest).
6. The pantograph–vehicle model alone (``pantograph_fmu.vehicle_model``, everything on:
   friction, vehicle with the pantograph's reaction, irregular track, the head's roll under a
   moving stagger): the cost of one 1 ms step, its split (the one compiled call,
   ``pantograph_fmu.step_kernel``, and of that the passing of its arguments; the Python around
   it), a step repeated from the same state (what a fixed-point iteration does), the
   pantograph's and the vehicle's steps called alone, the tabulated track against the harmonic
   sum it replaces, the outputs' dict, and the step against section 1's cost per step (the
   catenary's, with the EN 50318 pantograph). Aims: <= 50 us per step, at most a third of the
   catenary's step (reported, not enforced).
7. ``scenarios/multibody_160kmh.ssd`` (600 m at 160 km/h through the master): its
   real-time factor beside the EN 50318 co-simulation's of section 5, and the model's
   step against the co-simulation's cost per step (aim: at most a third of the
   catenary's; reported).
8. Scale: the catenary of 10, 20, 40 and 80 spans at 300 km/h, a few hundred
   standalone steps each: cost per step, per 1000 unknowns and solves per step
   (aim: linear in the unknowns), and the peak memory of the 80-span line (model
   build and those steps, in a child process). Hard target: below 1024 MiB.
9. ``scenarios/multidomain_160kmh.ssd`` (four FMUs, iterated, 600 m at 160 km/h): wall time,
   real-time factor (target <= 0.5, reported), iterations per step, and, in the time loop, the
   time in each FMU's FMI calls and in the master (the rest), per step.
10. ``pantocat sweep`` on a local Dask cluster (``benchmarks/sweep_throughput.py``): a worker's
   memory over 100 short runs (hard target: flat) and the runs per minute with 1 and 2 workers.

The machine is shared and noisy, so every time is a median over repeats, and
the comparisons are ratios of times measured in the same process. Everything
runs on one core (thread counts forced to 1 before numpy is imported).
Exit status 1 if a hard target is missed or a comparison's two sides disagree.
"""
import os

SINGLE_THREAD = {name: "1" for name in
                 ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
os.environ.update(SINGLE_THREAD)

import platform  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numba  # noqa: E402
import numpy as np  # noqa: E402
import scipy  # noqa: E402
import scipy.linalg  # noqa: E402
import scipy.sparse as sp  # noqa: E402
from scipy.linalg import lapack  # noqa: E402

import catenary_fmu  # noqa: E402
import fmi_overhead  # noqa: E402
from catenary_fmu import chains, kernels  # noqa: E402
from catenary_fmu.parameters import default_parameters as catenary_defaults  # noqa: E402
from pantocat.standalone import simulate  # noqa: E402
from pantograph_fmu.parameters import default_parameters as pantograph_defaults  # noqa: E402
import sweep_throughput  # noqa: E402

SPEED_KMH = 250.0
REPEATS = 3
RTF_TARGET = 0.5      # hard
RTF_AIM = 0.1         # reported only
PEAK_TARGET_MIB = 400.0   # hard, the 10-span run
STEP_AIM = 2.5        # catenary step / (solves per step x one solve), reported only
CALLS_PER_BATCH = 200
BATCHES = 7
AGREEMENT = 1e-10     # relative difference allowed between two sides of a comparison
CHILD_FLAG = "--peak-memory-child"
SCALE_CHILD_FLAG = "--scale-memory-child"


# -- helpers -----------------------------------------------------------------------------------

def pantograph_parameters():
    return pantograph_defaults().with_overrides({"run.speed_kmh": SPEED_KMH})


def median_seconds_per_call(function, calls=CALLS_PER_BATCH, batches=BATCHES):
    """Median over ``batches`` of the mean time of one call in a batch of ``calls``."""
    function()
    per_call = []
    for _ in range(batches):
        start = time.perf_counter()
        for _ in range(calls):
            function()
        per_call.append((time.perf_counter() - start) / calls)
    return statistics.median(per_call)


def relative_difference(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def table(rows):
    """Print (label, value) rows with the labels aligned."""
    width = max(len(label) for label, _ in rows)
    for label, value in rows:
        print(f"  {label:<{width}}  {value}")


def section(title):
    print(f"\n== {title}")


def cpu_model():
    name = platform.processor()
    if name:
        return name
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


def print_machine():
    section("Machine")
    table([
        ("processor", f"{cpu_model()} ({platform.machine()})"),
        ("CPUs", f"{os.cpu_count()} (usable by this process: {len(os.sched_getaffinity(0))})"),
        ("versions", f"python {platform.python_version()}, numpy {np.__version__}, "
                     f"scipy {scipy.__version__}, numba {numba.__version__}"),
        ("threads", ", ".join(f"{k}={v}" for k, v in SINGLE_THREAD.items())),
    ])


# -- 1. standalone run -------------------------------------------------------------------------

def warm_up():
    """A 2-span run: compiles or loads every numba kernel the full run uses."""
    simulate(catenary_defaults().with_overrides({"geometry.n_spans": 2}), pantograph_parameters())


def pantograph_and_recording_call(run):
    """The standalone step's work besides the catenary's: one call of
    ``lumped_kernel.finish_record_and_predict`` with the run's sizes (its record, its arms)."""
    from modelkit.integrators import GeneralizedAlpha
    from pantograph_fmu import lumped_kernel
    from pantograph_fmu.lumped import LumpedPantograph, PantographDynamics
    pp = pantograph_parameters()
    pantograph = PantographDynamics(LumpedPantograph.from_parameters(pp),
                                    GeneralizedAlpha.named(pp["solver.integrator"], run.time_step_s,
                                                           pp["solver.hht_alpha"]))
    record = run.history.to_numpy(dtype=float)
    arms = run.history.columns.str.startswith("uplift_support_").sum()
    motion, free = np.empty(lumped_kernel.STATE), np.zeros(lumped_kernel.STATE)
    displacement, arm_dofs, static_arms = np.zeros(10 * arms), np.arange(arms) * 10, np.zeros(arms)
    return lambda: lumped_kernel.finish_record_and_predict(pantograph.table, motion, free, 120.0, record, 1, 0.001,
                                                           1.0, 0.0, 0.0, 0.0, 1, displacement, arm_dofs,
                                                           static_arms)


def catenary_share_of_runs():
    """``REPEATS`` more runs with every ``CatenaryDynamics.step`` timed: the catenary's step in the
    run (its new contact elements included, which the step at a frozen position of 2b never meets)
    and the rest of the run's step, medians per step. Both parts come from the same runs, so a burst
    of load on the shared machine moves their ratio little. The timer's own cost falls on the rest."""
    from catenary_fmu.dynamics import CatenaryDynamics
    untimed, inside = CatenaryDynamics.step, [0.0]

    def timed(self, *args):
        start = time.perf_counter()
        result = untimed(self, *args)
        inside[0] += time.perf_counter() - start
        return result

    catenary_s, rest_s, ratios = [], [], []
    CatenaryDynamics.step = timed
    try:
        for _ in range(REPEATS):
            inside[0] = 0.0
            run = simulate(catenary_defaults(), pantograph_parameters())
            catenary_s.append(inside[0] / run.steps)
            rest_s.append((run.wall_time_s - inside[0]) / run.steps)
            ratios.append(run.wall_time_s / inside[0])
    finally:
        CatenaryDynamics.step = untimed
    return statistics.median(catenary_s), statistics.median(rest_s), statistics.median(ratios)


def measure_standalone():
    runs = [simulate(catenary_defaults(), pantograph_parameters()) for _ in range(REPEATS)]
    walls = [r.wall_time_s for r in runs]
    first = runs[0]
    wall = statistics.median(walls)
    catenary_s, rest_s, step_over_catenary = catenary_share_of_runs()
    return {
        "pantograph_and_recording_s": median_seconds_per_call(pantograph_and_recording_call(first)),
        "catenary_in_run_s": catenary_s,
        "rest_in_run_s": rest_s,
        "step_over_catenary_in_run": step_over_catenary,
        "wall_s": wall,
        "walls_s": walls,
        "simulated_s": first.simulated_time_s,
        "steps": first.steps,
        "rtf": wall / first.simulated_time_s,
        "us_per_step": wall / first.steps * 1e6,
        "solves_per_step": first.banded_solves / first.steps,
        "local_solves_per_step": first.local_solves / first.steps,
    }


def print_standalone(run):
    section(f"1. Standalone EN 50318 run, {SPEED_KMH:g} km/h, default model (median of {REPEATS})")
    rtf = run["rtf"]
    table([
        ("time-loop wall time", f"{run['wall_s']:8.3f} s   (runs: "
                                + ", ".join(f"{w:.3f}" for w in run["walls_s"]) + " s)"),
        ("simulated time", f"{run['simulated_s']:8.3f} s   ({run['steps']} steps)"),
        ("real-time factor", f"{rtf:8.3f}     target <= {RTF_TARGET}: {'PASS' if rtf <= RTF_TARGET else 'FAIL'}, "
                             f"aim {RTF_AIM}: {'reached' if rtf <= RTF_AIM else 'not reached'}"),
        ("cost per step", f"{run['us_per_step']:8.1f} us"),
        ("in the run: catenary step", f"{run['catenary_in_run_s'] * 1e6:8.1f} us   ({REPEATS} more runs, each "
                                      f"CatenaryDynamics.step timed; its split at a frozen position: 2b)"),
        ("in the run: the rest", f"{run['rest_in_run_s'] * 1e6:8.1f} us   (pantograph, recording, the loop, "
                                 f"the timer; the run's step / its catenary step "
                                 f"{run['step_over_catenary_in_run']:.3f})"),
        ("pantograph and recording", f"{run['pantograph_and_recording_s'] * 1e6:8.1f} us   (one compiled call, "
                                     f"lumped_kernel.finish_record_and_predict, alone)"),
        ("banded solves per step", f"{run['solves_per_step']:8.3f}"),
        ("local solves per step", f"{run['local_solves_per_step']:8.3f}   (contact-wire columns of a new "
                                  f"element: a few dozen blocks each, see 2b)"),
    ])


# -- 2. solver floor ---------------------------------------------------------------------------

def representative_rhs(catenary):
    n = catenary.structure.n_dofs
    return catenary.structure.mass @ np.random.default_rng(0).standard_normal(n)


def measure_floor(catenary, run):
    rhs = representative_rhs(catenary)
    solve = median_seconds_per_call(lambda: catenary.factor.solve(rhs))
    floor = solve * run["steps"]
    all_solves = solve * run["solves_per_step"] * run["steps"]
    return {"solve_s": solve, "floor_s": floor, "ratio": run["wall_s"] / floor,
            "all_solves_s": all_solves, "all_solves_ratio": run["wall_s"] / all_solves}


def print_floor(floor):
    section(f"2. Solver floor (median of {BATCHES} batches of {CALLS_PER_BATCH} solves)")
    table([
        ("one block-tridiagonal solve", f"{floor['solve_s'] * 1e6:8.1f} us"),
        ("solve x steps", f"{floor['floor_s']:8.3f} s"),
        ("loop wall / (solve x steps)", f"{floor['ratio']:8.2f}"),
        ("solve x banded solves of the run", f"{floor['all_solves_s']:8.3f} s   "
                                             f"(loop wall / that: {floor['all_solves_ratio']:.2f})"),
    ])


def pantograph_steps(catenary, speed_kmh, x_start, steps):
    """The standalone solver's time loop (``pantocat.standalone.simulate``) for ``steps`` steps from
    static contact at ``x_start``, without recording; returns the catenary state and contact."""
    from modelkit.integrators import GeneralizedAlpha
    from pantocat.standalone import static_contact
    from pantograph_fmu.lumped import LumpedPantograph, PantographDynamics
    pp = pantograph_parameters()
    model = LumpedPantograph.from_parameters(pp)
    pantograph = PantographDynamics(model, GeneralizedAlpha.named(pp["solver.integrator"], catenary.scheme.h,
                                                                  pp["solver.hht_alpha"]))
    force, displacement, q = static_contact(catenary, model, x_start)
    pan_state = pantograph.state_at_rest(force)
    pan_state.position[:] = q
    cat_state = catenary.state_at_rest(displacement, contact_force=force, contact_position=x_start)
    speed, h = speed_kmh / 3.6, catenary.scheme.h
    contact = None
    for i in range(1, steps + 1):
        head_free, compliance, prediction = pantograph.predict_head(pan_state)
        cat_state, contact = catenary.step(cat_state, x_start + speed * h * i, head_free, compliance)
        pan_state = pantograph.finish(prediction, contact.force_N)
    return cat_state, contact, (x_start + speed * h * (steps + 1), head_free, compliance)


WHOLE_SOLVE = "one solve (BlockTridiagonal.solve, as in 2)"


def measure_split(catenary):
    """One catenary step from a state of the 250 km/h run, and its parts on the same buffers.

    Two states stepped in turns, so that every step predicts anew (a state stepped twice in
    a row reuses its prediction: the repeated step, measured apart)."""
    import itertools
    from catenary_fmu.blocksolve import solve_into, solve_local_into
    from catenary_fmu.dynamics import CatenaryDynamics
    from catenary_fmu.geometry import CONTACT_W
    lay = catenary.structure.layout
    x_start = float(lay.x[lay.support_nodes[4]])
    state, _, step_inputs = pantograph_steps(catenary, SPEED_KMH, x_start, 300)
    other, _ = catenary.step(state, *step_inputs)
    states = [state, other]
    turn = [0]

    def fresh_step():
        turn[0] ^= 1
        catenary.step(states[turn[0]], *step_inputs)

    arguments = []
    compiled = kernels.step
    kernels.step = lambda *args: (arguments.append(args), compiled(*args))[1]
    try:
        catenary.step(state, *step_inputs)
    finally:
        kernels.step = compiled
    args = list(arguments[0])
    args[5] = True  # predict
    passing = _does_nothing_with_the_arguments_of(compiled)
    c = catenary
    st = c.structure
    element = c._contact_element(step_inputs[0])
    mass, stiffness = c._matrices
    w = c.force_weight

    def predict_rhs():
        kernels.predict_rhs(state.displacement, state.velocity, state.acceleration, c.load, c.load,
                            c._coefficients, mass, stiffness, c._operands, c._rhs)

    predict_rhs()
    d1 = c.factor.solve(c._rhs)  # (after a step, c._rhs holds the forward sweep over r)

    def contact():
        ns = kernels.resolve_contact(d1, st.dropper_top, st.dropper_bottom, c.shape.dropper_preload,
                                     st.dropper_stiffness, c._dropper_coupling, st.droppers_linear, element.dofs,
                                     element.dropper_coupling, element.self_block, c._shape, step_inputs[1],
                                     step_inputs[2], c.contact_stiffness, w, True, c.max_active_set_iterations,
                                     c._slack, 0, c._correction, c._scratch, c._new_slack, c._result)
        kernels.add_response(d1, w * c._result[0], c._shape, element.first_columns, element.second_columns,
                             element.window, ns, c._slack, c._correction, w, c._dropper_columns,
                             c._dropper_windows)

    v1, a1 = np.empty_like(d1), np.empty_like(d1)
    lay = st.layout
    # A second stepper enters the line's elements one after the other, as a run does (a new node,
    # two local solves, at each), so that the first keeps its element for the parts above.
    mover = CatenaryDynamics(st, c.shape, c.scheme, c.contact_stiffness, c.max_active_set_iterations)
    entered = itertools.cycle([(lay.x[e] + lay.x[e + 1]) / 2
                               for e in range(int(lay.support_nodes[1]), int(lay.support_nodes[-2]))])
    node = int(np.searchsorted(lay.x, step_inputs[0]))
    unit, column, window = np.zeros(st.n_dofs), np.zeros(st.n_dofs), np.empty(2, np.int64)
    unit[lay.dof(node, CONTACT_W)] = 1.0
    parts = {
        "predictor and right-hand side": predict_rhs,
        "solve": lambda: solve_into(*c.factor.factors, c._rhs, d1),
        "active set and its response": contact,
        "correction": lambda: kernels.correct(d1, state.displacement, state.velocity, state.acceleration,
                                              c.scheme.beta, c.scheme.gamma, c.scheme.h, v1, a1),
        "compiled step (kernels.step)": lambda: compiled(*args),
        "  of it, passing its arguments": lambda: passing(*args),
        "catenary step (CatenaryDynamics.step)": fresh_step,
        "step repeated at frozen time": lambda: catenary.step(state, *step_inputs),
        "local solve of a contact column": lambda: solve_local_into(*c.factor.factors, unit, node, node, column,
                                                                    window),
        "switch to a new contact element (per switch)": lambda: mover._contact_element(next(entered)),
        WHOLE_SOLVE: lambda rhs=representative_rhs(c): c.factor.solve(rhs),
    }
    return interleaved_medians(parts)


def _does_nothing_with_the_arguments_of(kernel):
    """A compiled function of ``kernel``'s arguments that does nothing: what passing them costs."""
    import inspect
    names = ", ".join(inspect.signature(kernel.py_func).parameters)
    namespace = {}
    exec(f"def does_nothing({names}):\n    return 0", namespace)
    return numba.njit(namespace["does_nothing"])


def interleaved_medians(functions, calls=CALLS_PER_BATCH, batches=BATCHES):
    """Median seconds per call of each of ``functions`` (label -> function), their batches in turns
    (a burst of load on the shared machine then falls on every part alike)."""
    for function in functions.values():
        function()
    per_call = {label: [] for label in functions}
    for _ in range(batches):
        for label, function in functions.items():
            start = time.perf_counter()
            for _ in range(calls):
                function()
            per_call[label].append((time.perf_counter() - start) / calls)
    return {label: statistics.median(times) for label, times in per_call.items()}


def print_split(split, run):
    section(f"2b. Split of the catenary step at {SPEED_KMH:g} km/h (median of {BATCHES} batches of "
            f"{CALLS_PER_BATCH} calls, the parts' batches in turns)")
    whole = split["catenary step (CatenaryDynamics.step)"]
    compiled = split["compiled step (kernels.step)"]
    rows = [(label, f"{t * 1e6:8.1f} us   {t / whole:5.0%}") for label, t in split.items()]
    rows.insert(6, ("Python around it (step - compiled)", f"{(whole - compiled) * 1e6:8.1f} us   "
                                                          f"{(whole - compiled) / whole:5.0%}"))
    switches = run["local_solves_per_step"] / 2  # (a switch to the next element solves one new node's two columns)
    switch_label = "switch to a new contact element (per switch)"
    switch = split[switch_label]
    rows.insert([label for label, _ in rows].index(switch_label) + 1,
                ("  in the run, a step", f"{switches * switch * 1e6:8.1f} us   {switches * switch / whole:5.0%}   "
                                         f"({switches:.3f} switches a step: section 1's local solves / 2)"))
    solve = split[WHOLE_SOLVE]  # (measured in turns with the step, as section 2's solve)
    ratio = whole / (run["solves_per_step"] * solve)
    rows.append(("catenary step / (solves per step x solve)",
                 f"{ratio:8.2f}     ({run['solves_per_step']:.3f} x {solve * 1e6:.1f} us; aim <= "
                 f"{STEP_AIM}: {'reached' if ratio <= STEP_AIM else 'not reached'})"))
    rows.append(("section 1's catenary step in the run / it", f"{run['catenary_in_run_s'] / whole:8.3f}     (its "
                                                               f"switches and slack droppers, and the cache)"))
    rows.append(("the run's step / catenary step", f"{run['us_per_step'] / (whole * 1e6):8.2f}     (the rest: "
                                                     f"pantograph, recording, the loop)"))
    table(rows)
    return ratio


# -- 3. numba against LAPACK and scipy ---------------------------------------------------------

def effective_matrix(catenary):
    """K_eff = c_m M + c_c C + c_k K, the matrix ``catenary.factor`` factorises."""
    st = catenary.structure
    c_m, c_c, c_k = catenary.scheme.effective_coefficients()
    k_eff = c_m * st.mass + c_k * st.stiffness
    damping = st.damping()
    if damping is not None:
        k_eff = k_eff + c_c * damping
    return sp.csr_matrix(k_eff)


def half_bandwidth(matrix):
    coo = matrix.tocoo()
    return int(np.max(np.abs(coo.row - coo.col)))


def upper_banded(matrix, u):
    """LAPACK upper banded storage: ab[u + i - j, j] = A[i, j] for j - u <= i <= j."""
    n = matrix.shape[0]
    ab = np.zeros((u + 1, n))
    for k in range(u + 1):
        ab[u - k, k:] = matrix.diagonal(k)
    return ab


def compare_solvers(catenary):
    k_eff = effective_matrix(catenary)
    u = half_bandwidth(k_eff)
    cholesky = scipy.linalg.cholesky_banded(upper_banded(k_eff, u), lower=False)
    rhs = representative_rhs(catenary)

    def lapack_solve():
        x, info = lapack.dpbtrs(cholesky, rhs, lower=0)
        return x

    x_block, x_lapack = catenary.factor.solve(rhs), lapack_solve()
    return {
        "half_bandwidth": u,
        "difference": relative_difference(x_block, x_lapack),
        "residual": relative_difference(k_eff @ x_block, rhs),
        "numba_s": median_seconds_per_call(lambda: catenary.factor.solve(rhs)),
        "other_s": median_seconds_per_call(lapack_solve),
    }


def compare_mass_products(catenary):
    """The compiled product of the mass matrix in chain storage (the step's) against scipy's CSR."""
    mass = sp.csr_matrix(catenary.structure.mass)
    n = mass.shape[0]
    matrix = chains.by_chains(mass)
    x = np.random.default_rng(1).standard_normal(n)
    out, work = np.zeros(n), np.empty((2, n + 2 * chains.PAD))
    chains.multiply_into(matrix, x, work, out)
    return {
        "stored": f"{matrix.pairs.shape[0]} pair streams + {matrix.point_values.size} points",
        "difference": relative_difference(out, mass @ x),
        "numba_s": median_seconds_per_call(lambda: chains.multiply_into(matrix, x, work, out)),
        "other_s": median_seconds_per_call(lambda: mass @ x),
    }


def agrees(comparison):
    return comparison["difference"] <= AGREEMENT


def print_comparisons(solvers, products):
    section(f"3. numba against LAPACK / scipy (median of {BATCHES} batches of {CALLS_PER_BATCH} calls)")
    rows = [("", f"{'numba':>9} {'other':>9} {'speed-up':>9}  agreement (rel.)")]
    for label, c in ((f"solve: block-tridiagonal vs dpbtrs (u={solvers['half_bandwidth']})", solvers),
                     (f"M x: chains ({products['stored']}) vs CSR M @ x", products)):
        rows.append((label, f"{c['numba_s'] * 1e6:7.1f}us {c['other_s'] * 1e6:7.1f}us "
                            f"{c['other_s'] / c['numba_s']:8.2f}x  {c['difference']:.1e} "
                            f"{'ok' if agrees(c) else 'MISMATCH'}"))
    table(rows)
    print(f"  (residual of the block solve |K_eff x - b|/|b|: {solvers['residual']:.1e})")


# -- 4. peak memory ----------------------------------------------------------------------------

def child_peak_mib(flag: str) -> float:
    """Run this file with ``flag`` in a child process: the peak it prints [MiB] (``sweep_throughput.own_peak_kib``)."""
    child = subprocess.run([sys.executable, os.path.abspath(__file__), flag],
                           env={**os.environ, **SINGLE_THREAD}, check=True, capture_output=True, text=True)
    return int(child.stdout.split()[-1]) / 1024.0


def child_full_run():
    simulate(catenary_defaults(), pantograph_parameters())
    print(sweep_throughput.own_peak_kib())


def measure_peak_memory():
    return child_peak_mib(CHILD_FLAG)


def print_peak_memory(peak_mib):
    section(f"4. Peak memory of one full {SPEED_KMH:g} km/h run, 10 spans (child process, its own peak RSS)")
    table([("peak RSS", f"{peak_mib:8.0f} MiB   target < {PEAK_TARGET_MIB:.0f} MiB: "
                        f"{'PASS' if peak_mib < PEAK_TARGET_MIB else 'FAIL'}")])


# -- 5. co-simulation ---------------------------------------------------------------------------

COSIM_TARGET_RATIO = 1.5
COSIM_AIM_RATIO = 1.25   # issue 14, reported
COSIM_PAIRS = 9  # the ratio of one pair moves by +-0.15 on this machine; the median of nine is steadier
SCENARIO = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scenarios", "en50318_250kmh.ssd")


def measure_cosim():
    """Standalone and co-simulated runs in turns (the machine's speed drifts), COSIM_PAIRS pairs.

    Both sides whole: the standalone from its parameters (model build, static contact,
    time loop) and the co-simulation from the scenario (loading and instantiating the
    FMUs, initialization, time loop), results kept in memory on both sides. A short
    co-simulated run first loads the FMUs' numba caches, as warm_up() does for the
    standalone kernels.
    """
    import master
    master.simulate(SCENARIO, stop_time=0.05)
    pairs = []
    for _ in range(COSIM_PAIRS):
        start = time.perf_counter()
        standalone = simulate(catenary_defaults(), pantograph_parameters())
        standalone_whole = time.perf_counter() - start
        summary = master.simulate(SCENARIO)
        pairs.append({"standalone_s": standalone_whole, "standalone_loop_s": standalone.wall_time_s,
                      "cosim_s": summary.wall_time_s,
                      "cosim_loop_s": summary.time_loop_s,
                      "steps": summary.steps, "standalone_steps": standalone.steps,
                      "iterations_mean": summary.iterations_per_step_mean,
                      "iterations_max": summary.iterations_per_step_max, "rejected": summary.rejected_steps,
                      "replayed": summary.replayed_steps})
    return {
        "pairs": pairs,
        "overhead_per_step_s": statistics.median(p["cosim_loop_s"] / p["steps"]
                                                 - p["standalone_loop_s"] / p["standalone_steps"] for p in pairs),
        "stubs": fmi_overhead.measure(),
        "ratio": statistics.median(p["cosim_s"] / p["standalone_s"] for p in pairs),
        "loop_ratio": statistics.median(p["cosim_loop_s"] / p["standalone_loop_s"] for p in pairs),
        "cosim_s": statistics.median(p["cosim_s"] for p in pairs),
        "standalone_s": statistics.median(p["standalone_s"] for p in pairs),
    }


def print_cosim(cosim):
    section(f"5. Co-simulated {SPEED_KMH:g} km/h run: FMUs through the master, against the standalone run "
            f"({COSIM_PAIRS} pairs, in turns)")
    pairs = cosim["pairs"]
    first = pairs[0]
    ratio = cosim["ratio"]
    table([("standalone, whole run", f"{cosim['standalone_s']:8.3f} s   (runs: "
                                     + ", ".join(f"{p['standalone_s']:.3f}" for p in pairs) + " s)"),
           ("co-simulation, whole run", f"{cosim['cosim_s']:8.3f} s   (runs: "
                                        + ", ".join(f"{p['cosim_s']:.3f}" for p in pairs) + " s; "
                                        f"{first['steps']} steps, standalone {first['standalone_steps']})"),
           ("ratio, whole runs", f"{ratio:8.2f}x   (pairs: " + ", ".join(f"{p['cosim_s'] / p['standalone_s']:.2f}"
                                                                        for p in pairs)
                                 + f")   target <= {COSIM_TARGET_RATIO}: "
                                   f"{'PASS' if ratio <= COSIM_TARGET_RATIO else 'FAIL'}"),
           ("ratio, time loops only", f"{cosim['loop_ratio']:8.2f}x   (per step: co-simulation "
                                      f"{first['cosim_loop_s'] / first['steps'] * 1e6:.0f} us, standalone "
                                      f"{first['standalone_loop_s'] / first['standalone_steps'] * 1e6:.0f} us)"),
           ("overhead per step", f"{cosim['overhead_per_step_s'] * 1e6:8.1f} us   (co-simulated less standalone time "
                                 f"loop per step, median of the pairs; within 1.25x the standalone run: "
                                 f"{(COSIM_AIM_RATIO - 1) * first['standalone_loop_s'] / first['standalone_steps'] * 1e6:.0f}"
                                 f" us)"),
           ("iterations per step", f"{first['iterations_mean']:8.3f} mean, {first['iterations_max']} max, "
                                   f"{first['rejected']} rejected steps, {first['replayed']} replayed")])
    fmi_overhead.report(cosim["stubs"], table)
    return ratio


# -- 6. the pantograph–vehicle model alone ------------------------------------------------------

MULTIBODY_AIM_US = 50.0
MULTIBODY_CATENARY_SHARE_AIM = 1 / 3   # the multibody FMU must not dominate a co-simulation (issue 11)
MULTIBODY_STEPS = 2000
MULTIBODY_SCENARIO = os.path.join(os.path.dirname(SCENARIO), "multibody_160kmh.ssd")


def measure_multibody_model():
    """Median over BATCHES runs of MULTIBODY_STEPS steps under a varying contact force, and the parts."""
    import itertools

    from pantograph_fmu import step_kernel
    from pantograph_fmu.multibody.pantograph import default_parameters
    from pantograph_fmu.vehicle import step as vehicle_step
    from pantograph_fmu.vehicle_model import INPUTS, PantographVehicleModel
    from modelkit.integrators import GeneralizedAlpha

    model = PantographVehicleModel.from_parameters(default_parameters(), log=None)
    _same_arguments = _same_arguments_kernel()
    h = 1e-3
    loads = [{**dict.fromkeys(INPUTS, 0.0), "contact_force_N": 110.0 + 10.0 * np.sin(0.01 * i),
              "lateral_position_m": 0.2 * np.sin(0.005 * i)} for i in range(MULTIBODY_STEPS)]
    start_state = model.initial_state(loads[0], 0.0)

    def run_steps():
        state = start_state
        for i, load in enumerate(loads):
            state = model.step(state, load, i * h, h)
            model.outputs(state)
        return state

    run_steps()                                     # loads the numba caches
    per_step = []
    for _ in range(BATCHES):
        begin = time.perf_counter()
        state = run_steps()
        per_step.append((time.perf_counter() - begin) / MULTIBODY_STEPS)
    scheme = GeneralizedAlpha.named("hht", h, model.hht_alpha)
    u = model.pantograph.inputs(110.0)
    pose, velocity = model.base_motion(state.vehicle)
    rails = model.rail_heights_m(model.position_m(state.time_s, state.start_time_s))
    wheelsets = 100.0 + model.vehicle.leading_wheelset_ahead_m - model.vehicle.wheel_delay_m[::2]
    # two states in turns: each step is from another state than the last (a repeat reuses its vehicle part)
    starts = itertools.cycle((state, model.step(state, loads[1], state.time_s, h)))

    def fresh_step():
        start = next(starts)
        return model.step(start, loads[0], start.time_s, h)

    arguments = model.kernel_arguments(state, loads[0], state.time_s, h)
    parts = interleaved_medians({      # in turns: a burst of load falls on every part alike
        "fresh_s": fresh_step,
        "kernel_s": lambda: step_kernel.model_step(*arguments),
        "arguments_s": lambda: _same_arguments(*arguments),
        "repeated_s": lambda: model.step(state, loads[0], state.time_s, h),
        "pantograph_s": lambda: model.stepper.step(state.pantograph, h, u, base_pose=pose, base_velocity=velocity),
        "vehicle_s": lambda: vehicle_step(model.vehicle, scheme, state.vehicle, rails),
        "track_s": lambda: model.rail_heights_m(100.0),
        "harmonic_sum_s": lambda: model.track.heights_m(wheelsets),
        "outputs_s": lambda: model.outputs(state)})
    return {"step_s": statistics.median(per_step), **parts}


def _same_arguments_kernel():
    """A compiled function of step_kernel.model_step's arguments that does nothing: the cost of passing them."""
    import inspect

    from pantograph_fmu import step_kernel
    names = ", ".join(inspect.signature(step_kernel.model_step.py_func).parameters)
    namespace = {}
    exec(f"def same_arguments({names}):\n    return 0", namespace)
    return numba.njit(namespace["same_arguments"])


def print_multibody_model(m, run):
    section(f"6. Pantograph-vehicle model alone, everything on, 1 ms steps (median of {BATCHES} runs of "
            f"{MULTIBODY_STEPS} steps; the parts: {BATCHES} batches of {CALLS_PER_BATCH} calls, in turns)")
    us = {k: v * 1e6 for k, v in m.items()}
    share = us["step_s"] / run["us_per_step"]
    table([("one step with outputs", f"{us['step_s']:8.1f} us   aim <= {MULTIBODY_AIM_US:g} us: "
                                     f"{'reached' if us['step_s'] <= MULTIBODY_AIM_US else 'not reached'}"),
           ("  against the catenary's step", f"{share:8.2f}     (section 1's cost per step, "
                                             f"{run['us_per_step']:.0f} us; aim <= {MULTIBODY_CATENARY_SHARE_AIM:.2f}: "
                                             f"{'reached' if share <= MULTIBODY_CATENARY_SHARE_AIM else 'not reached'})"),
           ("one step from a state of the run", f"{us['fresh_s']:8.1f} us"),
           ("  the compiled call (step_kernel)", f"{us['kernel_s']:8.1f} us   (vehicle, pantograph, roll, base "
                                                 "load, outputs)"),
           ("    of which passing its arguments", f"{us['arguments_s']:8.1f} us   (a compiled function of the same "
                                                  "arguments that does nothing)"),
           ("  the Python around it", f"{us['fresh_s'] - us['kernel_s']:8.1f} us   (inputs, the call's arguments, "
                                      "the state)"),
           ("a step repeated from the same state", f"{us['repeated_s']:8.1f} us   (the vehicle's part and the "
                                                   "pantograph's first LU reused)"),
           ("the pantograph's step alone", f"{us['pantograph_s']:8.1f} us   (multibody.integrator.Stepper.step, "
                                           "its own call and State)"),
           ("the vehicle's step alone", f"{us['vehicle_s']:8.1f} us   (vehicle.step, its own call and "
                                        "VehicleState)"),
           ("track heights at the wheelsets", f"{us['track_s']:8.1f} us   (tabulated, from Python; the "
                                              f"harmonic sum it replaces: {us['harmonic_sum_s']:.1f} us)"),
           ("outputs (the dict from the state)", f"{us['outputs_s']:8.1f} us")])


# -- 7. the multibody scenario -------------------------------------------------------------------

def measure_multibody_scenario():
    import master
    summary = master.simulate(MULTIBODY_SCENARIO)
    return {"wall_s": summary.wall_time_s, "loop_s": summary.time_loop_s,
            "simulated_s": summary.end_time - summary.start_time, "steps": summary.steps,
            "iterations_mean": summary.iterations_per_step_mean}


def print_multibody_scenario(run, cosim, model):
    section("7. scenarios/multibody_160kmh.ssd: 600 m at 160 km/h through the master (one run)")
    cosim_steps = cosim["pairs"][0]["steps"]
    en50318_rtf = cosim["cosim_s"] / (cosim_steps * 1e-3)
    loop_per_step = run["loop_s"] / run["steps"]
    table([("whole run", f"{run['wall_s']:8.3f} s   ({run['steps']} steps, "
                         f"{run['iterations_mean']:.3f} iterations per step)"),
           ("real-time factor", f"{run['wall_s'] / run['simulated_s']:8.3f}     (EN 50318 co-simulation of "
                                f"section 5: {en50318_rtf:.3f})"),
           ("cost per step", f"{loop_per_step * 1e6:8.0f} us   (model step of section 6: "
                             f"{model['step_s'] * 1e6:.0f} us, {model['step_s'] / loop_per_step:.0%} of it)")])


# -- 8. scale -------------------------------------------------------------------------------------

SCALE_SPANS = (10, 20, 40, 80)
SCALE_SPEED_KMH = 300.0
SCALE_STEPS = 60      # steps per batch
SCALE_PEAK_TARGET_MIB = 1024.0  # hard, the 80-span line


def scale_catenary(n_spans):
    return catenary_fmu.build(catenary_defaults().with_overrides({"geometry.n_spans": n_spans}))


def measure_scale():
    """Cost per standalone step at 300 km/h against the number of spans: BATCHES batches of
    SCALE_STEPS steps from static contact at the third support (the first batch also warms up)."""
    rows = []
    for n_spans in SCALE_SPANS:
        catenary = scale_catenary(n_spans)
        lay = catenary.structure.layout
        x_start = float(lay.x[lay.support_nodes[2]])
        pantograph_steps(catenary, SCALE_SPEED_KMH, x_start, SCALE_STEPS)
        per_step = []
        solves = catenary.n_solves
        for _ in range(BATCHES):
            begin = time.perf_counter()
            pantograph_steps(catenary, SCALE_SPEED_KMH, x_start, SCALE_STEPS)
            per_step.append((time.perf_counter() - begin) / SCALE_STEPS)
        rows.append({"spans": n_spans, "dofs": catenary.structure.n_dofs, "step_s": statistics.median(per_step),
                     "solves_per_step": (catenary.n_solves - solves) / (BATCHES * SCALE_STEPS)})
        del catenary
    return rows


def child_scale_run():
    """The 80-span line built and stepped; prints its own peak RSS [KiB]."""
    catenary = scale_catenary(SCALE_SPANS[-1])
    lay = catenary.structure.layout
    pantograph_steps(catenary, SCALE_SPEED_KMH, float(lay.x[lay.support_nodes[2]]), 5 * SCALE_STEPS)
    print(sweep_throughput.own_peak_kib())


def measure_scale_memory():
    return child_peak_mib(SCALE_CHILD_FLAG)


def print_scale(rows, peak_mib):
    section(f"8. Scale: standalone steps at {SCALE_SPEED_KMH:g} km/h against the number of spans "
            f"(median of {BATCHES} batches of {SCALE_STEPS} steps)")
    first = rows[0]
    lines = [("spans", f"{'unknowns':>9} {'us/step':>9} {'us/1000 unknowns':>17} {'solves/step':>12} "
                       f"{'step / 10-span step':>20}")]
    for r in rows:
        lines.append((f"{r['spans']}", f"{r['dofs']:9d} {r['step_s'] * 1e6:9.1f} {r['step_s'] * 1e9 / r['dofs']:17.2f} "
                                       f"{r['solves_per_step']:12.3f} {r['step_s'] / first['step_s']:20.2f}"))
    lines.append((f"peak memory, {SCALE_SPANS[-1]} spans", f"{peak_mib:9.0f} MiB (build and {5 * SCALE_STEPS} "
                                                           f"steps; target < {SCALE_PEAK_TARGET_MIB:.0f} MiB: "
                                                           f"{'PASS' if peak_mib < SCALE_PEAK_TARGET_MIB else 'FAIL'})"))
    table(lines)


# -- 9. the multi-domain scenario ----------------------------------------------------------------

MULTIDOMAIN_SCENARIO = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scenarios",
                                    "multidomain_160kmh.ssd")
MULTIDOMAIN_RTF_TARGET = 0.5


def measure_multidomain_scenario():
    """The four-FMU run (600 m at 160 km/h), with the time spent in each FMU's calls in the time loop:
    every FMI call of the master goes through ``master.fmi2.Slave._call``, timed per component
    (``fmi_overhead.counted_run``); the master's own share is the rest of the time loop, less what
    the timing itself costs."""
    import master
    master.simulate(MULTIDOMAIN_SCENARIO, stop_time=0.05)   # the FMUs' numba caches loaded
    counted = fmi_overhead.counted_run(MULTIDOMAIN_SCENARIO, None)
    summary = counted["summary"]
    return {"wall_s": summary.wall_time_s, "init_s": summary.initialization_time_s, "loop_s": counted["loop_s"],
            "simulated_s": summary.end_time - summary.start_time, "steps": summary.steps,
            "iterations_mean": summary.iterations_per_step_mean, "spent_s": counted["by_component_s"],
            "calls": counted["calls_by_component"], "timing_s": counted["timing_s"]}


def print_multidomain_scenario(run):
    rtf = run["wall_s"] / run["simulated_s"]
    section("9. scenarios/multidomain_160kmh.ssd: four FMUs, iterated, 600 m at 160 km/h (one run; the time "
            "in each FMU's FMI calls in the time loop)")
    whole, loop, steps = run["wall_s"], run["loop_s"], run["steps"]
    rows = [("whole run", f"{whole:8.3f} s   ({steps} steps, {run['iterations_mean']:.3f} iterations per "
                          f"step, initialization {run['init_s']:.2f} s)"),
            ("real-time factor", f"{rtf:8.3f}     target <= {MULTIDOMAIN_RTF_TARGET}: "
                                 f"{'PASS' if rtf <= MULTIDOMAIN_RTF_TARGET else 'FAIL'} (the published "
                                 "co-simulation: about 300)"),
            ("time loop", f"{loop:8.3f} s   {loop / steps * 1e6:6.0f} us per step")]
    for name, seconds in sorted(run["spent_s"].items(), key=lambda item: -item[1]):
        rows.append((f"  {name}", f"{seconds:8.3f} s   {seconds / loop:5.1%}   "
                                  f"{seconds / steps * 1e6:6.0f} us per step, "
                                  f"{run['calls'][name] / steps:.1f} FMI calls per step"))
    own = loop - sum(run["spent_s"].values()) - run["timing_s"]
    rows.append(("  master (the rest)", f"{own:8.3f} s   {own / loop:5.1%}   {own / steps * 1e6:6.0f} us per step   "
                                        f"(less the timing's own {run['timing_s'] / steps * 1e6:.0f} us per step)"))
    table(rows)
    return rtf


# -- main --------------------------------------------------------------------------------------

def main():
    started = time.perf_counter()
    print_machine()
    warm_up()
    run = measure_standalone()
    print_standalone(run)

    catenary = catenary_fmu.build(catenary_defaults())
    floor = measure_floor(catenary, run)
    print_floor(floor)
    step_ratio = print_split(measure_split(catenary), run)

    solvers, products = compare_solvers(catenary), compare_mass_products(catenary)
    print_comparisons(solvers, products)

    peak_mib = measure_peak_memory()
    print_peak_memory(peak_mib)

    cosim = measure_cosim()
    cosim_ratio = print_cosim(cosim)

    multibody = measure_multibody_model()
    print_multibody_model(multibody, run)
    print_multibody_scenario(measure_multibody_scenario(), cosim, multibody)

    scale_peak_mib = measure_scale_memory()
    print_scale(measure_scale(), scale_peak_mib)

    multidomain_rtf = print_multidomain_scenario(measure_multidomain_scenario())

    sweep_ok = sweep_throughput.report(sweep_throughput.measure(), section, table)

    rtf_ok = run["rtf"] <= RTF_TARGET
    peak_ok = peak_mib < PEAK_TARGET_MIB and scale_peak_mib < SCALE_PEAK_TARGET_MIB
    cosim_ok = cosim_ratio <= COSIM_TARGET_RATIO
    comparisons_ok = agrees(solvers) and agrees(products)
    print(f"\nRTF {run['rtf']:.3f} (target {RTF_TARGET}: {'PASS' if rtf_ok else 'FAIL'}, "
          f"aim {RTF_AIM}: {'reached' if run['rtf'] <= RTF_AIM else 'not reached'}); "
          f"floor ratio {floor['ratio']:.1f}; catenary step {step_ratio:.2f}x its solves "
          f"(aim {STEP_AIM}: {'reached' if step_ratio <= STEP_AIM else 'not reached'}); "
          f"solve speed-up vs LAPACK {solvers['other_s'] / solvers['numba_s']:.2f}x; "
          f"M x speed-up vs CSR {products['other_s'] / products['numba_s']:.2f}x; "
          f"peak {peak_mib:.0f} MiB (target {PEAK_TARGET_MIB:.0f}), {SCALE_SPANS[-1]} spans "
          f"{scale_peak_mib:.0f} MiB (target {SCALE_PEAK_TARGET_MIB:.0f}): {'PASS' if peak_ok else 'FAIL'}; "
          f"co-simulation {cosim_ratio:.2f}x standalone (target {COSIM_TARGET_RATIO}x: "
          f"{'PASS' if cosim_ok else 'FAIL'}); multi-domain RTF {multidomain_rtf:.2f} (target "
          f"{MULTIDOMAIN_RTF_TARGET}: {'PASS' if multidomain_rtf <= MULTIDOMAIN_RTF_TARGET else 'FAIL'})"
          + ("" if comparisons_ok else "; comparison MISMATCH")
          + f"; sweep memory and runs: {'PASS' if sweep_ok else 'FAIL'}")
    print(f"(benchmark took {time.perf_counter() - started:.0f} s)")
    return 0 if rtf_ok and peak_ok and cosim_ok and comparisons_ok and sweep_ok else 1


if __name__ == "__main__":
    if CHILD_FLAG in sys.argv[1:]:
        child_full_run()
    elif SCALE_CHILD_FLAG in sys.argv[1:]:
        child_scale_run()
    else:
        sys.exit(main())

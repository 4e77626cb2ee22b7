"""Standalone run: catenary and pantograph coupled strongly in one time loop, one process, no FMI.

Within each step the pantograph's head response to the contact force (its
predictor and compliance) is handed to the catenary's active-set solve, so the
contact force, the dropper states and both models' end-of-step states are
those of the monolithic system. This is the reference the co-simulation must
reproduce.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pandas as pd

import catenary_fmu
from catenary_fmu.static_contact import StaticContactSolver
from catenary_fmu.geometry import CONTACT_W
from modelkit.integrators import GeneralizedAlpha
from pantograph_fmu import lumped_kernel as kernel
from pantograph_fmu.lumped import LumpedPantograph, PantographDynamics


@dataclass
class RunResult:
    history: pd.DataFrame          # one row per time step, first column "time"
    wall_time_s: float
    simulated_time_s: float
    steps: int
    banded_solves: int             # whole solves of the catenary's effective matrix
    local_solves: int              # local ones (its contact and dropper columns, solve_local_into)
    support_positions_m: np.ndarray
    span_length_m: float
    n_spans: int
    time_step_s: float


def support_column(i: int) -> str:
    return f"uplift_support_{i}_m"


def static_contact(catenary, pantograph: LumpedPantograph, x_track: float):
    """Catenary and pantograph in static contact at ``x_track``: (force, catenary displacement, pantograph q)."""
    contact, q = StaticContactSolver(catenary).with_pantograph(x_track, pantograph)
    return contact.force_N, contact.displacement, q


def simulate(catenary_params, pantograph_params, progress: bool = False) -> RunResult:
    """Run the pantograph from its start position to the last support of the catenary."""
    catenary = catenary_fmu.build(catenary_params)
    model = LumpedPantograph.from_parameters(pantograph_params)
    scheme = GeneralizedAlpha.named(pantograph_params["solver.integrator"], catenary.scheme.h,
                                    pantograph_params["solver.hht_alpha"])
    pantograph = PantographDynamics(model, scheme)
    lay = catenary.structure.layout
    speed = pantograph_params["run.speed_kmh"] / 3.6
    x_start = pantograph_params["run.start_position_m"]
    x_end = lay.x[lay.support_nodes[-1]]
    if not lay.x[0] <= x_start < x_end:
        raise ValueError(f"run.start_position_m = {x_start} m must lie between the first anchor "
                         f"({lay.x[0]:.1f} m) and the last support ({x_end:.1f} m)")
    h = catenary.scheme.h
    n_steps = int(np.floor((x_end - x_start) / (speed * h) + 1e-9))

    # Strongly coupled, this solver solves the initialization loop itself: the exact static contact,
    # whatever initial.use_contact_force_input asks of the FMU (how the FMU starts where a master does not).
    force, displacement, q = static_contact(catenary, model, x_start)
    cat_state = catenary.state_at_rest(displacement, contact_force=force, contact_position=x_start)
    # The pantograph's state (position, velocity, acceleration) and its free step, stepped in place.
    motion, free = np.concatenate([q, np.zeros(4)]), np.empty(kernel.STATE)  # at rest: no velocity, no acceleration

    static = catenary.shape.displacement
    arm_dofs = lay.dof(catenary.structure.arm_nodes, CONTACT_W)
    static_arms = static[arm_dofs]
    # in the order kernel.finish_record_and_predict writes a row, the arm uplifts last
    columns = ["time", "position_m", "contact_force_N", "wire_height_m", "uplift_contact_m",
               "lateral_position_m", "head_height_m", "frame_height_m", "active_set_iterations",
               *(support_column(k) for k in range(arm_dofs.size))]
    record = np.empty((n_steps + 1, len(columns)))
    wire = catenary.wire_height(displacement, x_start)
    record[0] = (0.0, x_start, force, wire, wire - catenary.wire_height(static, x_start),
                 catenary.lateral_position(displacement, x_start), q[0], q[1], 0,
                 *(displacement[arm_dofs] - static_arms))
    table, compliance = pantograph.table, pantograph.head_compliance
    kernel.free_step(table, motion, force, kernel.NO_EXTERNAL, kernel.NO_EXTERNAL, free)
    head_free = float(free[0])
    steps = range(1, n_steps + 1)
    if progress:
        from tqdm import tqdm
        steps = tqdm(steps, desc=f"{pantograph_params['run.speed_kmh']:g} km/h", unit="step", leave=False)
    start = time.perf_counter()
    for i in steps:
        x = x_start + speed * h * i
        cat_state, contact = catenary.step(cat_state, x, head_free, compliance)
        head_free = kernel.finish_record_and_predict(
            table, motion, free, contact.force_N, record, i, i * h, x, contact.wire_height_m, contact.uplift_m,
            contact.lateral_position_m, contact.iterations, cat_state.displacement, arm_dofs, static_arms)
    wall = time.perf_counter() - start
    history = pd.DataFrame(record, columns=columns)
    history["active_set_iterations"] = history["active_set_iterations"].astype(int)
    return RunResult(history=history, wall_time_s=wall, simulated_time_s=n_steps * h, steps=n_steps,
                     banded_solves=catenary.n_solves,
                     local_solves=catenary.n_local_solves, support_positions_m=lay.x[lay.support_nodes],
                     span_length_m=lay.span_length, n_spans=lay.n_spans, time_step_s=h)

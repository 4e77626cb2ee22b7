"""The catenary: finite-element model of the EN 50318 reference simple catenary.

Modules, in the order a run uses them: ``parameters`` (the parameter file),
``geometry`` (mesh and numbering), ``assembly`` (element matrices), ``structure``
(the linear structure), ``statics`` (shape finding), ``dynamics`` (time stepping
with slack droppers and the moving contact). :func:`build` chains them; :func:`central_span_presag` reports the shape found.
"""
from __future__ import annotations

from pathlib import Path

from modelkit.numba_caches import key_caches_by_package

key_caches_by_package(Path(__file__).parent)  # before any kernel is imported (see modelkit.numba_caches)

from modelkit.integrators import GeneralizedAlpha

from .dynamics import CatenaryDynamics
from .parameters import check_consistency
from .statics import shape_from_parameters
from .structure import build_structure


def build(p) -> CatenaryDynamics:
    """Structure, static shape and time stepper of the catenary described by parameters ``p``."""
    check_consistency(p)
    structure = build_structure(p)
    shape = shape_from_parameters(structure, p)
    scheme = GeneralizedAlpha.named(p["solver.integrator"], p["solver.time_step_s"], p["solver.hht_alpha"])
    return CatenaryDynamics(structure, shape, scheme, p["contact.penalty_stiffness_N_per_m"],
                            p["solver.max_active_set_iterations"])


def central_span_presag(p) -> dict:
    """Dropper lengths of the central span (index n_spans // 2) that shape finding gives, and its residual.

    >>> from catenary_fmu.parameters import default_parameters
    >>> presag = central_span_presag(default_parameters())
    >>> [round(length) for length in presag["dropper_lengths_mm"]], presag["iterations"]
    ([993, 806, 644, 548, 515, 548, 644, 806, 993], 1)
    """
    check_consistency(p)
    shape = shape_from_parameters(build_structure(p), p)
    per_span = len(p["geometry.dropper_positions_m"])
    span = p["geometry.n_spans"] // 2
    lengths_m = shape.dropper_lengths[per_span * span: per_span * (span + 1)]
    return {"dropper_lengths_mm": [1e3 * float(length) for length in lengths_m],
            "max_presag_error_mm": 1e3 * shape.max_error_m,
            "iterations": int(shape.iterations)}

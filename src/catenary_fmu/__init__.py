"""The catenary: finite-element model of the EN 50318 reference simple catenary.

Modules, in the order a run uses them: ``parameters`` (the parameter file),
``geometry`` (mesh and numbering), ``assembly`` (element matrices), ``structure``
(the linear structure), ``statics`` (shape finding), ``dynamics`` (time stepping
with slack droppers and the moving contact). :func:`build` chains them.
"""
from __future__ import annotations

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

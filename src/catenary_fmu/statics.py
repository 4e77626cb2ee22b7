"""Static equilibrium and shape finding (dropper lengths for a prescribed contact-wire pre-sag).

The unknowns of the shape finding are the unstretched dropper lengths and the
force-free positions of the steady arms; the targets are the contact-wire
heights at every dropper clamp (the pre-sag parabola) and at every registration
point (the nominal height). Each iteration recomputes the static equilibrium
under gravity and tension and corrects the unknowns by the height errors
through the exact influence (Jacobian) matrix, until the largest error is below
the tolerance. The model is linear while every dropper is in tension, so one
correction normally suffices; a dropper found slack is an error.

>>> from catenary_fmu.parameters import default_parameters
>>> from catenary_fmu.structure import build_structure
>>> shape = find_shape(build_structure(default_parameters().with_overrides({"geometry.n_spans": 3})))
>>> shape.max_error_m < 2e-4
True
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from modelkit.errors import ModelError

from .blocksolve import BlockTridiagonal
from .geometry import CONTACT_W
from .structure import Structure


class ShapeFindingError(ModelError, RuntimeError):
    """The static shape cannot be found (no convergence, or a dropper would be slack)."""


@dataclass
class StaticShape:
    displacement: np.ndarray      # static equilibrium without pantograph [m, rad]
    dropper_preload: np.ndarray   # k_d (system height - unstretched length) per dropper [N]
    arm_offset: np.ndarray        # transverse offset of each arm's force-free position [m]
    dropper_lengths: np.ndarray   # clamp-to-clamp length at equilibrium [m]
    dropper_tension: np.ndarray   # static dropper force [N]
    max_error_m: float
    iterations: int
    stiffness_factor: BlockTridiagonal  # of the static stiffness, for further static solves

    def static_response(self, load: np.ndarray) -> np.ndarray:
        """Static displacement caused by an additional ``load`` (linear while every dropper pulls)."""
        return self.stiffness_factor.solve(load)

    def constant_load(self, structure: Structure) -> np.ndarray:
        """Gravity plus the dropper and steady-arm pre-loads that realise this shape."""
        return (structure.gravity_load + structure.dropper_pattern() @ self.dropper_preload
                + structure.arm_pattern() @ self.arm_offset)


def factorize(matrix) -> BlockTridiagonal:
    """Factorisation of a symmetric positive-definite catenary matrix."""
    return BlockTridiagonal(matrix)


def solve(factor: BlockTridiagonal, rhs) -> np.ndarray:
    return factor.solve(rhs)


def presag_targets(structure: Structure, presag: float) -> np.ndarray:
    """Contact-wire target heights at the dropper clamps: a parabola with ``presag`` at mid-span."""
    lay = structure.layout
    xi = np.mod(lay.x[lay.dropper_nodes], lay.span_length) / lay.span_length
    return -presag * 4.0 * xi * (1.0 - xi)


def find_shape(structure: Structure, presag: float = 0.0, tolerance: float = 2e-4,
               max_iterations: int = 50) -> StaticShape:
    lay = structure.layout
    factor = factorize(structure.stiffness)
    loads = sp.hstack([structure.dropper_pattern(), structure.arm_pattern()]).tocsc()  # one column an unknown
    watched = np.concatenate([structure.dropper_bottom, lay.dof(structure.arm_nodes, CONTACT_W)])
    target = np.concatenate([presag_targets(structure, presag), np.zeros(structure.arm_nodes.size)])
    jacobian = factor.solve_columns(loads, watched).T  # heights at the watched unknowns per unit unknown
    base = solve(factor, structure.gravity_load)
    nd = structure.dropper_top.size
    unknowns = np.zeros(nd + structure.arm_nodes.size)
    for iteration in range(1, max_iterations + 1):
        unknowns -= np.linalg.solve(jacobian, base[watched] + jacobian @ unknowns - target)
        error = np.abs(base[watched] + jacobian @ unknowns - target).max()
        if error < tolerance:
            break
    else:
        raise ShapeFindingError(f"shape finding did not reach {tolerance * 1e3:.2f} mm in {max_iterations} "
                                f"iterations (error {error * 1e3:.3f} mm)")
    displacement = base + solve(factor, loads @ unknowns)
    error = np.abs(displacement[watched] - target).max()
    stretch = displacement[structure.dropper_top] - displacement[structure.dropper_bottom]
    tension = unknowns[:nd] + structure.dropper_stiffness * stretch
    if np.any(tension <= 0):
        j = int(np.argmin(tension))
        raise ShapeFindingError(f"dropper {j + 1} (x = {lay.x[lay.dropper_nodes[j]]:.1f} m) would be slack in the "
                                f"static shape (tension {tension[j]:.1f} N): the pre-sag cannot be realised")
    return StaticShape(displacement=displacement, dropper_preload=unknowns[:nd], arm_offset=unknowns[nd:],
                       dropper_lengths=structure.system_height + stretch, dropper_tension=tension,
                       max_error_m=float(error), iterations=iteration, stiffness_factor=factor)


def shape_from_parameters(structure: Structure, p) -> StaticShape:
    return find_shape(structure, p["geometry.presag_m"], p["solver.shape_tolerance_m"],
                      p["solver.shape_max_iterations"])

"""Initial states: the catenary at rest, in static contact with a prescribed pantograph head.

With the head held at ``z_head`` at ``x_track``, the penalty law
``f = k_c (z_head − z_wire)`` (compression only) and the static wire
``z_wire = z_static + c f`` (``c`` the wire's static compliance at the contact
point, droppers taken linear as in the shape) give

    f = k_c (z_head − z_static) / (1 + k_c c)   if z_head > z_static, else 0.

This is the catenary's half of the coupled static contact, which
:meth:`StaticContactSolver.with_pantograph` solves with the pantograph's own
compliance (the standalone solver's start); a co-simulation master reaches the
coupled solution by iterating the two FMUs' initial outputs (see
``src/catenary_fmu/fmu/README.md``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StaticContact:
    force_N: float
    displacement: np.ndarray     # static displacement with the contact force applied
    compliance_m_per_N: float    # static compliance of the wire at the contact point
    static_height_m: float       # height of the wire there without pantograph


class StaticContactSolver:
    """Static contact of one catenary at a given position; the unit-load response is kept per position."""

    def __init__(self, catenary):
        self.catenary = catenary
        self._position: float | None = None
        self._response: np.ndarray | None = None
        self._compliance = 0.0
        self._height = 0.0

    def _prepare(self, x_track: float) -> None:
        if self._position == x_track:
            return
        cat = self.catenary
        dofs, shape = cat.contact_interpolation(x_track)
        unit = np.zeros(cat.structure.n_dofs)
        unit[dofs] = shape
        self._response = cat.shape.static_response(unit)
        self._compliance = float(shape @ self._response[dofs])
        self._height = float(shape @ cat.shape.displacement[dofs])
        self._position = x_track

    def with_pantograph(self, x_track: float, pantograph) -> tuple[StaticContact, np.ndarray]:
        """Static contact with a pantograph of its own static compliance (``pantograph.static_contact``
        of ``pantograph_fmu.lumped``: the coupled static contact); also the pantograph's position."""
        self._prepare(x_track)
        force, q = pantograph.static_contact(self._height, self._compliance, self.catenary.contact_stiffness)
        return self._contact(force), q

    def _contact(self, force: float) -> StaticContact:
        return StaticContact(force_N=float(force), displacement=self.catenary.shape.displacement + force * self._response,
                             compliance_m_per_N=self._compliance, static_height_m=self._height)

    def solve(self, x_track: float, head_height: float) -> StaticContact:
        self._prepare(x_track)
        kc = self.catenary.contact_stiffness
        gap = head_height - self._height
        force = kc * gap / (1.0 + kc * self._compliance) if gap > 0.0 else 0.0
        return self._contact(force)

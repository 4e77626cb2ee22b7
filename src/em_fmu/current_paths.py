"""The pantograph–catenary current path as straight segments, and the force and rolling moment
that the path's own field exerts on the head, per ampere squared.

The path (x forward, z up, y to the left; the multibody pantograph's frame)::

      wire, behind ──f I──▶ ● contact ◀──(1−f) I── wire, ahead     (runs at the stagger's slope)
                            │ I / strips, down into each strip
      support ◀── left ─────┴───── right ──▶ support                strip: the head (the force's body)
         │ shunt                                │
         └──────────▶ head support ◀────────────┘                   crossbar at the head pivot E
                            │ upper arm E → B, lower arm B → A, A → roof
                            ▼

Every current is proportional to the train current I, so the force goes with I²: the
functions here take I = 1 A and return N/A² and N·m/A².

>>> from em_fmu.parameters import default_parameters
>>> path = CurrentPath.from_parameters(default_parameters())
>>> force, moment, frame = path.head_load_per_A2(working_height_m=1.7, lateral_position_m=0.0)
>>> force > 0, abs(moment) < 1e-3 * abs(force)   # pushed up; nearly no roll at a central contact
(True, True)
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from catenary_fmu.parameters import default_parameters as catenary_parameters
from pantograph_fmu.multibody.pantograph import configuration, lower_arm_angle_for_height
from pantograph_fmu.multibody.pantograph import default_parameters as multibody_parameters

from .biot_savart import flux_density_T, piece_forces_N
from .table import CATENARY_PARAMETERS, PantographLoad


BODIES = ("wire", "contact", "head", "frame")


@dataclass(frozen=True)
class Segments:
    """Straight current segments: starts and ends (S, 3) [m], currents (S,) [A] from start to end, and
    the body each belongs to (``BODIES``): the contact wire, the contact (wire to strip), the head
    (strips and their carriers, on the head's springs) or the frame (shunts, head support, arms, the
    link down to the roof: everything below the head's springs)."""
    starts_m: np.ndarray
    ends_m: np.ndarray
    currents_A: np.ndarray
    body: np.ndarray

    @property
    def on_head(self) -> np.ndarray:
        return self.body == "head"


def half_shares(lateral_position_m, support_half_span_m, strip_resistance_ohm_per_m, support_resistance_ohm):
    """The shares of a strip's current flowing to its left (+y) and right (−y) support: a current
    divider by the two paths' resistances (strip from the contact to the support, then the support).

    >>> half_shares(0.0, 0.5, 1e-4, 5e-5)
    (0.5, 0.5)
    >>> left, right = half_shares(0.25, 0.5, 1e-4, 0.0)   # lever rule without support resistance
    >>> round(left, 12), round(right, 12)
    (0.75, 0.25)
    """
    to_left = strip_resistance_ohm_per_m * (support_half_span_m - lateral_position_m) + support_resistance_ohm
    to_right = strip_resistance_ohm_per_m * (support_half_span_m + lateral_position_m) + support_resistance_ohm
    return to_right / (to_left + to_right), to_left / (to_left + to_right)


@dataclass(frozen=True)
class CurrentPath:
    """The geometry and the current divider, from the em, multibody and catenary parameter sets."""
    em: object
    multibody: object
    stagger_slope: float           # dy/dx of the contact wire, signed
    # the linkage's points by working height: solving the linkage dominates the cost otherwise
    _arm_points: dict = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def from_parameters(cls, em, multibody=None, catenary=None) -> "CurrentPath":
        multibody = multibody if multibody is not None else multibody_parameters()
        catenary = catenary if catenary is not None else catenary_parameters()
        # the wire runs from +stagger to −stagger (or back) over one span
        stagger_m, span_length_m = (catenary[name] for name in CATENARY_PARAMETERS)
        slope = em["contact_wire.stagger_slope_sign"] * 2 * stagger_m / span_length_m
        return cls(em, multibody, slope)

    def arm_points_m(self, working_height_m: float) -> dict:
        """Head pivot E, knee B, lower-arm pivot A and the contact point (x, z) at a working height."""
        if working_height_m not in self._arm_points:
            c = configuration(self.multibody, lower_arm_angle_for_height(self.multibody, working_height_m))["points"]
            self._arm_points[working_height_m] = {name: c[key] for name, key in (
                ("E", "head_pivot"), ("B", "knee"), ("A", "lower_arm_pivot"), ("contact", "contact"))}
        return self._arm_points[working_height_m]

    def segments(self, working_height_m: float, lateral_position_m: float, current_A: float = 1.0) -> Segments:
        """The whole path at a working height and lateral contact position (at the head's centre line)."""
        p = self.em
        half_span = p["head.support_half_span_m"]
        if not abs(lateral_position_m) < half_span:
            raise ValueError(f"lateral contact position {lateral_position_m} m is not between the strip's "
                             f"supports at +-{half_span} m (head.support_half_span_m)")
        arm = self.arm_points_m(working_height_m)
        x_contact, z_contact = arm["contact"]
        x_pivot, z_pivot = arm["E"]
        z_wire = z_contact + p["contact_wire.wire_axis_above_contact_m"]
        z_strip = z_contact - p["head.strip_current_depth_m"]
        n_strips = p["head.strip_count"]
        strip_x = x_contact + (np.arange(n_strips) - (n_strips - 1) / 2) * p["head.strip_spacing_m"]
        strip_current = current_A / n_strips
        starts, ends, currents, body = [], [], [], []

        def add(start, end, current, on="frame"):
            if np.array_equal(start, end):      # e.g. no gap between wire and strip: no segment (and no 0/0)
                return
            starts.append(start), ends.append(end), currents.append(current), body.append(on)

        # the contact wire: one straight line at the stagger's slope through the contact point
        direction = np.array([1.0, self.stagger_slope, 0.0]) / np.hypot(1.0, self.stagger_slope)
        crossings = [np.array([x, lateral_position_m + self.stagger_slope * (x - x_contact), z_wire]) for x in strip_x]
        behind = crossings[0] - p["contact_wire.piece_length_m"] * direction
        ahead = crossings[-1] + p["contact_wire.piece_length_m"] * direction
        flowing_forward = p["current.fraction_from_behind"] * current_A
        add(behind, crossings[0], flowing_forward, on="wire")
        for k, crossing in enumerate(crossings):
            flowing_forward -= strip_current                   # each strip takes its share here
            add(crossing, crossings[k + 1] if k + 1 < n_strips else ahead, flowing_forward, on="wire")
        support_current = {+1: 0.0, -1: 0.0}
        for crossing in crossings:
            in_strip = np.array([crossing[0], crossing[1], z_strip])
            add(crossing, in_strip, strip_current, on="contact")  # through the contact into the strip
            shares = half_shares(crossing[1], half_span, p["head.strip_resistance_ohm_per_m"], p["head.support_resistance_ohm"])
            for side, share in zip((+1, -1), shares):
                strip_end = np.array([crossing[0], side * half_span, z_strip])
                add(in_strip, strip_end, share * strip_current, on="head")
                # along the carrier's end to the suspension box above the pivot
                add(strip_end, np.array([x_pivot, side * half_span, z_strip]), share * strip_current, on="head")
                support_current[side] += share * strip_current
        for side, current in support_current.items():
            box_top, box_bottom = np.array([x_pivot, side * half_span, z_strip]), np.array([x_pivot, side * half_span, z_pivot])
            add(box_top, box_bottom, current)                  # shunt down the suspension
            add(box_bottom, np.array([x_pivot, 0.0, z_pivot]), current)  # head support to its middle
        chain = [(x_pivot, z_pivot), tuple(arm["B"]), tuple(arm["A"]), (arm["A"][0], 0.0)]  # arms down to the roof
        for (xa, za), (xb, zb) in zip(chain, chain[1:]):
            add(np.array([xa, 0.0, za]), np.array([xb, 0.0, zb]), current_A)
        return Segments(np.array(starts), np.array(ends), np.array(currents), np.array(body))

    def _pieces(self, length_m: float) -> int:
        return max(self.em["numerics.minimum_pieces"], int(np.ceil(length_m / self.em["numerics.piece_length_m"])))

    def forces_on(self, segments: Segments, selected) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The Lorentz force [N] on each piece (N, 3) of the ``selected`` segments in the field of the whole
        path, the pieces' midpoints (N, 3) and their fractions along their segment (N,) with the segment's
        index (N,) (for the virtual work)."""
        radius = self.em["numerics.conductor_radius_m"]
        field = lambda points: flux_density_T(segments.starts_m, segments.ends_m, segments.currents_A, points, radius)
        midpoints, forces, fractions, index = [], [], [], []
        for k in np.flatnonzero(selected):
            pieces = self._pieces(np.linalg.norm(segments.ends_m[k] - segments.starts_m[k]))
            mid, force = piece_forces_N(segments.starts_m[k:k + 1], segments.ends_m[k:k + 1],
                                        segments.currents_A[k:k + 1], pieces, field)
            midpoints.append(mid), forces.append(force)
            fractions.append((np.arange(pieces) + 0.5) / pieces), index.append(np.full(pieces, k))
        return np.concatenate(forces), np.concatenate(midpoints), np.concatenate(fractions), np.concatenate(index)

    def head_force_and_moment(self, segments: Segments, head_centre_m) -> tuple[np.ndarray, np.ndarray]:
        """Total force [N] (3,) on the head's segments in the field of the whole path, and the moment [N·m]
        (3,) about ``head_centre_m``."""
        forces, midpoints, _, _ = self.forces_on(segments, segments.on_head)
        return forces.sum(axis=0), np.cross(midpoints - head_centre_m, forces).sum(axis=0)

    def frame_force(self, working_height_m: float, lateral_position_m: float, current_A: float = 1.0,
                    height_step_m: float = 1e-5) -> float:
        """The frame's load as a vertical force [N] at the head support: Σ F · ∂r/∂h over the pieces of the
        shunts, head support and arms, h the working height with the head's springs frozen. A piece's
        ∂r/∂h interpolates its segment's end points' rates (exact for a rigid straight link); the rates
        are central differences of the linkage's closed form."""
        segments = self.segments(working_height_m, lateral_position_m, current_A)
        on_frame = segments.body == "frame"
        up = self.segments(working_height_m + height_step_m, lateral_position_m, current_A)
        down = self.segments(working_height_m - height_step_m, lateral_position_m, current_A)
        start_rate = (up.starts_m - down.starts_m) / (2 * height_step_m)
        end_rate = (up.ends_m - down.ends_m) / (2 * height_step_m)
        forces, _, fractions, index = self.forces_on(segments, on_frame)
        rates = (1 - fractions)[:, np.newaxis] * start_rate[index] + fractions[:, np.newaxis] * end_rate[index]
        return float(np.einsum("nk,nk->", forces, rates))

    def head_load_per_A2(self, working_height_m: float, lateral_position_m: float) -> PantographLoad:
        """The load per ampere squared at a working height and lateral contact position; the head's
        moment is taken about the head's centre line at the strips' current axis."""
        segments = self.segments(working_height_m, lateral_position_m, current_A=1.0)
        arm = self.arm_points_m(working_height_m)
        centre = np.array([arm["E"][0], 0.0, arm["contact"][1] - self.em["head.strip_current_depth_m"]])
        force, moment = self.head_force_and_moment(segments, centre)
        return PantographLoad(float(force[2]), float(moment[0]), self.frame_force(working_height_m, lateral_position_m))

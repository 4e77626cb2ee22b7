"""The calibration: the free factor that makes the multibody pantograph's static contact force in a steady
wind match the wind-tunnel values (``calibration.*``), by least squares over the measured speeds.

The static contact force is the frictionless static equilibrium of the multibody pantograph
(``pantograph_fmu.multibody``) with its contact strip held at the nominal working height and the
air loads of :mod:`aero_fmu.parts` on its bodies: the middle of the raising and lowering
characteristics, as a static measurement averages them. It is nearly affine in the free factor c
(the loads are linear in it; the head's springs let the frame move a little), F_i ≈ a_i + b_i c:
c is the linear least-squares solution, refined by Gauss-Newton steps on the computed forces.

>>> from aero_fmu.parameters import default_parameters
>>> from pantograph_fmu.multibody.pantograph import default_parameters as multibody_parameters
>>> result = calibrate(default_parameters(), multibody_parameters())
>>> result.within_tolerance, [round(f, 1) for f in result.measured_N]
(True, [124.2, 129.4, 135.4])
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from modelkit.errors import ModelError
from pantograph_fmu.multibody.integrator import static_equilibrium
from pantograph_fmu.multibody.pantograph import build

from .parts import LOADS, configuration_at, part_loads

KMH = 1 / 3.6
# calibration.free_factor -> the keyword of aero_fmu.parts.part_loads it sets
FACTOR_KEYWORDS = {"head_lift": "head_lift_factor", "all_lift": "all_lift_factor"}


class CalibrationError(ModelError, ValueError):
    """The calibration cannot meet the measured forces; the message gives the residuals."""


@dataclass(frozen=True)
class Calibration:
    free_factor: str             # calibration.free_factor: head_lift or all_lift
    factor: float                # the factor found, on the prior coefficient(s)
    head_lift_coefficient: float  # the head's lift coefficient that results
    speeds_kmh: tuple[float, ...]
    measured_N: tuple[float, ...]
    computed_N: tuple[float, ...]
    still_air_N: float           # the static force without wind
    tolerance: float

    @property
    def residuals(self) -> tuple[float, ...]:
        """(computed − measured) / measured at each speed."""
        return tuple((c - m) / m for c, m in zip(self.computed_N, self.measured_N))

    @property
    def within_tolerance(self) -> bool:
        return max(abs(r) for r in self.residuals) <= self.tolerance

    def factors(self) -> dict:
        """The keyword arguments of :func:`aero_fmu.parts.part_loads` for this calibration."""
        return {FACTOR_KEYWORDS[self.free_factor]: self.factor}

    def report(self) -> str:
        lines = [f"calibration ({self.free_factor}): factor {self.factor:.6f} on the prior, head lift coefficient "
                 f"{self.head_lift_coefficient:.6f}; static force in still air {self.still_air_N:.3f} N"]
        lines += [f"  {v:6.1f} km/h: computed {c:8.3f} N, measured {m:6.1f} N, residual {100 * r:+.3f} %"
                  for v, c, m, r in zip(self.speeds_kmh, self.computed_N, self.measured_N, self.residuals)]
        return "\n".join(lines)


class StaticContact:
    """The multibody pantograph's static contact force at its nominal working height under given air loads."""

    def __init__(self, multibody):
        self.pantograph = build(multibody)
        self.height_m = multibody["drive.nominal_working_height_m"]
        self.config = configuration_at(multibody, self.height_m)

    def force_N(self, loads: dict) -> float:
        held = self.pantograph.held_system
        _, lam = static_equilibrium(held, held.reference_q, self.pantograph.inputs(0.0, **loads),
                                    np.array([self.height_m]))
        return float(lam[-1])


def calibrate(p, multibody, contact: StaticContact | None = None) -> Calibration:
    """The calibration of the parameters ``p`` on the multibody pantograph ``multibody`` (parameter sets).

    Raises :class:`CalibrationError` (with the residuals) if a residual exceeds ``calibration.tolerance``."""
    speeds = tuple(float(v) for v in p["calibration.speeds_kmh"])
    measured = tuple(float(f) for f in p["calibration.contact_forces_N"])
    if len(speeds) != len(measured) or not speeds:
        raise CalibrationError(f"calibration.speeds_kmh ({len(speeds)} values) and calibration.contact_forces_N "
                               f"({len(measured)} values) must be equally long and not empty")
    contact = StaticContact(multibody) if contact is None else contact
    kind, leading = p["calibration.free_factor"], p["calibration.knee_leading"]

    def forces(factor: float) -> np.ndarray:
        return np.array([contact.force_N(part_loads(p, multibody, contact.height_m, v * KMH, leading,
                                                    config=contact.config, **{FACTOR_KEYWORDS[kind]: factor}))
                         for v in speeds])

    target = np.array(measured)
    factor, at_zero, at_one = 0.0, forces(0.0), forces(1.0)
    slope = at_one - at_zero
    if not np.any(np.abs(slope) > 1e-9):
        raise CalibrationError(f"the free factor ({kind}) does not move the static contact force: check "
                               f"head.lift_coefficient, head.frontal_area_m2 and the tubes' coefficients")
    computed = at_zero
    for _ in range(5):        # Gauss-Newton on the (nearly affine) forces
        step = float(slope @ (target - computed) / (slope @ slope))
        factor += step
        computed = forces(factor)
        if abs(step) <= 1e-10 * max(1.0, abs(factor)):
            break
    still_air = contact.force_N(dict.fromkeys(LOADS, 0.0))
    head_lift = p["head.lift_coefficient"] * factor
    result = Calibration(kind, factor, head_lift, speeds, measured, tuple(float(f) for f in computed),
                         still_air, p["calibration.tolerance"])
    if not result.within_tolerance:
        raise CalibrationError(f"the calibration misses the measured forces by more than "
                               f"{100 * result.tolerance:g} % (calibration.tolerance):\n{result.report()}")
    return result

"""The electromagnetic force table: the head's vertical force and rolling moment per ampere squared
over working height and lateral contact position, as a CSV file with units and provenance, and its
smooth interpolation.

The file has ``#`` header lines (what it is, units, the parameter values it was built from and
their fingerprint), a column line, then one row per grid point, heights outer, lateral positions
inner. The interpolation is a bicubic interpolating spline (``scipy.interpolate.RectBivariateSpline``,
``s = 0``): it passes through every grid value and is twice continuously differentiable, so that the
force's slopes seen by the pantograph's integrator have no kinks (linear interpolation would), and
on the default grid it is within 1e-3 relative of the direct model between the nodes (5e-4 at
y = 0.41 m near the strip's supports, below 1e-4 in the middle; the frame's load, steep at the lowest
heights, within 1.1e-3 of its largest value; tests/test_em_table.py).

>>> from em_fmu.parameters import default_parameters
>>> p = default_parameters().with_overrides({"table.working_height_step_m": 0.7, "table.lateral_position_step_m": 0.45})
>>> table = build_table(p)
>>> table.force_N_per_A2.shape, bool(table.force_N_per_A2[0, 1] > 0)
((3, 3), True)
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numba import njit
from scipy.interpolate import RectBivariateSpline

from modelkit.errors import ModelError
from modelkit.tables import force_table_rows

COLUMNS = ("working_height_m", "lateral_position_m", "vertical_force_N_per_A2", "rolling_moment_Nm_per_A2",
           "frame_force_N_per_A2")
TITLE = "# em_fmu force table: electromagnetic load on the pantograph head per ampere squared of train current"


# The parameters a table per A² does not depend on (how large the current is, where it comes from).
NOT_IN_TABLE = ("current.rated_current_A", "current.use_current_input")
# What a table depends on besides its own parameters, at their defaults when ``make fmus`` builds it:
# the multibody pantograph's linkage (where the arms and the head carry the current) and the
# catenary's stagger over a span (the angle the contact wire crosses the strip at).
MULTIBODY_SECTIONS = ("base", "lower_arm", "upper_arm", "lower_guide_rod", "upper_guide_rod", "head_support", "head")
CATENARY_PARAMETERS = ("geometry.stagger_m", "geometry.span_length_m")


class TableError(ModelError, ValueError):
    """A force table that cannot be used; the message names the file and the row."""


class PantographLoad(NamedTuple):
    """The electromagnetic load per A² of train current: on the head (vertical force, up positive, and
    rolling moment about +x, lifting the +y side), and on the frame as the vertical force at the head
    support that does the same virtual work as the forces on the shunts, head support and arms."""
    head_force_N_per_A2: float
    head_moment_Nm_per_A2: float
    frame_force_N_per_A2: float


def table_parameters(p) -> dict:
    """The parameter values a table is built from: all but ``NOT_IN_TABLE``."""
    return {name: value for name, value in p.as_dict().items() if name not in NOT_IN_TABLE}


def parameter_fingerprint(p) -> str:
    """A short hash of the parameter values a table was built from (to refuse a stale table).

    >>> from em_fmu.parameters import default_parameters
    >>> p = default_parameters()
    >>> parameter_fingerprint(p) == parameter_fingerprint(p.copy()), len(parameter_fingerprint(p))
    (True, 16)
    >>> parameter_fingerprint(p) == parameter_fingerprint(p.with_overrides({"current.rated_current_A": 2e3}))
    True
    """
    return hashlib.sha256(json.dumps(table_parameters(p), sort_keys=True).encode()).hexdigest()[:16]


def _axis(lowest: float, highest: float, step: float) -> np.ndarray:
    count = int(round((highest - lowest) / step)) + 1
    return np.linspace(lowest, highest, max(count, 2))


@dataclass(frozen=True)
class ForceTable:
    """The grid (heights (H,), lateral positions (L,)) and the loads per A² on it, (H, L): the head's
    vertical force and rolling moment, and the frame's load as a vertical force at the head support."""
    working_heights_m: np.ndarray
    lateral_positions_m: np.ndarray
    force_N_per_A2: np.ndarray
    moment_Nm_per_A2: np.ndarray
    frame_force_N_per_A2: np.ndarray
    fingerprint: str = ""
    built_with: dict = field(default_factory=dict)  # (read from a file) parameter -> (row, value)

    def interpolator(self) -> "TableInterpolator":
        return TableInterpolator(self)

    def check_built_from(self, p, file) -> None:
        """Refuse the table (read from ``file``) unless it was built from the values of ``p``,
        naming the row and the parameter that differs."""
        for name, value in table_parameters(p).items():
            if name not in self.built_with:
                raise TableError(f"{file}: the force table does not say which {name} it was built with (no "
                                 f"'# parameter {name} = ...' line): rebuild it (pantocat em table; inside an FMU: make fmus)")
            row, built = self.built_with[name]
            if built != value:
                raise TableError(f"{file}, row {row}: the force table was built with {name} = {built!r}, the "
                                 f"parameters give {value!r}: rebuild it (pantocat em table; inside an FMU: make fmus)")
        if self.fingerprint != parameter_fingerprint(p):
            raise TableError(f"{file}: the force table's fingerprint {self.fingerprint or '(missing)'} is not that "
                             f"of the parameter values it lists ({parameter_fingerprint(p)}): rebuild it "
                             f"(pantocat em table; inside an FMU: make fmus)")


def build_table(p, multibody=None, catenary=None) -> ForceTable:
    """The table over the grid of ``p["table.*"]`` from the current path's model (CLI: ``pantocat em table``)."""
    from .current_paths import CurrentPath  # (the catenary's and the multibody's packages: to build only)

    path = CurrentPath.from_parameters(p, multibody, catenary)
    heights = _axis(p["table.lowest_working_height_m"], p["table.highest_working_height_m"], p["table.working_height_step_m"])
    widest = p["table.largest_lateral_position_m"]
    lateral = _axis(-widest, widest, p["table.lateral_position_step_m"])
    loads = np.array([[path.head_load_per_A2(h, y) for y in lateral] for h in heights])
    return ForceTable(heights, lateral, loads[..., 0], loads[..., 1], loads[..., 2], parameter_fingerprint(p))


def write_table(table: ForceTable, file, p) -> None:
    """Write ``table`` as CSV with its units and provenance (the parameter values it was built from)."""
    lines = [TITLE,
             "# units: working height above the base frame's mounting plane [m]; lateral contact position, +y to the "
             "left of the direction of travel [m]; vertical force on the head, up positive [N/A^2]; rolling moment "
             "about the head's longitudinal axis, lifting the +y side positive [N m/A^2]; the load on the frame (shunts, head "
             "support, arms) as the vertical force at the head support doing the same virtual work [N/A^2]. Multiply by I^2.",
             "# built by em_fmu.table.build_table from em_fmu/parameters.toml (the arms' geometry from "
             "pantograph_fmu/multibody_parameters.toml, the stagger from catenary_fmu/parameters.toml)",
             f"# parameter fingerprint: {table.fingerprint}"]
    lines += [f"# parameter {name} = {json.dumps(value)}" for name, value in sorted(table_parameters(p).items())]
    lines.append(",".join(COLUMNS))
    for i, height in enumerate(table.working_heights_m):
        for j, lateral in enumerate(table.lateral_positions_m):
            values = (height, lateral, table.force_N_per_A2[i, j], table.moment_Nm_per_A2[i, j], table.frame_force_N_per_A2[i, j])
            lines.append(",".join(repr(float(v)) for v in values))
    Path(file).write_text("\n".join(lines) + "\n", encoding="utf-8")


def read_table(file) -> ForceTable:
    """Read a table written by :func:`write_table`, refusing anything malformed with the file and row."""
    file = Path(file)
    try:
        text = file.read_text(encoding="utf-8")
    except OSError as err:
        raise TableError(f"{file}: cannot read the force table ({err.strerror})") from None
    lines = text.splitlines()
    if not lines or lines[0] != TITLE:
        raise TableError(f"{file}, row 1: not an em_fmu force table (the first line must be '{TITLE}')")
    fingerprint, data_lines, built_with = "", [], {}
    for number, line in enumerate(lines, start=1):
        if line.startswith("#"):
            if line.startswith("# parameter fingerprint:"):
                fingerprint = line.split(":", 1)[1].strip()
            elif line.startswith("# parameter "):
                name, equals, value = line[len("# parameter "):].partition(" = ")
                try:
                    built_with[name] = (number, json.loads(value))
                except ValueError:
                    equals = ""
                if not equals:
                    raise TableError(f"{file}, row {number}: expected '# parameter NAME = VALUE' (VALUE in JSON), "
                                     f"got '{line}'") from None
            continue
        data_lines.append((number, line))
    rows = force_table_rows(file, data_lines, COLUMNS, TableError)
    data = np.array([values for _, values in rows])
    heights, lateral = np.unique(data[:, 0]), np.unique(data[:, 1])
    if len(heights) < 4 or len(lateral) < 4:
        raise TableError(f"{file}: a bicubic table needs at least 4 working heights and 4 lateral positions "
                         f"(got {len(heights)} x {len(lateral)})")
    for k, (number, values) in enumerate(rows):        # heights outer, lateral positions inner, a full grid
        expected = (heights[k // len(lateral)], lateral[k % len(lateral)]) if k < heights.size * lateral.size else None
        if expected is None or (values[0], values[1]) != expected:
            raise TableError(f"{file}, row {number}: expected the grid point (working height, lateral position) = "
                             f"{expected}, got ({values[0]}, {values[1]}): the rows must be a full grid, heights "
                             f"outer and lateral positions inner, both increasing")
    if len(rows) != heights.size * lateral.size:
        raise TableError(f"{file}: {len(rows)} rows, a full grid of {heights.size} x {lateral.size} needs "
                         f"{heights.size * lateral.size}")
    shape = (heights.size, lateral.size)
    return ForceTable(heights, lateral, *(data[:, k].reshape(shape) for k in (2, 3, 4)), fingerprint, built_with)


def write_default_table(file) -> None:
    """Build the table from the parameter file's defaults and write it to ``file`` (what ``pantocat.fmubuild``
    puts into the Electromagnetics FMU; ``pantocat em table`` with no ``--set``)."""
    from .parameters import default_parameters

    p = default_parameters()
    write_table(build_table(p), file, p)


@njit(cache=True)
def _cubic_bspline_basis(knots: np.ndarray, x: float):
    """The index of the first of the four cubic B-splines on ``knots`` that are non-zero at ``x``
    (within the knots' base interval) and their values there: FITPACK's ``fpbspl`` (de Boor's
    recurrence, degree 1, 2, 3) written out in its order of operations, the interval found as
    ``fpbisp`` finds it (the last one for x at the upper end).

    >>> _cubic_bspline_basis(np.array([0.0] * 4 + [1.0] * 4), 0.5)   # one cubic piece: the Bernstein polynomials
    (0, 0.125, 0.375, 0.375, 0.125)
    """
    above = 0                       # the knots <= x (bisect_right)
    while above < knots.shape[0] and knots[above] <= x:
        above += 1
    interval = min(max(above - 1, 3), knots.shape[0] - 5)
    t0, t1, t2, t3, t4, t5 = (knots[interval - 2], knots[interval - 1], knots[interval], knots[interval + 1],
                              knots[interval + 2], knots[interval + 3])     # t2 <= x < t3 (t2 < t3)
    f = 1.0 / (t3 - t2)
    a0, a1 = 0.0 + f * (t3 - x), f * (x - t2)
    f = a0 / (t3 - t1)
    b0, b1 = 0.0 + f * (t3 - x), f * (x - t1)
    f = a1 / (t4 - t2)
    b1, b2 = b1 + f * (t4 - x), f * (x - t2)
    f = b0 / (t3 - t0)
    c0, c1 = 0.0 + f * (t3 - x), f * (x - t0)
    f = b1 / (t4 - t1)
    c1, c2 = c1 + f * (t4 - x), f * (x - t1)
    f = b2 / (t5 - t2)
    c2, c3 = c2 + f * (t5 - x), f * (x - t2)
    return interval - 3, c0, c1, c2, c3


@njit(cache=True)
def _bicubic_loads(height_knots, lateral_knots, coefficients, height_m, lateral_m):
    """The three splines (``coefficients[k]``, rows along the height) at a point inside the grid: FITPACK's
    ``bispev`` sum, rows outer, (coefficient x height weight) x lateral weight, in its order."""
    row, a0, a1, a2, a3 = _cubic_bspline_basis(height_knots, height_m)
    column, b0, b1, b2, b3 = _cubic_bspline_basis(lateral_knots, lateral_m)
    along_height = (a0, a1, a2, a3)
    loads = np.empty(3)
    for k in range(3):
        total = 0.0
        for i in range(4):
            a, line = along_height[i], coefficients[k, row + i]
            total = (total + line[column] * a * b0 + line[column + 1] * a * b1 + line[column + 2] * a * b2
                     + line[column + 3] * a * b3)
        loads[k] = total
    return loads[0], loads[1], loads[2]


class TableInterpolator:
    """Bicubic interpolating splines of the three loads (``RectBivariateSpline``, s = 0, fitted once),
    evaluated at a point in one compiled call with FITPACK's arithmetic (``bispev``: the four B-splines
    along each axis, then the sum over the 4 x 4 coefficients in its order), the values of the
    splines' own evaluation without its per-call overhead; outside the grid the nearest edge value
    (``clamped`` says whether a point was outside, for the model's warning)."""

    def __init__(self, table: ForceTable):
        self.table = table
        h, y = table.working_heights_m, table.lateral_positions_m
        self._splines = [RectBivariateSpline(h, y, values, kx=3, ky=3, s=0) for values in
                         (table.force_N_per_A2, table.moment_Nm_per_A2, table.frame_force_N_per_A2)]
        # one grid, degree and smoothing: the three splines have the same knots
        self._height_knots, self._lateral_knots = (np.array(knots, float) for knots in self._splines[0].tck[:2])
        columns = len(self._lateral_knots) - 4
        self._coefficients = np.array([spline.tck[2].reshape(-1, columns) for spline in self._splines], float)
        self._height_range, self._lateral_range = (float(h[0]), float(h[-1])), (float(y[0]), float(y[-1]))

    def clamped(self, working_height_m: float, lateral_position_m: float) -> tuple[float, float, bool]:
        (h0, h1), (y0, y1) = self._height_range, self._lateral_range
        hc, yc = min(max(working_height_m, h0), h1), min(max(lateral_position_m, y0), y1)
        return hc, yc, (hc, yc) != (working_height_m, lateral_position_m)

    def __call__(self, working_height_m: float, lateral_position_m: float) -> PantographLoad:
        """The loads per A² at a point, clamped to the grid."""
        hc, yc, _ = self.clamped(working_height_m, lateral_position_m)
        return PantographLoad(*_bicubic_loads(self._height_knots, self._lateral_knots, self._coefficients, hc, yc))

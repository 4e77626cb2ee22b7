"""The aerodynamic force table: the nine loads on the pantograph's bodies (``aero_fmu.parts.LOADS``) against
air speed and working height, for both directions of travel, as a CSV file with units and provenance, and
its interpolation.

The file has ``#`` header lines (what it is, units, the calibration and its residuals, the parameter
values it was built from and their fingerprints), a column line, then one row per grid point:
direction outer (knee leading 1, trailing 0), air speed, working height inner. The loads are at the
air density ``air.reference_density_kg_per_m3`` with the calibration applied.

Interpolation: monotone cubic (``scipy.interpolate.PchipInterpolator``) along the square of the air
speed (the dynamic pressure's variable), then along the working height: it passes through every
node, keeps the data's monotony between them (no overshoot) and has a continuous slope; and as a
load that follows the v² law is linear in v², which the monotone cubic reproduces exactly, the
table's speed axis adds no error to the part model's loads (a measured table with Reynolds-number
effects is interpolated monotone all the same). Beyond the highest speed the loads follow the v² law from the
edge, ``F(v) = F(v_max)·(v/v_max)²``; a negative air speed (a tail wind faster than the train)
reverses the flow, so it reads the other direction's loads at |v|; a working height outside the table
takes the nearest edge (the model warns once for each).

>>> from aero_fmu.parameters import default_parameters
>>> from pantograph_fmu.multibody.pantograph import default_parameters as multibody_parameters
>>> table = build_table(default_parameters(), multibody_parameters())
>>> table.loads.shape                    # directions, speeds, heights, loads
(2, 21, 15, 9)
>>> interpolate = table.interpolator()
>>> bool(interpolate(True, 44.0, 1.7)["head_force_z_N"] > 0)
True
"""
from __future__ import annotations

import hashlib
import json
from bisect import bisect_right
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit
from scipy.interpolate import PchipInterpolator

from modelkit.errors import ModelError
from modelkit.tables import force_table_rows

from .parameters import OPERATION
from .parts import LOADS, configuration_at, part_loads

KEYS = ("knee_leading", "air_speed_m_per_s", "working_height_m")
COLUMNS = KEYS + LOADS
TITLE = "# aero_fmu force table: air loads on the pantograph's bodies at their centres of mass"
# the multibody pantograph's sections a table depends on (geometry, centres of mass, drive, range)
MULTIBODY_SECTIONS = ("base", "lower_arm", "upper_arm", "lower_guide_rod", "upper_guide_rod", "head_support", "head",
                      "drive", "working_range")


class TableError(ModelError, ValueError):
    """A force table that cannot be used; the message names the file and the row."""


def _hash(values: dict) -> str:
    return hashlib.sha256(json.dumps(values, sort_keys=True).encode()).hexdigest()[:16]


def table_parameters(p) -> dict:
    """The entries of ``p`` a table is built from (all but ``operation.*``, which the FMU applies)."""
    return {name: value for name, value in p.as_dict().items() if not name.startswith(OPERATION)}


def parameter_fingerprint(p) -> str:
    """A short hash of the aerodynamic parameters a table was built from (to refuse a stale table).

    >>> from aero_fmu.parameters import default_parameters
    >>> p = default_parameters()
    >>> parameter_fingerprint(p) == parameter_fingerprint(p.with_overrides({"operation.lift_factor": 0.0}))
    True
    >>> parameter_fingerprint(p) == parameter_fingerprint(p.with_overrides({"head.drag_coefficient": 1.0}))
    False
    """
    return _hash(table_parameters(p))


def multibody_fingerprint(multibody) -> str:
    """A short hash of the multibody pantograph's entries that a table depends on (``MULTIBODY_SECTIONS``)."""
    return _hash({name: value for name, value in multibody.as_dict().items()
                  if name.split(".", 1)[0] in MULTIBODY_SECTIONS})


def _axis(lowest: float, highest: float, step: float) -> np.ndarray:
    count = int(round((highest - lowest) / step)) + 1
    return np.round(np.linspace(lowest, highest, max(count, 2)), 12)


@dataclass(frozen=True)
class ForceTable:
    """The grid (air speeds (S,) from 0, working heights (H,)) and the loads on it, (2, S, H, 9):
    index 0 knee trailing, 1 knee leading; the last axis in the order of ``LOADS``."""
    air_speeds_m_per_s: np.ndarray
    working_heights_m: np.ndarray
    loads: np.ndarray
    fingerprint: str = ""
    multibody_fingerprint: str = ""
    calibration_lines: tuple[str, ...] = ()

    def interpolator(self) -> "TableInterpolator":
        return TableInterpolator(self)


def build_table(p, multibody, calibration=None) -> ForceTable:
    """Calibrate (unless ``calibration``, an ``aero_fmu.calibration.Calibration``, is given) and tabulate
    (CLI: ``pantocat aero table``)."""
    # imported here: the calibration needs the multibody pantograph, which the FMU does not carry
    from .calibration import StaticContact, calibrate

    calibration = calibrate(p, multibody, StaticContact(multibody)) if calibration is None else calibration
    speeds = _axis(0.0, p["table.highest_air_speed_m_per_s"], p["table.air_speed_step_m_per_s"])
    heights = _axis(multibody["working_range.lowest_m"], multibody["working_range.highest_m"],
                    p["table.working_height_step_m"])
    configs = [configuration_at(multibody, h) for h in heights]
    loads = np.array([[[[part_loads(p, multibody, h, v, bool(leading), config=config, **calibration.factors())[name]
                         for name in LOADS] for h, config in zip(heights, configs)] for v in speeds]
                      for leading in (0, 1)])
    return ForceTable(speeds, heights, loads, parameter_fingerprint(p), multibody_fingerprint(multibody),
                      tuple(calibration.report().splitlines()))


def write_default_table(file) -> None:
    """The table of the default parameters (aerodynamic and multibody) into ``file``: what
    ``pantocat.fmubuild`` puts into the Aerodynamics FMU (``pantocat aero table`` with no ``--set``)."""
    from pantograph_fmu.multibody.pantograph import default_parameters as multibody_parameters

    from .parameters import default_parameters

    p = default_parameters()
    write_table(build_table(p, multibody_parameters()), file, p)


def write_table(table: ForceTable, file, p) -> None:
    """Write ``table`` as CSV with its units and provenance (the parameter values it was built from)."""
    lines = [TITLE,
             "# units: knee_leading 1 (the knee points in the direction of travel, the air flows towards -x) or 0 "
             "(it trails, the air flows towards +x); air speed relative to the pantograph [m/s]; working height, "
             "contact strip above the base frame's mounting plane [m]; forces [N] along the pantograph's x (lower-arm "
             "pivot towards the knee) and z (up) at each body's centre of mass; pitching moments [N m] about the "
             "lateral axis, x towards z positive. At the air density below; the calibration is applied.",
             "# built by aero_fmu.table.build_table (pantocat aero table) from aero_fmu/parameters.toml and the "
             "geometry of pantograph_fmu/multibody_parameters.toml",
             f"# parameter fingerprint: {table.fingerprint}",
             f"# multibody parameter fingerprint: {table.multibody_fingerprint}"]
    lines += [f"# {line}" for line in table.calibration_lines]
    lines += [f"# parameter {name} = {json.dumps(value)}" for name, value in sorted(table_parameters(p).items())]
    lines.append(",".join(COLUMNS))
    for d, leading in enumerate((0, 1)):
        for i, speed in enumerate(table.air_speeds_m_per_s):
            for j, height in enumerate(table.working_heights_m):
                lines.append(",".join([str(leading), repr(float(speed)), repr(float(height))]
                                      + [repr(float(v)) for v in table.loads[d, i, j]]))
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
        raise TableError(f"{file}, row 1: not an aero_fmu force table (the first line must be '{TITLE}')")
    fingerprints, calibration, data_lines = {}, [], []
    for number, line in enumerate(lines, start=1):
        if line.startswith("#"):
            key, _, value = line[1:].strip().partition(":")
            if key in ("parameter fingerprint", "multibody parameter fingerprint"):
                fingerprints[key] = value.strip()
            elif line.startswith(("# calibration", "#   ")):
                calibration.append(line[2:])
            continue
        data_lines.append((number, line))
    rows = force_table_rows(file, data_lines, COLUMNS, TableError)
    data = np.array([values for _, values in rows])
    speeds, heights = np.unique(data[:, 1]), np.unique(data[:, 2])
    if len(speeds) < 2 or len(heights) < 2 or speeds[0] != 0.0:
        raise TableError(f"{file}: the table needs at least 2 air speeds from 0 m/s and 2 working heights "
                         f"(got {len(speeds)} speeds from {speeds[0]} m/s, {len(heights)} heights)")
    grid = [(leading, v, h) for leading in (0.0, 1.0) for v in speeds for h in heights]
    for k, (number, values) in enumerate(rows):        # direction outer, speeds, heights inner: a full grid
        expected = grid[k] if k < len(grid) else None
        if expected is None or tuple(values[:3]) != expected:
            raise TableError(f"{file}, row {number}: expected the grid point (knee_leading, air speed, working "
                             f"height) = {expected}, got {tuple(values[:3])}: the rows must be a full grid, "
                             f"direction 0 then 1, air speeds and working heights increasing (heights inner)")
    if len(rows) != len(grid):
        raise TableError(f"{file}: {len(rows)} rows, a full grid of 2 x {speeds.size} x {heights.size} needs {len(grid)}")
    loads = data[:, 3:].reshape(2, speeds.size, heights.size, len(LOADS))
    return ForceTable(speeds, heights, loads, fingerprints.get("parameter fingerprint", ""),
                      fingerprints.get("multibody parameter fingerprint", ""), tuple(calibration))


def pchip_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The node slopes of the monotone cubic through (x, y[k]) (rows of y), as
    ``scipy.interpolate.PchipInterpolator`` takes them: the weighted harmonic mean of the neighbouring
    secants (0 where they differ in sign), one-sided three-point slopes at the ends, limited.

    >>> x, y = np.array([0.0, 1.0, 3.0]), np.array([[0.0], [1.0], [1.5]])
    >>> bool(np.allclose(pchip_slopes(x, y)[:, 0], PchipInterpolator(x, y[:, 0]).derivative()(x)))
    True
    """
    h = np.diff(x)[:, None]
    m = np.diff(y, axis=0) / h
    if len(x) == 2:
        return np.vstack([m, m])
    w1, w2 = 2 * h[1:] + h[:-1], h[1:] + 2 * h[:-1]
    flat = (np.sign(m[1:]) != np.sign(m[:-1])) | (m[1:] == 0) | (m[:-1] == 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        inner = np.where(flat, 0.0, (w1 + w2) / (w1 / m[:-1] + w2 / m[1:]))

    def edge(h0, h1, m0, m1):
        d = ((2 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
        d = np.where(np.sign(d) != np.sign(m0), 0.0, d)
        return np.where((np.sign(m0) != np.sign(m1)) & (np.abs(d) > 3 * np.abs(m0)), 3 * m0, d)

    return np.vstack([edge(h[0], h[1], m[0], m[1]), inner, edge(h[-1], h[-2], m[-1], m[-2])])


@njit(cache=True)
def _hermite_loads(values, slopes, j, w0, w1, w2, w3, beyond, factor, scale):
    """The loads on the segment of height nodes j, j + 1 from their values and slopes there, (H, 9) each, with
    the cubic Hermite weights w0..w3, times ``factor`` where ``beyond`` (the v² law past the highest speed),
    times ``scale`` (each load's): the arithmetic of :meth:`TableInterpolator.loads`, in its order."""
    out = np.empty(values.shape[1])
    for k in range(values.shape[1]):
        load = w0 * values[j, k] + w1 * slopes[j, k] + w2 * values[j + 1, k] + w3 * slopes[j + 1, k]
        if beyond:
            load = load * factor
        out[k] = load * scale[k]
    return out


class TableInterpolator:
    """Monotone cubic interpolation in the air speed squared, then in the working height (the module's
    docstring), in two stages. At a speed (a run's train speed is constant) the loads at every height
    node are ``PchipInterpolator``'s along v² (built once), and their node slopes along the height are
    ``pchip_slopes``' (a node's slope depends on its neighbours only, so the slopes over the whole axis
    are those of the four nodes around any point): both are kept for the last speed asked. A point at
    that speed is then one cubic Hermite segment (its weights here, its nine sums compiled), the
    arithmetic of the monotone cubic on the four nodes around it, in the same order (the same values
    as scipy's to 1e-13)."""

    def __init__(self, table: ForceTable):
        self.table = table
        self.highest_speed_m_per_s = float(table.air_speeds_m_per_s[-1])
        # along the speed squared for each direction: (H, 9) at a speed
        self._along_speed = [PchipInterpolator(table.air_speeds_m_per_s ** 2, table.loads[d], axis=0) for d in (0, 1)]
        self._heights = table.working_heights_m.tolist()
        self._height_steps = np.diff(table.working_heights_m).tolist()
        self._unscaled = np.ones(len(LOADS))
        self._at_speed = None   # ((direction, speed), node loads (H, 9), node slopes along the height (H, 9))

    def outside(self, air_speed_m_per_s: float, working_height_m: float) -> tuple[bool, bool]:
        """Whether the speed is beyond the table (the v² law is used) and whether the height is (clamped)."""
        return (abs(air_speed_m_per_s) > self.highest_speed_m_per_s,
                not self._heights[0] <= working_height_m <= self._heights[-1])

    def _height_nodes(self, direction: int, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """The loads at every height node at ``speed`` (in the table) and their slopes along the height."""
        if self._at_speed is None or self._at_speed[0] != (direction, speed):
            values = np.ascontiguousarray(self._along_speed[direction](speed ** 2))
            slopes = np.ascontiguousarray(pchip_slopes(self.table.working_heights_m, values))
            self._at_speed = ((direction, speed), values, slopes)
        return self._at_speed[1], self._at_speed[2]

    def loads(self, knee_leading: bool, air_speed_m_per_s: float, working_height_m: float,
              scale: np.ndarray | None = None) -> tuple[float, ...]:
        """The nine loads at a point, in the order of ``LOADS``, each times its ``scale`` if given."""
        if air_speed_m_per_s < 0.0:          # the flow reverses
            knee_leading, air_speed_m_per_s = not knee_leading, -air_speed_m_per_s
        speed = min(air_speed_m_per_s, self.highest_speed_m_per_s)
        heights = self._heights
        height = min(max(working_height_m, heights[0]), heights[-1])
        values, slopes = self._height_nodes(int(bool(knee_leading)), speed)
        j = min(max(bisect_right(heights, height) - 1, 0), len(heights) - 2)
        step = self._height_steps[j]
        t = (height - heights[j]) / step
        # the cubic Hermite basis on the segment, the first-derivative terms scaled by its length (here, as
        # Python's ** is the C library's pow, which compiled code would replace by products for t ** 2)
        w0, w1 = 2 * t ** 3 - 3 * t ** 2 + 1, (t ** 3 - 2 * t ** 2 + t) * step
        w2, w3 = -2 * t ** 3 + 3 * t ** 2, (t ** 3 - t ** 2) * step
        beyond = air_speed_m_per_s > speed
        factor = (air_speed_m_per_s / speed) ** 2 if beyond else 1.0
        return tuple(_hermite_loads(values, slopes, j, w0, w1, w2, w3, beyond, factor,
                                    self._unscaled if scale is None else scale).tolist())

    def __call__(self, knee_leading: bool, air_speed_m_per_s: float, working_height_m: float) -> dict:
        """The nine loads by name at a point."""
        return dict(zip(LOADS, self.loads(knee_leading, air_speed_m_per_s, working_height_m)))

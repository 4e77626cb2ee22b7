"""The aerodynamic force table (aero_fmu.table): interpolation exact at the nodes, monotone, the v² law between
and beyond them, both directions, the CSV round trip and the refusal of a table that does not parse."""
from __future__ import annotations

import numpy as np
import pytest

from aero_fmu.parameters import default_parameters
from aero_fmu.parts import LOADS, part_loads
from aero_fmu.table import TableError, build_table, parameter_fingerprint, read_table, write_table
from pantograph_fmu.multibody.pantograph import default_parameters as multibody_parameters


@pytest.fixture(scope="module")
def p():
    return default_parameters()


@pytest.fixture(scope="module")
def multibody():
    return multibody_parameters()


@pytest.fixture(scope="module")
def table(p, multibody):
    return build_table(p, multibody)


@pytest.fixture(scope="module")
def factor(table):
    """The calibration's factor, as the table's header gives it (6 decimals)."""
    return float(table.calibration_lines[0].split("factor ")[1].split()[0])


@pytest.fixture(scope="module")
def csv(table, p, tmp_path_factory):
    path = tmp_path_factory.mktemp("aero") / "table.csv"
    write_table(table, path, p)
    return path


def test_the_grid_spans_the_working_range_and_the_speeds(table, multibody):
    assert table.air_speeds_m_per_s[0] == 0.0 and table.air_speeds_m_per_s[-1] == 80.0
    assert table.working_heights_m[[0, -1]].tolist() == [multibody["working_range.lowest_m"],
                                                          multibody["working_range.highest_m"]]
    assert np.all(table.loads[:, 0] == 0.0)                              # still air


def test_interpolation_is_exact_at_the_nodes(table):
    interpolate = table.interpolator()
    for d, leading in enumerate((False, True)):
        for i in (1, 7, 11, 20):
            for j in (0, 6, 14):
                v, h = table.air_speeds_m_per_s[i], table.working_heights_m[j]
                got = interpolate(leading, v, h)
                assert [got[n] for n in LOADS] == pytest.approx(table.loads[d, i, j], rel=1e-13, abs=1e-12)


def test_interpolation_follows_the_part_model_between_the_nodes(table, p, multibody, factor):
    """Monotone cubic in v²: the v² law exactly; in height within 1.2e-4 of each load's largest value
    (4e-3 for the upper arm's moment, small and changing sign over the range)."""
    interpolate = table.interpolator()
    largest = np.abs(table.loads[1, -1]).max(axis=0)                   # at 80 m/s, per load
    for v in (6.0, 30.0, 45.0, 78.0):
        for h in (1.05, 1.45, 1.7, 2.35):
            got, direct = interpolate(True, v, h), part_loads(p, multibody, h, v, True, head_lift_factor=factor)
            for k, name in enumerate(LOADS):
                bound = 4e-3 if name == "upper_arm_moment_Nm" else 1.2e-4
                assert abs(got[name] - direct[name]) <= bound * largest[k] * (v / 80.0) ** 2 + 1e-12, (name, v, h)


def test_interpolation_is_monotone_along_the_speed(table):
    """Between the nodes of a monotone column no overshoot: the loads keep the sign of v² growth."""
    interpolate = table.interpolator()
    speeds = np.linspace(0.0, 80.0, 401)
    for h in (1.0, 1.63, 2.4):
        values = np.array([list(interpolate(True, v, h).values()) for v in speeds])
        steps = np.diff(values, axis=0)
        for k in range(len(LOADS)):
            sign = np.sign(values[-1, k])
            assert np.all(sign * steps[:, k] >= -1e-12), LOADS[k]


def test_interpolation_does_not_overshoot_along_the_height(table):
    """In every height interval the interpolant stays between its two node values (monotone cubic)."""
    interpolate = table.interpolator()
    heights = table.working_heights_m
    for v in (44.0, 45.0):              # a speed node, and between two
        nodes = np.array([list(interpolate(True, v, h).values()) for h in heights])
        for j in range(len(heights) - 1):
            low, high = np.minimum(nodes[j], nodes[j + 1]), np.maximum(nodes[j], nodes[j + 1])
            for h in np.linspace(heights[j], heights[j + 1], 7)[1:-1]:
                got = np.array(list(interpolate(True, v, h).values()))
                assert np.all((got >= low - 1e-12) & (got <= high + 1e-12)), (v, h)


def test_beyond_the_table_the_v_squared_law_extrapolates(table):
    interpolate = table.interpolator()
    edge, beyond = interpolate(True, 80.0, 1.7), interpolate(True, 100.0, 1.7)
    assert interpolate.outside(100.0, 1.7) == (True, False) and interpolate.outside(79.0, 1.7) == (False, False)
    for name in LOADS:
        assert beyond[name] == pytest.approx(edge[name] * (100.0 / 80.0) ** 2, rel=1e-13, abs=1e-13)


def test_a_reversed_flow_reads_the_other_direction(table):
    interpolate = table.interpolator()
    assert interpolate(True, -30.0, 1.8) == interpolate(False, 30.0, 1.8)
    assert interpolate(True, 30.0, 1.8)["lower_arm_force_z_N"] == pytest.approx(
        -interpolate(False, 30.0, 1.8)["lower_arm_force_z_N"], rel=1e-12)


def test_a_height_outside_the_table_takes_the_edge(table):
    interpolate = table.interpolator()
    assert interpolate.outside(40.0, 0.9) == (False, True)
    assert interpolate(False, 40.0, 0.9) == interpolate(False, 40.0, 1.0)


def test_the_csv_round_trip_is_exact_and_keeps_the_provenance(table, csv, p):
    back = read_table(csv)
    assert np.array_equal(back.loads, table.loads)
    assert np.array_equal(back.air_speeds_m_per_s, table.air_speeds_m_per_s)
    assert np.array_equal(back.working_heights_m, table.working_heights_m)
    assert back.fingerprint == parameter_fingerprint(p) == table.fingerprint
    assert back.multibody_fingerprint == table.multibody_fingerprint
    assert back.calibration_lines == table.calibration_lines and "residual" in back.calibration_lines[1]
    text = csv.read_text()
    assert "# parameter head.drag_coefficient = 1.2" in text and "operation." not in text
    assert "[N]" in text and "[m/s]" in text


def test_a_changed_geometry_gives_another_table(p, multibody, table):
    other = build_table(p, multibody.with_overrides({"drive.nominal_working_height_m": 1.5}))
    assert other.multibody_fingerprint != table.multibody_fingerprint
    assert other.fingerprint == table.fingerprint
    assert not np.allclose(other.loads, table.loads)       # another calibrated head lift


def _corrupt(csv, tmp_path, row, text):
    lines = csv.read_text().splitlines()
    lines[row - 1] = text
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(lines) + "\n")
    return bad


def _first_data_row(csv):
    return next(i for i, line in enumerate(csv.read_text().splitlines(), start=1) if line[:1].isdigit())


@pytest.mark.parametrize("change, words", [
    (lambda line: line.replace(",", ",x", 1), "not a number"),
    (lambda line: line + ",1.0", "13 fields, expected 12"),
    (lambda line: line.replace(line.split(",")[3], "nan", 1), "not a finite number"),
    (lambda line: "1," + line.split(",", 1)[1], "expected the grid point"),
])
def test_a_row_that_does_not_parse_is_refused_with_file_and_row(csv, tmp_path, change, words):
    row = _first_data_row(csv) + 3
    bad = _corrupt(csv, tmp_path, row, change(csv.read_text().splitlines()[row - 1]))
    with pytest.raises(TableError) as err:
        read_table(bad)
    assert str(err.value).startswith(f"{bad}, row {row}:") and words in str(err.value)


def test_other_malformed_tables_are_refused(csv, tmp_path):
    with pytest.raises(TableError, match=r"row 1: not an aero_fmu force table"):
        read_table(_corrupt(csv, tmp_path, 1, "# something else"))
    header = _first_data_row(csv) - 1
    with pytest.raises(TableError, match=rf"row {header}: expected the columns"):
        read_table(_corrupt(csv, tmp_path, header, "a,b,c"))
    short = tmp_path / "short.csv"
    short.write_text("\n".join(csv.read_text().splitlines()[:-1]) + "\n")
    with pytest.raises(TableError, match="rows, a full grid of 2 x 21 x 15 needs 630"):
        read_table(short)
    with pytest.raises(TableError, match="cannot read the force table"):
        read_table(tmp_path / "missing.csv")


def scipys_loads(table, knee_leading, air_speed, height):
    """The module docstring's interpolation with scipy's interpolants built for the point (the reference)."""
    from scipy.interpolate import PchipInterpolator

    if air_speed < 0.0:
        knee_leading, air_speed = not knee_leading, -air_speed
    speeds, heights = table.air_speeds_m_per_s, table.working_heights_m
    speed = min(air_speed, speeds[-1])
    at_speed = PchipInterpolator(speeds ** 2, table.loads[int(knee_leading)], axis=0)(speed ** 2)
    loads = PchipInterpolator(heights, at_speed, axis=0)(np.clip(height, heights[0], heights[-1]))
    return loads * (air_speed / speed) ** 2 if air_speed > speed else loads, np.abs(at_speed).max()


def test_the_interpolation_is_scipys_monotone_cubic_at_random_points(table):
    """Inside and outside the table, both directions and reversed flows, asked in random order (the
    interpolator keeps the height nodes of the last speed): scipy's PchipInterpolator to 1e-13."""
    rng = np.random.default_rng(13)
    interpolate = table.interpolator()
    speeds = np.concatenate([rng.uniform(-100.0, 100.0, 150), rng.choice(table.air_speeds_m_per_s, 30), [160 / 3.6] * 20])
    heights = np.concatenate([rng.uniform(0.8, 2.6, 100), rng.choice(table.working_heights_m, 50), rng.uniform(1.6, 1.8, 50)])
    for v, h, leading in zip(rng.permutation(speeds), heights, rng.random(len(heights)) < 0.5):
        got = np.array(interpolate.loads(bool(leading), float(v), float(h)))
        reference, scale = scipys_loads(table, bool(leading), float(v), float(h))
        assert np.allclose(got, reference, rtol=1e-13, atol=1e-13 * scale * max(1.0, (v / 80.0) ** 2)), (v, h, leading)


def test_the_height_nodes_kept_for_a_speed_are_that_speeds(table):
    """Points at alternating speeds and directions from one interpolator: exactly a fresh one's values."""
    interpolate = table.interpolator()
    for leading, v, h in [(True, 44.4, 1.7), (True, 44.4, 1.71), (False, 44.4, 1.71), (True, 30.0, 1.71),
                          (True, -44.4, 1.71), (True, 44.4, 1.71), (True, 90.0, 2.5), (True, 44.4, 0.5)]:
        assert interpolate.loads(leading, v, h) == table.interpolator().loads(leading, v, h), (leading, v, h)
        assert interpolate(leading, v, h) == dict(zip(LOADS, interpolate.loads(leading, v, h)))

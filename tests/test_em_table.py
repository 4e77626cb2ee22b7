"""The electromagnetic force table (round trip, interpolation against the direct model, malformed
files refused with file and row) and the model protocol class on it."""
import dataclasses

import numpy as np
import pytest

from em_fmu.current_paths import CurrentPath
from em_fmu.model import ElectromagneticModel
from em_fmu.parameters import default_parameters
from em_fmu.table import TableError, build_table, read_table, table_parameters, write_table
from modelkit.errors import ModelError


@pytest.fixture(scope="module")
def params():
    return default_parameters()


@pytest.fixture(scope="module")
def table(params):
    return build_table(params)                     # the default grid, 15 x 19 (a few seconds)


@pytest.fixture(scope="module")
def table_file(table, params, tmp_path_factory):
    file = tmp_path_factory.mktemp("em") / "em_force_table.csv"
    write_table(table, file, params)
    return file


def test_round_trip_is_exact(table, table_file, params):
    back = read_table(table_file)
    for field in dataclasses.fields(table):
        if field.name != "built_with":
            np.testing.assert_array_equal(getattr(back, field.name), getattr(table, field.name))
    assert {name: value for name, (_row, value) in back.built_with.items()} == table_parameters(params)
    header = table_file.read_text().splitlines()[:6]
    assert any("[N/A^2]" in line for line in header) and any("fingerprint" in line for line in header)


OFF_GRID = [(1.05, 0.12), (1.73, -0.33), (2.27, 0.41), (1.5, 0.025), (1.96, -0.18)]


@pytest.mark.parametrize("height_m, lateral_m", OFF_GRID)
def test_interpolation_against_the_direct_model_between_the_nodes(table, params, height_m, lateral_m):
    force, moment, frame = table.interpolator()(height_m, lateral_m)
    direct_force, direct_moment, direct_frame = CurrentPath.from_parameters(params).head_load_per_A2(height_m, lateral_m)
    assert force == pytest.approx(direct_force, rel=1e-3)
    assert abs(moment - direct_moment) < 1e-3 * np.abs(table.moment_Nm_per_A2).max()
    assert abs(frame - direct_frame) < 2e-3 * np.abs(table.frame_force_N_per_A2).max()  # steep at low heights


def test_interpolation_is_scipys_bicubic_spline_at_random_points(table):
    """FITPACK's evaluation in plain floats: RectBivariateSpline's values to 1e-13, clamped outside the grid."""
    from scipy.interpolate import RectBivariateSpline

    h, y = table.working_heights_m, table.lateral_positions_m
    splines = [RectBivariateSpline(h, y, values, kx=3, ky=3, s=0)
               for values in (table.force_N_per_A2, table.moment_Nm_per_A2, table.frame_force_N_per_A2)]
    scales = [np.abs(values).max() for values in (table.force_N_per_A2, table.moment_Nm_per_A2, table.frame_force_N_per_A2)]
    rng = np.random.default_rng(12)
    interpolate = table.interpolator()
    points = np.column_stack([np.concatenate([rng.uniform(0.9, 2.5, 200), rng.choice(h, 50)]),
                              np.concatenate([rng.uniform(-0.5, 0.5, 200), rng.choice(y, 50)])])
    for height, lateral in points:
        got = interpolate(height, lateral)
        inside = np.clip(height, h[0], h[-1]), np.clip(lateral, y[0], y[-1])
        for value, spline, scale in zip(got, splines, scales):
            assert value == pytest.approx(spline(*inside)[0, 0], rel=1e-13, abs=1e-13 * scale), (height, lateral)


def _corrupt(table_file, tmp_path, row, replacement):
    lines = table_file.read_text().splitlines()
    index = next(i for i, line in enumerate(lines) if line.startswith("working_height_m")) + row
    if replacement is None:
        del lines[index]
    else:
        lines[index] = replacement
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(lines) + "\n")
    return bad, index + 1


@pytest.mark.parametrize("replacement, message", [
    ("1.0,-0.45,abc,0.0,0.0", "not a number"),
    ("1.0,-0.45,1e-7,0.0", "4 fields"),
    ("1.0,-0.45,nan,0.0,0.0", "not a finite number"),
    ("1.0,-0.40,1e-7,0.0,0.0", "expected the grid point"),
    (None, "expected the grid point"),
])
def test_a_malformed_table_is_refused_naming_file_and_row(table_file, tmp_path, replacement, message):
    bad, row = _corrupt(table_file, tmp_path, 1, replacement)
    with pytest.raises(TableError, match=message) as err:
        read_table(bad)
    assert f"{bad}, row {row}" in str(err.value)


def test_not_a_table_and_a_truncated_table_are_refused(table_file, tmp_path):
    other = tmp_path / "other.csv"
    other.write_text("a,b\n1,2\n")
    with pytest.raises(TableError, match="row 1: not an em_fmu force table"):
        read_table(other)
    truncated = tmp_path / "truncated.csv"
    truncated.write_text("\n".join(table_file.read_text().splitlines()[:-3]) + "\n")
    with pytest.raises(TableError, match="a full grid of 15 x 19 needs 285"):
        read_table(truncated)
    with pytest.raises(TableError, match="cannot read"):
        read_table(tmp_path / "missing.csv")


class Log:
    def __init__(self):
        self.warnings = {}

    def info(self, message):
        pass

    def warn_once(self, key, message):
        self.warnings.setdefault(key, message)


def test_model_scales_the_table_with_the_current_squared(params, table_file):
    p = params.with_overrides({"current.use_current_input": True})
    # the table holds the loads per A2: where the current comes from and how large it is do not matter
    model = ElectromagneticModel.from_parameters(p, Log(), table_file)
    inputs = {"working_height_m": 1.7, "lateral_position_m": 0.2, "train_current_A": 1000.0}
    state = model.initial_state(inputs, t=0.0)
    tripled = model.step(state, {**inputs, "train_current_A": 3000.0}, t=0.0, h=1e-3)
    assert tripled.head_force_N == pytest.approx(9 * state.head_force_N, rel=1e-14)
    assert tripled.head_rolling_moment_Nm == pytest.approx(9 * state.head_rolling_moment_Nm, rel=1e-14)
    assert tripled.frame_force_N == pytest.approx(9 * state.frame_force_N, rel=1e-14)
    assert state.head_force_N > 0 and state.head_rolling_moment_Nm > 0
    with pytest.raises(ModelError, match="train_current_A = nan"):
        model.step(state, {**inputs, "train_current_A": float("nan")}, t=0.0, h=1e-3)


def test_a_table_built_from_other_parameters_is_refused_naming_the_row(params, table_file, tmp_path):
    other = params.with_overrides({"head.strip_count": 1})
    rows = table_file.read_text().splitlines()
    row = 1 + next(k for k, line in enumerate(rows) if line.startswith("# parameter head.strip_count = "))
    with pytest.raises(TableError, match=rf"{table_file}, row {row}: the force table was built with "
                                         r"head.strip_count = 2, the parameters give 1: rebuild it"):
        ElectromagneticModel.from_parameters(other, Log(), table_file)
    forged = tmp_path / "forged.csv"  # a listed value changed by hand: the fingerprint no longer matches
    forged.write_text(table_file.read_text().replace("# parameter head.strip_count = 2",
                                                     "# parameter head.strip_count = 1"))
    with pytest.raises(TableError, match="fingerprint .* is not that of the parameter values it lists"):
        ElectromagneticModel.from_parameters(other, Log(), forged)
    broken = tmp_path / "broken.csv"
    broken.write_text(table_file.read_text().replace("# parameter head.strip_count = 2",
                                                     "# parameter head.strip_count = two"))
    with pytest.raises(TableError, match=rf"{broken}, row {row}: expected '# parameter NAME = VALUE'"):
        read_table(broken)


def test_model_protocol_state_is_a_value_with_direct_feedthrough(params, table_file):
    log = Log()
    model = ElectromagneticModel.from_parameters(params, log, table_file)
    inputs = {"working_height_m": 1.7, "lateral_position_m": -0.1, "train_current_A": 0.0}
    state = model.initial_state(inputs, t=0.0)
    moved = model.step(state, {**inputs, "lateral_position_m": 0.1}, t=0.0, h=1e-3)
    # this step's inputs decide this step's outputs; the old state is untouched
    assert moved.head_rolling_moment_Nm == pytest.approx(-state.head_rolling_moment_Nm, rel=1e-3)
    assert state.head_rolling_moment_Nm < 0 and moved.time_s == 1e-3
    assert model.state_from_fields(list(moved)) == moved
    assert model.outputs(model.step(state, inputs, 0.0, 1e-3)) == model.outputs(state)
    # new inputs at the same time: the outputs of a step to there, the time unchanged
    followed = model.with_inputs(state, {**inputs, "lateral_position_m": 0.1}, t=0.0)
    assert model.outputs(followed) == model.outputs(moved) and followed.time_s == 0.0
    assert list(model.outputs(state)) == ["head_force_N", "head_rolling_moment_Nm", "frame_force_N"]
    model.step(state, {**inputs, "working_height_m": 2.9}, t=0.0, h=1e-3)
    assert "outside the force table" in log.warnings["em_table_range"]

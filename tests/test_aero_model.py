"""The aerodynamic model on the modelkit protocol (aero_fmu.model): the table's loads at the air speed and
working height, the operation factors, the warnings beyond the table (once), the state and the errors."""
from __future__ import annotations

import pytest

from aero_fmu.model import AerodynamicLoad, AerodynamicModel
from aero_fmu.parameters import default_parameters
from aero_fmu.parts import LOADS
from aero_fmu.table import TableError, build_table, write_table
from modelkit.errors import ModelError
from pantograph_fmu.multibody.pantograph import default_parameters as multibody_parameters

V = 160 / 3.6


class Log:
    def __init__(self):
        self.warnings = []

    def info(self, message):
        pass

    def warn_once(self, key, message):
        if key not in {k for k, _ in self.warnings}:
            self.warnings.append((key, message))


@pytest.fixture(scope="module")
def table_file(tmp_path_factory):
    p = default_parameters()
    path = tmp_path_factory.mktemp("aero") / "table.csv"
    write_table(build_table(p, multibody_parameters()), path, p)
    return path


def model_for(table_file, log=None, **operation):
    p = default_parameters().with_overrides({f"operation.{k}": v for k, v in operation.items()})
    return AerodynamicModel.from_parameters(p, log, table_file)


def inputs(speed=V, wind=0.0, height=1.7):
    return {"speed_m_per_s": speed, "head_wind_speed_m_per_s": wind, "working_height_m": height}


def test_the_outputs_are_the_tables_loads(table_file):
    model = model_for(table_file)
    out = model.outputs(model.initial_state(inputs(), 0.0))
    assert list(out) == list(LOADS)
    assert out == model.interpolate(True, V, 1.7)
    assert out["head_force_z_N"] > 0 > out["head_force_x_N"]


def test_the_head_wind_adds_to_the_train_speed(table_file):
    model = model_for(table_file)
    assert model.outputs(model.initial_state(inputs(40.0, 4.0), 0.0)) == model.outputs(
        model.initial_state(inputs(44.0, 0.0), 0.0))
    assert model.initial_state(inputs(40.0, -4.0), 0.0).air_speed_m_per_s == 36.0


def test_the_operation_parameters_scale_the_table(table_file):
    plain = model_for(table_file).outputs(model_for(table_file).initial_state(inputs(), 0.0))
    thin = model_for(table_file, air_density_kg_per_m3=1.1)
    scaled = thin.outputs(thin.initial_state(inputs(), 0.0))
    for name in LOADS:
        assert scaled[name] == pytest.approx(plain[name] * 1.1 / 1.225, rel=1e-14)
    factors = model_for(table_file, lift_factor=0.0, drag_factor=2.0, moment_factor=0.5)
    out = factors.outputs(factors.initial_state(inputs(), 0.0))
    for name in LOADS:
        expected = {"z": 0.0, "x": 2.0, "m": 0.5}["m" if name.endswith("moment_Nm") else name[-3]] * plain[name]
        assert out[name] == pytest.approx(expected, rel=1e-14, abs=0.0)


def test_the_direction_of_travel_selects_the_tables_half(table_file):
    leading, trailing = model_for(table_file), model_for(table_file, knee_leading=False)
    a, b = (m.outputs(m.initial_state(inputs(), 0.0)) for m in (leading, trailing))
    assert b["lower_arm_force_z_N"] == pytest.approx(-a["lower_arm_force_z_N"], rel=1e-12)
    assert b["head_force_z_N"] == a["head_force_z_N"]


def test_beyond_the_table_the_model_warns_once(table_file):
    log = Log()
    model = model_for(table_file, log)
    state = model.initial_state(inputs(), 0.0)
    for k in range(3):
        state = model.step(state, inputs(speed=90.0 + k), k * 1e-3, 1e-3)
    assert [key for key, _ in log.warnings] == ["aero_table_speed"]
    assert "v^2 law" in log.warnings[0][1] and "90.0 m/s" in log.warnings[0][1]
    assert model.outputs(state) == pytest.approx(
        {n: v * (92.0 / 80.0) ** 2 for n, v in model.interpolate(True, 80.0, 1.7).items()}, rel=1e-12)
    model.step(state, inputs(height=2.6), 0.01, 1e-3)
    model.step(state, inputs(height=0.8), 0.02, 1e-3)
    assert [key for key, _ in log.warnings] == ["aero_table_speed", "aero_table_height"]


def test_a_step_gives_the_loads_for_the_end_of_step_inputs(table_file):
    model = model_for(table_file)
    state = model.initial_state(inputs(), 0.0)
    stepped = model.step(state, inputs(speed=30.0), 0.0, 0.002)
    assert stepped.time_s == 0.002 and stepped.air_speed_m_per_s == 30.0
    assert model.outputs(stepped) == model.outputs(model.with_inputs(state, inputs(speed=30.0), 0.002))
    assert state.air_speed_m_per_s == V                       # the old state is a value, unchanged


def test_the_state_round_trips_through_its_fields(table_file):
    model = model_for(table_file)
    state = model.step(model.initial_state(inputs(), 0.0), inputs(speed=50.0, height=2.0), 0.0, 1e-3)
    assert model.state_from_fields(list(state)) == state
    assert AerodynamicLoad._fields[:len(LOADS)] == LOADS              # the outputs are the state's first fields
    assert isinstance(model.state_from_fields(list(state)), AerodynamicLoad)
    with pytest.raises(ModelError, match="an aerodynamic state has 11 fields, got 3"):
        model.state_from_fields([1.0, 2.0, 3.0])


def test_a_non_finite_input_is_refused_with_its_name(table_file):
    model = model_for(table_file)
    with pytest.raises(ModelError, match="working_height_m = nan is not a finite number"):
        model.initial_state(inputs(height=float("nan")), 0.0)


def test_a_table_of_other_parameters_is_refused(table_file):
    p = default_parameters().with_overrides({"head.drag_coefficient": 1.0})
    with pytest.raises(TableError, match=rf"{table_file}: the force table was built from other parameters"):
        AerodynamicModel.from_parameters(p, None, table_file)


def test_a_table_that_does_not_parse_is_refused_with_file_and_row(table_file, tmp_path):
    lines = table_file.read_text().splitlines()
    row = next(i for i, line in enumerate(lines, start=1) if line[:1].isdigit()) + 10
    lines[row - 1] = lines[row - 1].replace(",", ";", 1)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(TableError, match=rf"{bad}, row {row}: 11 fields, expected 12"):
        AerodynamicModel.from_parameters(default_parameters(), None, bad)

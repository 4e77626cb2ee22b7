"""The calibration of the aerodynamic table on the wind-tunnel uplift (aero_fmu.calibration, pantocat aero):
within 2 % at 120, 140 and 160 km/h, found again for another static force or geometry, refused with the
residuals where a v² law cannot meet the measurements."""
from __future__ import annotations

import pytest

from aero_fmu.calibration import CalibrationError, StaticContact, calibrate
from aero_fmu.parameters import default_parameters
from aero_fmu.parts import LOADS
from aero_fmu.table import parameter_fingerprint, read_table
from pantocat.cli import main
from pantograph_fmu.multibody.pantograph import default_parameters as multibody_parameters

MEASURED = (124.2, 129.4, 135.4)


@pytest.fixture(scope="module")
def default():
    return calibrate(default_parameters(), multibody_parameters())


def test_the_calibration_meets_the_wind_tunnel_values_within_2_percent(default):
    assert default.measured_N == MEASURED and default.speeds_kmh == (120.0, 140.0, 160.0)
    assert default.within_tolerance
    assert max(abs(r) for r in default.residuals) < 1e-3          # a v² law fits these three to 0.05 %
    assert default.still_air_N == pytest.approx(110.0, abs=1e-6)   # drive.static_contact_force_N
    assert default.free_factor == "head_lift" and default.head_lift_coefficient == pytest.approx(0.1 * default.factor)
    assert 0.05 < default.head_lift_coefficient < 0.3


def test_the_calibrated_forces_are_the_multibody_static_forces(default):
    """Least squares of the computed static forces: the residuals sum (weighted by the slope) to zero, and
    the computed value at 160 km/h is the multibody pantograph's static force under those loads."""
    from aero_fmu.parts import part_loads

    contact = StaticContact(multibody_parameters())
    loads = part_loads(default_parameters(), multibody_parameters(), 1.7, 160 / 3.6, True, **default.factors())
    assert contact.force_N(loads) == pytest.approx(default.computed_N[2], rel=1e-12)
    below, above = [c - m for c, m in zip(default.computed_N, default.measured_N)][::2]
    assert below > 0 > above                                        # the measured rise is a little steeper than v²


@pytest.mark.parametrize("overrides", [
    {"drive.static_contact_force_N": 106.0},          # another drive torque
    {"drive.nominal_working_height_m": 1.4},          # the wind tunnel at another height: other arm angles
    {"base.pivot_height_m": 0.40, "head.contact_height_m": 0.30},   # another geometry
])
def test_a_changed_pantograph_is_calibrated_again(default, overrides):
    multibody = multibody_parameters().with_overrides(overrides)
    result = calibrate(default_parameters(), multibody)
    assert result.within_tolerance
    assert result.factor != pytest.approx(default.factor, rel=1e-3)
    assert result.still_air_N == pytest.approx(multibody["drive.static_contact_force_N"], abs=1e-6)


def test_one_factor_on_all_lift_coefficients_also_calibrates(default):
    result = calibrate(default_parameters().with_overrides({"calibration.free_factor": "all_lift"}),
                       multibody_parameters())
    assert result.within_tolerance and result.free_factor == "all_lift"
    assert result.factors() == {"all_lift_factor": result.factor}
    assert result.computed_N == pytest.approx(default.computed_N, rel=1e-4)   # the same v² law at the contact


def test_the_direction_of_the_wind_tunnel_run_matters(default):
    """Knee trailing the arms' loads reverse (the upper arm lifts): a smaller head lift meets the same forces."""
    trailing = calibrate(default_parameters().with_overrides({"calibration.knee_leading": False}),
                         multibody_parameters())
    assert trailing.within_tolerance and trailing.factor < 0.8 * default.factor


def test_a_static_force_far_from_the_measurements_base_is_refused_with_the_residuals():
    """With 100 N in still air the measured rise (24-35 N) is not a v² law: no factor meets all three."""
    with pytest.raises(CalibrationError) as err:
        calibrate(default_parameters(), multibody_parameters().with_overrides({"drive.static_contact_force_N": 100.0}))
    message = str(err.value)
    assert "more than 2 % (calibration.tolerance)" in message and "120.0 km/h" in message and "residual -2.4" in message


def test_a_free_factor_that_does_not_act_is_refused():
    with pytest.raises(CalibrationError, match="does not move the static contact force"):
        calibrate(default_parameters().with_overrides({"head.lift_coefficient": 0.0}), multibody_parameters())


def test_the_command_writes_the_calibrated_table(tmp_path, capsys):
    out = tmp_path / "aero.csv"
    assert main(["aero", "table", "--out", str(out), "--set", "multibody.drive.static_contact_force_N=108"]) == 0
    printed = capsys.readouterr().out
    assert "static force in still air 108.000 N" in printed and printed.count("residual") == 3
    table = read_table(out)
    assert table.fingerprint == parameter_fingerprint(default_parameters())
    assert table.calibration_lines[0] in printed and table.loads.shape == (2, 21, 15, len(LOADS))


@pytest.mark.parametrize("argv, words", [
    (["aero", "calibrate", "--set", "multibody.drive.static_contact_force_N=100"], "residual"),
    (["aero", "calibrate", "--set", "pantograph.head.mass_kg=7"], "must start with aero. or multibody."),
    (["aero", "calibrate", "--set", "aero.head.frontal_area_m2=-1"], "aero.head.frontal_area_m2=-1"),
    (["aero", "table", "--out", "/nonexistent/aero.csv"], "the directory /nonexistent does not exist"),
])
def test_the_command_refuses_unusable_input(argv, words, capsys):
    assert main(argv) == 2
    assert words in capsys.readouterr().err


def test_the_sensitivity_study(default):
    """Held factor: each value moves the force (the head's lift by its own tenth); recalibrated: the
    calibration absorbs every aerodynamic value, the force at 160 km/h stays at its fit."""
    from aero_fmu import sensitivity
    from aero_fmu.parts import part_loads

    base, cases, others = sensitivity.run(default_parameters(), multibody_parameters())
    assert base == pytest.approx(default.computed_N[2], rel=1e-12)
    by_label = {case.label: case for case in cases}
    assert [label for label, *_ in sensitivity.CASES] == list(by_label)
    head_lift = part_loads(default_parameters(), multibody_parameters(), 1.7, 160 / 3.6, True,
                           **default.factors())["head_force_z_N"]
    assert by_label["head lift coefficient +10 %"].held_N - base == pytest.approx(0.1 * head_lift, rel=0.03)
    for label, aero, mechanical in sensitivity.CASES:
        if not mechanical and "knee trailing" not in label:
            assert by_label[label].recalibrated_N == pytest.approx(base, abs=0.05), label
    assert by_label["upper arm diameter 0.08 -> 0.1 m"].held_N < base - 1.0     # knee leading: it presses down
    assert others["knee trailing"] > base + 5.0                                 # knee trailing: it lifts
    assert "| head frontal area 0.2 -> 0.24 m2 |" in sensitivity.markdown(base, cases, others)


def test_the_pantograph_vehicle_stands_at_the_nominal_height_under_the_calibrated_force(default, tmp_path):
    """The other consumer of the loads: the PantographVehicle model, at rest under the loads of the FMU's
    model at 160 km/h and the calibrated force, stands at the nominal working height (its own static
    solve, with the head on its springs); 25 N less and it rises by 25 N / 50 N/m = 0.5 m."""
    from aero_fmu.model import AerodynamicModel
    from pantograph_fmu.vehicle_model import INPUTS, PantographVehicleModel

    p = multibody_parameters().with_overrides({"initial.use_contact_force_input": True, "vehicle.enabled": False,
                                               "track.smooth": True})
    vehicle = PantographVehicleModel.from_parameters(p, None)
    aero = AerodynamicModel.from_parameters(default_parameters(), None)
    loads = aero.outputs(aero.initial_state({"speed_m_per_s": 160 / 3.6, "head_wind_speed_m_per_s": 0.0,
                                             "working_height_m": 1.7}, 0.0))
    at_rest = {name: 0.0 for name in INPUTS} | loads
    standing = vehicle.outputs(vehicle.initial_state(at_rest | {"contact_force_N": default.computed_N[2]}, 0.0))
    assert standing["working_height_m"] == pytest.approx(1.7, abs=3e-4)
    lighter = vehicle.outputs(vehicle.initial_state(at_rest | {"contact_force_N": default.computed_N[2] - 25.0}, 0.0))
    assert lighter["working_height_m"] == pytest.approx(2.2, abs=0.05)

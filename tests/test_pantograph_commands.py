"""`pantocat pantograph draw | characteristic | identify`: the files they write and the physics in them."""
import csv
import json

import numpy as np
import pytest

import pantocat.pantograph_figures as figures
from pantocat.cli import main
from pantocat.pantograph_figures import DSA380, ChainModel, head_track, linkage_points
from pantograph_fmu.multibody import linear
from pantograph_fmu.multibody.pantograph import (
    build, default_parameters, lower_arm_angle_for_height, static_characteristic)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def is_png(path):
    return path.is_file() and path.read_bytes()[:8] == PNG_SIGNATURE and path.stat().st_size > 10_000


def one_line_error(capsys):
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    assert err.startswith("pantocat: error:")
    return err


@pytest.fixture(scope="module")
def pantograph():
    return build(default_parameters())


# ---------------------------------------------------------------- draw

def test_draw_writes_the_linkage_to_scale_with_the_head_level(tmp_path, capsys):
    out = tmp_path / "linkage.png"
    assert main(["pantograph", "draw", "--out", str(out)]) == 0
    assert is_png(out)
    assert "head pitch within" in capsys.readouterr().out
    p = default_parameters()
    track = head_track(p)
    assert track["max_abs_head_pitch_deg"] <= 1.0
    assert track["max_track_deviation_from_vertical_mm"] <= 10.0
    # the drawn contact strip is at the working height it is drawn for (to scale, metres)
    for height in (1.0, 1.7, 2.4):
        points = linkage_points(p, lower_arm_angle_for_height(p, height))
        assert points["contact"][1] == pytest.approx(height, abs=1e-9)
        assert abs(np.degrees(points["head_pitch_rad"])) <= 1.0


def test_a_slid_head_moves_along_its_guide_in_the_drawing():
    p = default_parameters()
    phi = lower_arm_angle_for_height(p, 1.7)
    rest, slid = linkage_points(p, phi), linkage_points(p, phi, 0.1)
    assert np.linalg.norm(slid["contact"] - rest["contact"]) == pytest.approx(0.1)
    assert np.allclose(slid["head_pivot"], rest["head_pivot"])


# ---------------------------------------------------------------- characteristic

@pytest.fixture(scope="module")
def characteristic(tmp_path_factory):
    folder = tmp_path_factory.mktemp("characteristic")
    out, table = folder / "characteristic.png", folder / "characteristic.csv"
    assert main(["pantograph", "characteristic", "--out", str(out), "--csv", str(table)]) == 0
    with table.open(encoding="utf-8") as stream:
        rows = list(csv.DictReader(stream))
    return out, rows


def test_characteristic_writes_a_png_and_a_csv(characteristic):
    out, rows = characteristic
    assert is_png(out)
    heights = np.array([float(r["working_height_m"]) for r in rows])
    assert heights.min() == pytest.approx(1.0, abs=1e-3) and heights.max() == pytest.approx(2.4, abs=1e-3)
    assert {r["direction"] for r in rows} == {"raising", "lowering"}


def test_characteristic_branches_bracket_the_nominal_force_by_the_friction_width(characteristic, pantograph):
    """The time-integrated sweep against the statics: raising below, lowering above 110 N at 1.7 m, apart
    by twice the joint-friction half-width that virtual work predicts."""
    _, rows = characteristic
    height = np.array([float(r["working_height_m"]) for r in rows])
    force = np.array([float(r["contact_force_N"]) for r in rows])
    raising = np.array([r["direction"] == "raising" for r in rows])
    near = np.abs(height - 1.7) < 0.01
    up, down = force[near & raising].mean(), force[near & ~raising].mean()
    assert up < 110.0 < down
    frictionless, half_width = static_characteristic(pantograph, [1.7])
    assert frictionless[0] == pytest.approx(110.0, abs=1e-6)
    assert down - up == pytest.approx(2 * half_width[0], rel=0.03)
    assert (up + down) / 2 == pytest.approx(110.0, abs=0.3)


def test_without_friction_raising_and_lowering_give_one_curve():
    p = default_parameters().with_overrides({"friction.enabled": False})
    sweep = figures.static_characteristic_sweep(build(p), mean_speed_m_per_s=0.05)
    for height in (1.2, 1.7, 2.2):
        branches = figures.branches_at(sweep, height)
        assert abs(branches["width_N"]) < 0.3
        assert branches["raising_N"] == pytest.approx(branches["frictionless_N"], abs=0.3)
    assert np.all(sweep["friction_half_width_N"] == 0.0)


# ---------------------------------------------------------------- identify

@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    folder = tmp_path_factory.mktemp("identify")
    report = folder / "identify.json"
    assert main(["pantograph", "identify", "--json", str(report), "--out-dir", str(folder / "figures")]) == 0
    return json.loads(report.read_text(encoding="utf-8")), folder / "figures" / figures.IDENTIFY_FIGURE


def chain(entry):
    return ChainModel("from json", tuple(entry["masses_kg"]),
                      tuple(np.inf if k is None else k for k in entry["stiffnesses_N_per_m"]),
                      tuple(entry["dampings_Ns_per_m"]))


def test_identify_writes_json_and_the_figure(identified):
    result, figure = identified
    assert is_png(figure)
    assert result["working_height_m"] == 1.7
    assert len(result["response"]["frequencies_Hz"]) == len(result["response"]["sliding_receptance_m_per_N"]["real"])


def test_static_receptance_is_the_inverse_of_the_static_stiffness(identified, pantograph):
    result, _ = identified
    static = result["static_receptance_m_per_N"]
    assert static["sliding"] == pytest.approx(linear.receptance_m_per_N(pantograph, [0.0])[0].real, rel=1e-12)
    # the statics, independently: the slope of the frictionless static characteristic at the nominal height
    force, _ = static_characteristic(pantograph, [1.699, 1.701])
    assert 1 / static["sliding"] == pytest.approx((force[0] - force[1]) / 0.002, rel=1e-3)
    # stuck, only the head suspension gives
    assert 1 / static["stuck"] == pytest.approx(pantograph.parameters["head.suspension_stiffness_N_per_m"], rel=1e-4)


def test_two_mass_fit_reproduces_the_receptance_at_its_fit_points(identified, pantograph):
    result, _ = identified
    fit = result["two_mass_fit"]
    points = np.array(fit["fit_frequencies_Hz"])
    assert len(points) >= 30 and points.max() == pytest.approx(20.0)
    expected = linear.receptance_m_per_N(pantograph, points)
    assert np.abs(chain(fit).receptance_m_per_N(points) / expected - 1).max() < 1e-6
    # the fit finds what the linearisation's projection on two masses gives
    projection = linear.equivalent_two_mass(pantograph)
    assert fit["masses_kg"] == pytest.approx([projection["head.mass_kg"], projection["frame.mass_kg"]], rel=1e-4)
    assert fit["stiffnesses_N_per_m"] == pytest.approx(
        [projection["head.stiffness_N_per_m"], projection["frame.stiffness_N_per_m"]], rel=1e-4)
    assert fit["dampings_Ns_per_m"][0] == pytest.approx(projection["head.damping_Ns_per_m"], rel=1e-3)
    # and the modes of the fitted chain are the multibody ones
    natural, _ = linear.modes(pantograph)
    assert fit["natural_frequencies_Hz"] == pytest.approx(natural.tolist(), rel=1e-4)
    assert [m["frequency_Hz"] for m in result["modes"]["sliding"]] == pytest.approx(natural.tolist(), rel=1e-12)


def test_three_mass_splits_the_frame_by_kinetic_energy(identified, pantograph):
    result, _ = identified
    three, two = result["three_mass"], result["two_mass_fit"]
    assert three["masses_kg"][1] + three["masses_kg"][2] == pytest.approx(two["masses_kg"][1], rel=1e-12)
    assert three["stiffnesses_N_per_m"][1] is None                 # rigid linkage
    shares = three["frame_mass_shares_kg"]
    linkage = sum(shares[b] for b in figures.UPPER_FRAME_BODIES + figures.LOWER_FRAME_BODIES)
    # the kinetic-energy shares add up to the linearisation's frame mass; the head rides along as one mass
    assert linkage == pytest.approx(linear.equivalent_two_mass(pantograph)["frame.mass_kg"], rel=1e-4)
    assert shares["head"] == pytest.approx(pantograph.parameters["head.mass_kg"], rel=1e-4)
    frequencies = np.array(result["response"]["frequencies_Hz"])
    assert np.allclose(chain(three).receptance_m_per_N(frequencies), chain(two).receptance_m_per_N(frequencies),
                       rtol=1e-12, atol=0)


def test_lumped_reference_models_against_their_closed_forms(identified):
    result, _ = identified
    m1, m2 = result["en50318"]["masses_kg"]
    k1, k2 = result["en50318"]["stiffnesses_N_per_m"]
    # m1 m2 ω⁴ − (m1 (k1 + k2) + m2 k1) ω² + k1 k2 = 0
    b = m1 * (k1 + k2) + m2 * k1
    roots = (b + np.array([-1, 1]) * np.sqrt(b * b - 4 * m1 * m2 * k1 * k2)) / (2 * m1 * m2)
    assert result["en50318"]["natural_frequencies_Hz"] == pytest.approx(np.sqrt(roots) / (2 * np.pi), rel=1e-10)
    assert DSA380.receptance_m_per_N([0.0])[0].real == pytest.approx(1 / 9430 + 1 / 14100 + 1 / 0.1, rel=1e-9)
    assert result["dsa380"]["masses_kg"] == [7.12, 6.0, 5.8]
    # at high frequency the receptance is that of the head mass alone: −1/(m₁ ω²)
    omega = 2 * np.pi * 200.0
    assert DSA380.receptance_m_per_N([200.0])[0].real == pytest.approx(-1 / (7.12 * omega ** 2), rel=0.01)


# ---------------------------------------------------------------- error paths

@pytest.mark.parametrize("command", [
    ["pantograph", "draw", "--out", "{tmp}/missing/linkage.png"],
    ["pantograph", "draw", "--out", "{tmp}/linkage.txt"],
    ["pantograph", "draw", "--out", "{tmp}"],
    ["pantograph", "characteristic", "--out", "{tmp}/c.png", "--csv", "{tmp}/missing/c.csv"],
    ["pantograph", "identify", "--json", "{tmp}/missing/report.json"],
    ["pantograph", "identify", "--out-dir", "{tmp}/a_file"],
    ["pantograph", "identify", "--out-dir", "{tmp}/missing/figures"],
])
def test_unusable_output_exits_2_before_computing(command, tmp_path, monkeypatch, capsys):
    (tmp_path / "a_file").write_text("not a folder")
    monkeypatch.setattr(figures, "build", lambda p: pytest.fail("computed before checking the output"))
    argv = [a.format(tmp=tmp_path) for a in command]
    assert main(argv) == 2
    named = [a for a in argv if a.startswith(str(tmp_path))][-1]
    assert named in one_line_error(capsys)


def test_an_output_that_cannot_be_written_exits_2(capsys):
    assert main(["pantograph", "draw", "--out", "/proc/pantocat_linkage.png"]) == 2
    assert "/proc/pantocat_linkage.png" in one_line_error(capsys)


@pytest.mark.parametrize("argv, named", [
    (["pantograph", "draw"], "--out"),
    (["pantograph", "draw", "--out", "x.png", "--bogus"], "--bogus"),
    (["pantograph", "sketch"], "sketch"),
    (["pantograph", "identify", "--set", "nope=1"], "nope"),
    (["pantograph", "identify", "--set", "head.mass_kg=-1"], "head.mass_kg"),
    (["pantograph", "draw", "--out", "{tmp}/l.png", "--set", "working_range.highest_m=3.5"], "working height 3.5 m"),
])
def test_bad_options_exit_2_naming_them(argv, named, tmp_path, capsys):
    assert main([a.format(tmp=tmp_path) for a in argv]) == 2
    assert named in one_line_error(capsys)

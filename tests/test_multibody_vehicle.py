"""Rail vehicle: natural frequencies, roof response to a harmonic rail, wheel lift-off, state."""
import numpy as np
import pytest
import scipy.linalg

from modelkit.integrators import GeneralizedAlpha
from pantograph_fmu.multibody.pantograph import default_parameters
from pantograph_fmu.track import TrackProfile
from pantograph_fmu.vehicle import BOGIES, CAR_BODY, Vehicle, at_rest, step


@pytest.fixture(scope="module")
def setup():
    p = default_parameters()
    return p, Vehicle.from_parameters(p)


def natural_frequencies(vehicle):
    """Undamped frequencies [Hz] and the coordinate each mode moves most (by kinetic energy)."""
    eigenvalues, shapes = scipy.linalg.eigh(vehicle.linear_stiffness_N_per_m(), np.diag(vehicle.mass_kg))
    dominant = np.argmax(np.abs(shapes) * np.sqrt(vehicle.mass_kg)[:, None], axis=0)
    return np.sqrt(eigenvalues) / (2 * np.pi), dominant


def test_body_and_bogie_frequencies_against_the_textbook_formulas(setup):
    p, vehicle = setup
    v = lambda name: p[f"vehicle.{name}"]
    frequencies, dominant = natural_frequencies(vehicle)
    # car body on the secondary springs (4) in series with the primary ones (8); bogie mass and contact neglected
    series = 1 / (1 / (4 * v("secondary_stiffness_N_per_m")) + 1 / (8 * v("primary_stiffness_N_per_m")))
    bounce = np.sqrt(series / v("car_body_mass_kg")) / (2 * np.pi)
    pitch = np.sqrt(series * (v("bogie_centre_spacing_m") / 2) ** 2 / v("car_body_pitch_inertia_kgm2")) / (2 * np.pi)
    # a bogie between its primary springs (4) and the secondary ones (2), car body and wheelsets still
    bogie = np.sqrt((4 * v("primary_stiffness_N_per_m") + 2 * v("secondary_stiffness_N_per_m"))
                    / v("bogie_mass_kg")) / (2 * np.pi)
    assert frequencies[dominant == CAR_BODY][0] == pytest.approx(bounce, rel=0.01)
    assert frequencies[dominant == CAR_BODY + 1][0] == pytest.approx(pitch, rel=0.01)
    assert frequencies[np.isin(dominant, BOGIES)][0] == pytest.approx(bogie, rel=0.01)
    assert 0.8 < bounce < 1.5                              # a passenger coach's body bounce


def test_roof_response_to_a_harmonic_rail_against_the_frequency_response(setup):
    """Both rails z = A cos(Ω x): each wheel sees it delayed by its distance behind the first."""
    p, vehicle = setup
    speed = p["run.speed_kmh"] / 3.6
    wavelength, amplitude = 25.0, 1e-3
    wavenumber = 2 * np.pi / wavelength
    omega = wavenumber * speed
    k_contact = 1.5 * vehicle.static_wheel_load_N / vehicle.static_deflection_m
    rail = amplitude * np.exp(-1j * wavenumber * vehicle.wheel_delay_m)
    dynamic = (vehicle.linear_stiffness_N_per_m() - omega ** 2 * np.diag(vehicle.mass_kg)
               + 1j * omega * vehicle.damping_Ns_per_m)
    expected = vehicle.roof_row @ np.linalg.solve(dynamic, vehicle.contact_rows.T @ (k_contact * rail))
    scheme = GeneralizedAlpha.named("hht", 2e-3, 0.05)
    state = at_rest(vehicle)
    t = np.arange(1, 10001) * scheme.h
    roof = np.empty_like(t)
    for i, ti in enumerate(t):
        heights = amplitude * np.cos(wavenumber * (speed * ti - vehicle.wheel_delay_m))
        state = step(vehicle, scheme, state, heights)
        roof[i] = vehicle.roof_row @ state.q
    late = t > 14.0                                 # the start's transient has decayed (ζ ≈ 5 %, 14 s)
    basis = np.column_stack([np.cos(omega * t[late]), -np.sin(omega * t[late])])
    fit, *_ = np.linalg.lstsq(basis, roof[late], rcond=None)
    measured = fit[0] + 1j * fit[1]                 # roof = Re(Ŵ e^{iωt})
    assert abs(measured - expected) < 0.02 * abs(expected)


def test_a_wheel_can_lift_off_and_the_run_goes_on(setup):
    """A 3 mm dip, 1 m long, in both rails at 160 km/h: the rail falls away faster than a wheelset can follow."""
    p, vehicle = setup
    speed = p["run.speed_kmh"] / 3.6
    scheme = GeneralizedAlpha.named("hht", 1e-3, 0.05)
    state = at_rest(vehicle)
    lifted, forces_late = False, []
    for i in range(1, 1501):
        along = speed * i * 1e-3 - 5.0 - vehicle.wheel_delay_m          # the dip starts 5 m ahead
        heights = np.where((along > 0) & (along < 1.0), -1.5e-3 * (1 - np.cos(2 * np.pi * along)), 0.0)
        state = step(vehicle, scheme, state, heights)
        forces, _ = vehicle.contact_forces_N(state.q, heights)
        lifted |= bool(np.any(forces == 0.0))
        if i > 1300:
            forces_late.append(forces)
    assert lifted
    assert np.all(np.array(forces_late) > 0)              # back on the rails
    assert np.mean(forces_late) == pytest.approx(vehicle.static_wheel_load_N, rel=0.02)


def test_vehicle_state_save_and_restore_on_the_irregular_track_is_bit_identical(setup):
    p, vehicle = setup
    track = TrackProfile.from_parameters(p)
    speed = p["run.speed_kmh"] / 3.6
    scheme = GeneralizedAlpha.named("hht", 1e-3, 0.05)

    def rails(t):
        heights = track.heights_m(speed * t - vehicle.wheel_delay_m)
        return heights[vehicle.wheel_rail, np.arange(8)]

    state = at_rest(vehicle)
    for i in range(1, 301):
        state = step(vehicle, scheme, state, rails(i * 1e-3))
        if i == 150:
            saved = state.copy()
    again = saved
    for i in range(151, 301):
        again = step(vehicle, scheme, again, rails(i * 1e-3))
    for name in ("q", "v", "a", "contact_load_N"):
        assert np.array_equal(getattr(state, name), getattr(again, name)), name
    assert np.abs(vehicle.roof_row @ state.q) > 1e-6           # the track moved the roof


@pytest.mark.parametrize("name, value", [("vehicle.car_body_mass_kg", 0.0), ("vehicle.primary_stiffness_N_per_m", -1.0)])
def test_non_physical_vehicle_parameters_are_refused(name, value):
    with pytest.raises(ValueError, match=name.replace(".", r"\.")):
        default_parameters().override(name, value)


@pytest.mark.parametrize("knee_leading", [True, False])
def test_base_motion_follows_the_car_body(knee_leading):
    p = default_parameters().with_overrides({"vehicle.pantograph_knee_leading": knee_leading})
    vehicle = Vehicle.from_parameters(p)
    q = np.zeros(17)
    q[CAR_BODY], q[CAR_BODY + 1], q[CAR_BODY + 2] = 0.01, 0.002, 0.003           # bounce, pitch, roll
    pose, _ = vehicle.base_motion(q, np.zeros(17))
    sign = 1.0 if knee_leading else -1.0
    x_p, h = p["vehicle.pantograph_position_m"], p["vehicle.roof_height_m"]
    # a point above the car body's centre line: the roll does not lift it
    assert pose == pytest.approx([-sign * h * 0.002, 0.01 + x_p * 0.002, sign * 0.002], abs=1e-15)

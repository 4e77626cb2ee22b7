"""Track irregularity: PSD and RMS against the formula, seeding, position only, the smooth switch."""
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.signal import welch

from modelkit.parameters import ParameterError
from pantograph_fmu.multibody.pantograph import default_parameters
from pantograph_fmu.track import TabulatedTrack, TrackProfile, irregularity_psd


@pytest.fixture(scope="module")
def profile():
    p = default_parameters()
    spacing_m = 0.25
    x = np.arange(0.0, 6000.0, spacing_m)
    return p, x, TrackProfile.from_parameters(p).heights_m(x)


def psd_of(p, omega):
    return irregularity_psd(omega, p["track.psd_A_m_rad"], p["track.psd_cutoff_rad_per_m"],
                            p["track.psd_corner_rad_per_m"])


def test_welch_psd_matches_the_formula_band_by_band(profile):
    p, x, z = profile
    spacing_m = x[1] - x[0]
    for rail in z:
        # f in cycles/m, s_f in m²/(cycles/m); 2 km segments resolve the 150 m band edge
        f, s_f = welch(rail, fs=1 / spacing_m, nperseg=8192, window="hann")
        omega, s_omega = 2 * np.pi * f, s_f / (2 * np.pi)
        edges = 2 * np.pi / np.geomspace(150.0, 3.0, 9)                        # eight bands over 3-150 m
        for low, high in zip(edges[:-1], edges[1:]):
            inside = (omega >= low) & (omega < high)
            expected = quad(lambda w: psd_of(p, w), low, high)[0] / (high - low)
            measured = np.trapezoid(s_omega[inside], omega[inside]) / (omega[inside][-1] - omega[inside][0])
            assert measured == pytest.approx(expected, rel=0.2), (low, high)


def test_rms_is_the_square_root_of_the_psd_integral(profile):
    p, _, z = profile
    variance = quad(lambda w: psd_of(p, w), 2 * np.pi / 150.0, 2 * np.pi / 3.0, limit=200)[0]
    for rail in z:
        assert np.std(rail) == pytest.approx(np.sqrt(variance), rel=0.05)
    assert not np.allclose(z[0], z[1])          # each rail has its own phases


def test_seeded_position_only_and_switchable():
    p = default_parameters()
    x = np.linspace(0.0, 600.0, 2401)
    first = TrackProfile.from_parameters(p).heights_m(x)
    assert np.array_equal(first, TrackProfile.from_parameters(p).heights_m(x))
    # a position gives the same height whatever it is evaluated with (the step does not matter)
    one_by_one = np.column_stack([TrackProfile.from_parameters(p).heights_m([xi])[:, 0] for xi in x[::97]])
    assert np.array_equal(one_by_one, first[:, ::97])
    other = TrackProfile.from_parameters(p.with_overrides({"track.seed": 2})).heights_m(x)
    assert not np.allclose(first, other)
    smooth = TrackProfile.from_parameters(p.with_overrides({"track.smooth": True})).heights_m(x)
    assert np.array_equal(smooth, np.zeros_like(smooth))
    with pytest.raises(ParameterError, match="track.seed"):
        p.with_overrides({"track.seed": 1.5})
    with pytest.raises(ValueError, match="track.shortest_wavelength_m"):
        TrackProfile.from_parameters(p.with_overrides({"track.shortest_wavelength_m": 200.0}))


def test_the_tabulated_profile_is_the_harmonic_sum_within_its_error_bound_and_position_only():
    track = TrackProfile.from_parameters(default_parameters())
    table = TabulatedTrack(track, default_parameters()["track.table_spacing_m"])
    x = np.random.default_rng(7).uniform(-30.0, 700.0, 20000)      # a run's wheelsets, out of order
    error = np.abs(table.heights_m(x) - track.heights_m(x)).max()
    assert 0.0 < error <= table.interpolation_bound_m < 2e-9
    # the same interpolant through the nodes, whatever the table covered before
    fresh = TabulatedTrack(track, 0.05)
    step_by_step = np.concatenate([fresh.heights_m(np.array([v])) for v in x[::-1][:500]], axis=1)
    assert np.array_equal(step_by_step, table.heights_m(x[::-1][:500]))
    # coarser nodes: the error grows with the fourth power of the spacing and stays within its bound
    coarse = TabulatedTrack(track, 0.4)
    coarse_error = np.abs(coarse.heights_m(x) - track.heights_m(x)).max()
    assert error * 8 ** 3 < coarse_error <= coarse.interpolation_bound_m
    with pytest.raises(ValueError, match="track.table_spacing_m"):
        TabulatedTrack(track, 0.0)

"""The pantograph–catenary current path of em_fmu: Kirchhoff at the head, symmetry of the rolling
moment, its sign, and the I² law."""
import numpy as np
import pytest

from em_fmu.current_paths import CurrentPath, half_shares
from em_fmu.parameters import default_parameters


@pytest.fixture(scope="module")
def path():
    return CurrentPath.from_parameters(default_parameters())


def _path_with(**overrides):
    return CurrentPath.from_parameters(default_parameters().with_overrides(overrides))


def test_current_is_conserved_at_every_node(path):
    """Kirchhoff: at every point where segments meet, the currents in equal the currents out,
    except the two ends of the path (the wire's far ends feed I, the roof takes it)."""
    s = path.segments(1.7, 0.13, current_A=1000.0)
    nodes = {}
    for a, b, i in zip(s.starts_m, s.ends_m, s.currents_A):
        nodes[tuple(np.round(a, 9))] = nodes.get(tuple(np.round(a, 9)), 0.0) - i
        nodes[tuple(np.round(b, 9))] = nodes.get(tuple(np.round(b, 9)), 0.0) + i
    net = np.array(sorted(nodes.values()))
    feeding = default_parameters()["current.fraction_from_behind"] * 1000.0
    np.testing.assert_allclose(net[np.abs(net) > 1e-9], sorted([-feeding, -(1000.0 - feeding), 1000.0]))
    assert np.sum(np.abs(net) > 1e-9) == 3


def test_current_divider():
    """The shares add up to 1 and follow the resistances: with no support resistance the lever rule."""
    left, right = half_shares(0.2, 0.55, 1e-4, 5e-5)
    assert left + right == pytest.approx(1.0, abs=1e-15)
    assert left / right == pytest.approx((1e-4 * 0.75 + 5e-5) / (1e-4 * 0.35 + 5e-5))


def test_no_rolling_moment_for_a_central_contact_on_a_straight_wire():
    """Mirror symmetry y → −y (wire along the track): the moment vanishes, the force does not."""
    straight = CurrentPath(default_parameters(), _path_with().multibody, stagger_slope=0.0)
    force, moment, _ = straight.head_load_per_A2(1.7, 0.0)
    assert force > 0
    assert abs(moment) < 1e-9 * force * 0.55


def test_mirror_symmetry_with_the_stagger_slope(path):
    """The slope breaks the mirror; mirrored with it (y → −y and slope → −slope) the force is the same
    and the moment changes sign."""
    mirrored = CurrentPath(path.em, path.multibody, -path.stagger_slope)
    force, moment, frame = path.head_load_per_A2(1.7, 0.17)
    force_m, moment_m, frame_m = mirrored.head_load_per_A2(1.7, -0.17)
    assert force_m == pytest.approx(force, rel=1e-9)
    assert moment_m == pytest.approx(-moment, rel=1e-9)
    assert frame_m == pytest.approx(frame, rel=1e-6)


@pytest.mark.parametrize("lateral_m", [0.05, 0.2, 0.4])
def test_rolling_moment_flips_with_the_lateral_position(path, lateral_m):
    """A contact to the left (+y) sends more current through the left half: that loop pushes harder
    and lifts the left side (positive moment about +x); to the right the opposite."""
    left = path.head_load_per_A2(1.7, lateral_m).head_moment_Nm_per_A2
    right = path.head_load_per_A2(1.7, -lateral_m).head_moment_Nm_per_A2
    assert left > 0 > right
    assert left == pytest.approx(-right, rel=1e-3)   # the slope's asymmetry is small


def test_force_goes_with_current_squared(path):
    """Every current scales with I and so does every field: the load scales with I² exactly."""
    arm = path.arm_points_m(1.7)
    centre = np.array([arm["E"][0], 0.0, arm["contact"][1]])
    one = path.head_force_and_moment(path.segments(1.7, 0.1, current_A=1.0), centre)
    rated = path.head_force_and_moment(path.segments(1.7, 0.1, current_A=3200.0), centre)
    np.testing.assert_allclose(rated[0], 3200.0 ** 2 * one[0], rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(rated[1], 3200.0 ** 2 * one[1], rtol=1e-12, atol=1e-18)


def test_wider_head_loops_push_harder(path):
    """The head's halves are loops (out along the strip, back along the head support): farther apart
    supports give larger loops and a larger upward force; a lateral contact outside them is refused."""
    assert _path_with(**{"head.support_half_span_m": 0.7}).head_load_per_A2(1.7, 0.0)[0] > path.head_load_per_A2(1.7, 0.0)[0]
    with pytest.raises(ValueError, match="support_half_span_m"):
        path.segments(1.7, 0.6)


def test_frame_load_follows_the_feeding_direction():
    """The wire's current acts on the arms linearly in the share fed from behind (superposition), and
    fed from behind the wire's current runs forward like the upper arm's, which is nearer the wire
    than the lower arm (whose current runs back): parallel currents attract, the frame is pulled up."""
    frame = {f: _path_with(**{"current.fraction_from_behind": f}).frame_force(1.7, 0.1) for f in (0.0, 0.5, 1.0)}
    assert frame[0.0] + frame[1.0] == pytest.approx(2 * frame[0.5], rel=1e-9, abs=1e-12 * abs(frame[1.0]))
    assert frame[1.0] > frame[0.0]


def test_frame_rates_are_those_of_a_rigid_linkage(path):
    """The head support (shunts, crossbar) follows the head pivot up by about the working height's
    change (the head stays level); the lower-arm pivot and the roof do not move."""
    h, step = 1.7, 1e-5
    up, down = path.segments(h + step, 0.1), path.segments(h - step, 0.1)
    rate = (up.ends_m - down.ends_m) / (2 * step)
    last = len(rate) - 1                       # the link from the lower-arm pivot down to the roof
    np.testing.assert_allclose(rate[last], 0.0, atol=1e-9)
    crossbar = [k for k in range(last) if up.body[k] == "frame" and up.ends_m[k][1] == 0.0][0]
    assert rate[crossbar][2] == pytest.approx(1.0, abs=0.01)


def test_degenerate_geometry_gives_finite_loads():
    """One strip in line with the pivot and no gap between wire and strip axes: zero-length pieces of the
    path are left out instead of dividing by zero, and a point on a segment's end adds nothing."""
    load = _path_with(**{"head.strip_count": 1, "contact_wire.wire_axis_above_contact_m": 0.0,
                         "head.strip_current_depth_m": 0.0}).head_load_per_A2(1.7, 0.1)
    assert np.all(np.isfinite(load)) and load.head_force_N_per_A2 > 0

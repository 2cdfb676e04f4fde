"""Proximity sensors: walls and robots, geometry, and the cheap threshold path."""
import math

import pytest
from hypothesis import given, settings, strategies as st

from arena_sim import SENSOR_ANGLES_DEG, Arena, ArenaConfig, CommandError, TileMap
from arena_sim.sensors import proximity_readings

R, RANGE, L = 0.035, 0.07, 2.0
PS0, PS1, PS2, PS3, PS4, PS5, PS6, PS7 = range(8)


def arena_with(poses):
    cfg = ArenaConfig(robot_count=len(poses))
    return Arena(cfg, TileMap.from_config(cfg), dict(enumerate(poses)))


def test_sensor_layout_is_the_e_puck_ring():
    assert SENSOR_ANGLES_DEG == (-17.0, -49.0, -90.0, -150.0, 150.0, 90.0, 49.0, 17.0)


def test_nothing_in_range_reads_zero():
    a = arena_with([(1.0, 1.0, 0.3), (1.5, 1.5, 0.0)])
    assert a.proximity(0) == (0.0,) * 8
    assert not a.any_proximity_at_least(0, 0.01)


@pytest.mark.parametrize("gap", [0.005, 0.02, 0.05])
def test_wall_in_front(gap):
    x = L - R - gap
    p = arena_with([(x, 1.0, 0.0)]).proximity(0)
    c17 = math.cos(math.radians(17))
    expected = 1 - ((L - x - R * c17) / c17) / RANGE
    assert p[PS0] == pytest.approx(expected) and p[PS7] == pytest.approx(expected)
    assert p[PS1] == p[PS6] and p[PS1] < p[PS0]
    assert p[PS2] == p[PS3] == p[PS4] == p[PS5] == 0.0   # sides and rear see nothing


def test_reading_grows_as_wall_gets_closer():
    readings = [arena_with([(L - R - g, 1.0, 0.0)]).proximity(0)[PS0]
                for g in (0.06, 0.04, 0.02, 0.0)]
    assert readings == sorted(readings) and readings[0] > 0
    assert readings[-1] == pytest.approx(1 - (R / math.cos(math.radians(17)) - R) / RANGE)


def test_wall_behind_and_beside():
    p = arena_with([(L - R - 0.01, 1.0, math.pi)]).proximity(0)   # facing away from wall
    assert p[PS3] > 0 and p[PS4] > 0 and p[PS0] == p[PS7] == 0.0
    p = arena_with([(1.0, R + 0.01, 0.0)]).proximity(0)            # wall on the right
    assert p[PS2] == pytest.approx(1 - 0.01 / RANGE) and p[PS5] == 0.0


def test_corner_sees_both_walls():
    p = arena_with([(R + 0.01, R + 0.01, math.radians(-135))]).proximity(0)
    assert p[PS0] > 0 and p[PS7] > 0 and p[PS2] > 0 and p[PS5] > 0


def test_robot_in_front_and_behind():
    a = arena_with([(1.0, 1.0, 0.0), (1.0 + 2 * R + 0.02, 1.0, 0.0)])
    front = a.proximity(0)
    assert front[PS0] > 0.4 and front[PS0] == pytest.approx(front[PS7])
    assert front[PS3] == front[PS4] == 0.0
    # Rays, as in ARGoS: a robot dead astern sits in the gap between ps3 and ps4 ...
    assert a.proximity(1) == (0.0,) * 8
    # ... one behind-left, on the ps4 axis, is seen by ps4 only.
    d, b = 2 * R + 0.02, math.radians(150)
    a = arena_with([(1.0, 1.0, 0.0), (1.0 + d * math.cos(b), 1.0 + d * math.sin(b), 0.0)])
    rear = a.proximity(0)
    assert rear[PS4] == pytest.approx(1 - 0.02 / RANGE)
    assert rear[PS3] == rear[PS0] == rear[PS7] == 0.0


def test_touching_robot_reads_about_one():
    a = arena_with([(1.0, 1.0, math.pi / 2), (1.0, 1.0 + 2 * R, 0.0)])
    p = a.proximity(0)
    assert max(p) > 0.9
    assert a.any_proximity_at_least(0, 0.9)


def test_readings_are_cached_per_tick_and_refreshed_after_step():
    a = arena_with([(L - R - 0.06, 1.0, 0.0)])
    a.set_wheels(0, 0.16, 0.16)
    before = a.proximity(0)
    assert a.proximity(0) is before
    a.step()
    assert a.proximity(0)[PS0] > before[PS0]


def test_threshold_validation():
    a = arena_with([(1.0, 1.0, 0.0)])
    for bad in (0.0, -0.1, 1.5):
        with pytest.raises(CommandError):
            a.any_proximity_at_least(0, bad)


@settings(max_examples=300, deadline=None)
@given(x=st.floats(R, L - R), y=st.floats(R, L - R), th=st.floats(-math.pi, math.pi),
       dist=st.floats(2 * R, 2 * R + 0.12), bearing=st.floats(-math.pi, math.pi),
       threshold=st.floats(0.01, 1.0))
def test_cheap_threshold_path_agrees_with_full_readings(x, y, th, dist, bearing, threshold):
    ox, oy = x + dist * math.cos(bearing), y + dist * math.sin(bearing)
    poses = [(x, y, th)]
    if R <= ox <= L - R and R <= oy <= L - R:
        poses.append((ox, oy, 0.0))
    a = arena_with(poses)
    fresh = arena_with(poses)
    assert fresh.any_proximity_at_least(0, threshold) == (max(a.proximity(0)) >= threshold)
    assert all(0.0 <= v <= 1.0 for v in a.proximity(0))


# e-puck hardware bearings (degrees from the heading, positive = the robot's left), written
# out here rather than read from the code under test: ps0 front-right, ps7 front-left.
EPUCK_PS0_DEG, EPUCK_PS1_DEG, EPUCK_PS7_DEG = -17.0, -49.0, 17.0


def _on_ray(x, y, heading, bearing_deg, gap):
    """Centre of a robot whose near side is ``gap`` beyond the body edge along the sensor ray
    at ``bearing_deg``: the ray passes through its centre, so it hits after exactly ``gap``."""
    a = heading + math.radians(bearing_deg)
    return (x + (R + gap + R) * math.cos(a), y + (R + gap + R) * math.sin(a), 0.0)


@pytest.mark.parametrize("heading_deg", [0.0, 90.0, 200.0])
@pytest.mark.parametrize("bearing_deg, seen_by", [(EPUCK_PS0_DEG, PS0), (EPUCK_PS7_DEG, PS7)])
def test_robot_on_one_front_ray_is_seen_by_that_sensor_only(heading_deg, bearing_deg, seen_by):
    # Worked by hand for heading 0, gap 0.02 m, robot on the -17 deg ray: its centre is
    # 0.09 m out at -17 deg, i.e. 0.0503 m from the ps7 ray line and 0.0477 m from the ps1
    # one, both more than R = 0.035 m: only ps0 hits it, after 0.02 m -> 1 - 0.02 / 0.07.
    # The placement is symmetric (+17 deg for ps7) and rotation invariant.
    me = (1.0, 1.0, math.radians(heading_deg))
    other = _on_ray(*me, bearing_deg, 0.02)
    expected = [0.0] * 8
    expected[seen_by] = 1 - 0.02 / RANGE
    assert arena_with([me, other]).proximity(0) == pytest.approx(expected, abs=1e-9)
    assert proximity_readings(*me, R, RANGE, L, True, [other[:2]], R) == pytest.approx(
        expected, abs=1e-9)


def test_wall_on_the_right_reaches_the_right_hand_rays_only():
    # Heading east 0.01 m off the bottom wall (y = 0) -- on the robot's right. A ray at
    # bearing b (< 0) starts at height y + R sin b and falls by |sin b| per metre, so it
    # meets the wall after (y + R sin b) / |sin b|; ps0 (-17 deg) would need 0.119 m > range.
    y = R + 0.01
    p = arena_with([(1.0, y, 0.0)]).proximity(0)

    def hits(bearing_deg):
        s = abs(math.sin(math.radians(bearing_deg)))
        return 1 - ((y - R * s) / s) / RANGE

    expected = (0.0, hits(EPUCK_PS1_DEG), hits(-90.0), hits(-150.0), 0.0, 0.0, 0.0, 0.0)
    assert p == pytest.approx(expected, abs=1e-9)
    assert p[PS2] == pytest.approx(1 - 0.01 / RANGE)      # straight down: the bare gap
    assert p[PS3] == pytest.approx(1 - 0.055 / RANGE)     # (0.045 - 0.0175) / 0.5 = 0.055 m


@settings(max_examples=200, deadline=None)
@given(x=st.floats(R, L - R), y=st.floats(R, L - R), th=st.floats(-math.pi, math.pi),
       dist=st.floats(2 * R, 2 * R + 0.12), bearing=st.floats(-math.pi, math.pi),
       threshold=st.floats(0.01, 1.0), mask=st.integers(0, 255))
def test_a_sensor_mask_counts_only_the_sensors_it_names(x, y, th, dist, bearing, threshold, mask):
    ox, oy = x + dist * math.cos(bearing), y + dist * math.sin(bearing)
    poses = [(x, y, th)]
    if R <= ox <= L - R and R <= oy <= L - R:
        poses.append((ox, oy, 0.0))
    readings = arena_with(poses).proximity(0)
    watched = [i for i in range(8) if mask >> i & 1] or list(range(8))
    assert arena_with(poses).any_proximity_at_least(0, threshold, mask) == \
        any(readings[i] >= threshold for i in watched)


FRONT_MASK = (1 << PS0) | (1 << PS1) | (1 << PS6) | (1 << PS7)


@settings(max_examples=300, deadline=None)
@given(x=st.floats(R, L - R), y=st.floats(R, L - R), th=st.floats(-math.pi, math.pi),
       crowd=st.lists(st.tuples(st.floats(2 * R, 2 * R + 0.12), st.floats(-math.pi, math.pi)), max_size=6),
       threshold=st.floats(0.01, 1.0),
       mask=st.one_of(st.just(FRONT_MASK), st.just(1 << PS0), st.integers(1, 254)))
def test_a_watched_sensor_check_in_a_crowd_agrees_with_the_full_readings(x, y, th, crowd, threshold, mask):
    # the uncached check traces the watched rays only, against the walls and robots that
    # could bring a reading up to the threshold (and, for forward rays, none wholly behind)
    poses = [(x, y, th)]
    for dist, bearing in crowd:
        ox, oy = x + dist * math.cos(bearing), y + dist * math.sin(bearing)
        if R <= ox <= L - R and R <= oy <= L - R and all(
                math.hypot(ox - px, oy - py) >= 2 * R for px, py, _ in poses):
            poses.append((ox, oy, 0.0))
    readings = arena_with(poses).proximity(0)
    watched = [i for i in range(8) if mask >> i & 1]
    assert arena_with(poses).any_proximity_at_least(0, threshold, mask) == \
        any(readings[i] >= threshold for i in watched)


@pytest.mark.parametrize("bearing_deg, reached", [(-70.0, True), (70.0, True), (-120.0, False), (150.0, False)])
def test_a_robot_beside_and_slightly_behind_the_nose_still_reaches_a_front_ray(bearing_deg, reached):
    # 0.075 m out at -70 deg: its centre is only 0.026 m ahead (less than R), yet the ps1 ray
    # (-49 deg) meets it after ~0.013 m (reads ~0.82): a check of the front rays must not
    # drop it; at -120 / 150 deg it is wholly behind the nose and no front ray reaches it
    me = (1.0, 1.0, 0.0)
    b = math.radians(bearing_deg)
    other = (1.0 + 0.075 * math.cos(b), 1.0 + 0.075 * math.sin(b), 0.0)
    full = arena_with([me, other]).proximity(0)
    assert (max(full[i] for i in (PS0, PS1, PS6, PS7)) >= 0.5) == reached
    assert arena_with([me, other]).any_proximity_at_least(0, 0.5, FRONT_MASK) == reached


def test_an_obstacle_behind_wakes_a_robot_watching_all_sensors_but_not_one_watching_its_front():
    # robot 0 heads +x; robot 1 sits behind-left of it, on the ps4 axis, nearly touching
    d, b = 2 * R + 0.005, math.radians(150)
    a = arena_with([(1.0, 1.0, 0.0), (1.0 + d * math.cos(b), 1.0 + d * math.sin(b), 0.0)])
    front = 0b11000011  # ps0, ps1, ps6, ps7
    assert a.any_proximity_at_least(0, 0.5)
    assert not a.any_proximity_at_least(0, 0.5, front)
    assert a.any_proximity_at_least(0, 0.5, 1 << PS4)


def test_a_bad_sensor_mask_is_refused():
    a = arena_with([(1.0, 1.0, 0.0)])
    for bad in (-1, 256):
        with pytest.raises(CommandError, match="mask"):
            a.any_proximity_at_least(0, 0.5, bad)

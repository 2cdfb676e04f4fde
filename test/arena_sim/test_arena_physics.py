"""pymunk arena: placement, differential drive, walls, collisions, determinism."""
import math

import numpy as np
import pytest

from arena_sim import Arena, ArenaConfig, CommandError, PlacementError, TileMap, UnknownRobotError

R = 0.035


def make(seed=0, poses=None, **kw):
    cfg = ArenaConfig(seed=seed, **kw)
    return Arena(cfg, TileMap.from_config(cfg), poses)


def drive_randomly(arena, ticks, seed, every=20):
    rng = np.random.default_rng(seed)
    for k in range(ticks):
        if k % every == 0:
            for rid in arena.robot_ids:
                arena.set_wheels(rid, *rng.uniform(-0.05, 0.2, 2))  # > max: tests clamping
        arena.step()
        yield k


def pair_min_distance(xy):
    d = np.sqrt(((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1))
    np.fill_diagonal(d, np.inf)
    return d.min()


def test_initial_placement_inside_non_overlapping_and_seeded():
    a, b, c = make(4), make(4), make(5)
    assert a.robot_ids == tuple(range(20))
    assert a.poses() == b.poses()
    assert a.poses() != c.poses()
    xy = a.positions()
    assert (xy >= R).all() and (xy <= 2.0 - R).all()
    assert pair_min_distance(xy) >= 2 * R
    assert all(-math.pi <= th <= math.pi for _, _, th in a.poses().values())


def test_physics_is_deterministic_for_a_seed():
    a, b = make(9), make(9)
    for _ in zip(drive_randomly(a, 500, seed=1), drive_randomly(b, 500, seed=1)):
        pass
    assert a.poses() == b.poses()          # bit for bit
    c = make(9)
    list(drive_randomly(c, 500, seed=2))   # other commands, other outcome
    assert c.poses() != a.poses()


def test_robots_stay_inside_walls_and_do_not_overlap_at_full_speed():
    arena = make(1)
    tol = 0.006   # transient solver overlap: at most ~2 substeps of approach
    worst_wall, worst_pair = 0.0, 0.0
    for _ in drive_randomly(arena, 3000, seed=3, every=40):
        xy = arena.positions()
        worst_wall = max(worst_wall, R - xy.min(), xy.max() - (2.0 - R))
        worst_pair = max(worst_pair, 2 * R - pair_min_distance(xy))
    assert worst_wall < tol
    assert worst_pair < tol
    assert worst_wall > 0   # robots did reach the walls, so the test exercised them


def test_head_on_collision_stops_both_robots():
    arena = make(poses={0: (0.8, 1.0, 0.0), 1: (1.2, 1.0, math.pi)}, robot_count=2)
    arena.set_wheels(0, 0.16, 0.16)
    arena.set_wheels(1, 0.16, 0.16)
    for _ in range(40):
        arena.step()
        (x0, y0, _), (x1, y1, _) = arena.pose(0), arena.pose(1)
        assert x1 - x0 > 2 * R - 0.007      # never passes through
    assert x1 - x0 == pytest.approx(2 * R, abs=0.002)
    assert y0 == pytest.approx(1.0, abs=1e-6) and y1 == pytest.approx(1.0, abs=1e-6)
    assert (x0 + x1) / 2 == pytest.approx(1.0, abs=1e-6)   # symmetric push


def test_pressing_into_a_wall_holds_the_robot_at_the_wall():
    arena = make(poses={0: (1.9, 1.0, 0.0)}, robot_count=1)
    arena.set_wheels(0, 0.16, 0.16)
    for _ in range(50):
        arena.step()
    x, y, _ = arena.pose(0)
    assert x == pytest.approx(2.0 - R, abs=0.001)
    assert y == pytest.approx(1.0, abs=1e-6)


def test_wall_contact_lets_the_robot_slide_along_it():
    arena = make(poses={0: (1.0, 1.9, math.radians(45))}, robot_count=1)
    arena.set_wheels(0, 0.1, 0.1)
    for _ in range(30):
        arena.step()
    x, y, _ = arena.pose(0)
    assert y == pytest.approx(2.0 - R, abs=0.001)
    assert x > 1.15   # the tangential component keeps moving it


def test_differential_drive_kinematics():
    arena = make(poses={0: (1.0, 1.0, 0.0)}, robot_count=1)
    arena.set_wheels(0, 0.1, 0.1)
    for _ in range(10):
        arena.step()
    x, y, th = arena.pose(0)
    # one 20 ms substep of actuation lag (velocity takes effect on the next substep)
    assert x - 1.0 == pytest.approx(0.1 - 0.1 * 0.02, abs=1e-6)
    assert y == pytest.approx(1.0, abs=1e-9) and th == pytest.approx(0.0, abs=1e-12)

    arena.set_wheels(0, -0.05, 0.05)    # spin on the spot, omega = 0.1 / 0.053
    for _ in range(10):
        arena.step()
    x2, y2, th2 = arena.pose(0)
    assert th2 == pytest.approx(0.1 / 0.053, abs=1e-9)
    assert math.hypot(x2 - x, y2 - y) < 0.003   # only the lagging substep translates


def test_set_wheels_clamps_and_validates():
    arena = make(robot_count=2)
    assert arena.set_wheels(0, 1.0, -1.0) == (0.16, -0.16)
    assert arena.wheels(0) == (0.16, -0.16)
    with pytest.raises(CommandError, match="left"):
        arena.set_wheels(0, float("nan"), 0.0)
    with pytest.raises(CommandError, match="right"):
        arena.set_wheels(0, 0.0, "fast")
    with pytest.raises(UnknownRobotError):
        arena.set_wheels(7, 0.0, 0.0)
    with pytest.raises(UnknownRobotError):
        arena.pose(-1)


def test_ground_is_tile_under_centre():
    arena = make(7)
    list(drive_randomly(arena, 200, seed=0))
    grounds = arena.grounds().tolist()
    for rid in arena.robot_ids:
        x, y, _ = arena.pose(rid)
        assert arena.ground(rid) == arena.tiles.colour_at(min(max(x, 0), 2), min(max(y, 0), 2))
        assert grounds[rid] == arena.ground(rid)


@pytest.mark.parametrize("poses, match", [
    ({0: (0.5, 0.5, 0.0), 1: (0.55, 0.5, 0.0)}, "overlap"),
    ({0: (0.01, 0.5, 0.0), 1: (1.0, 1.0, 0.0)}, "outside"),
    ({0: (0.5, 0.5, 0.0)}, "exactly"),
    ({0: (0.5, 0.5, float("nan")), 1: (1.0, 1.0, 0.0)}, "non-finite"),
])
def test_bad_initial_poses(poses, match):
    with pytest.raises(PlacementError, match=match):
        make(poses=poses, robot_count=2)


def test_no_room_raises_placement_error():
    with pytest.raises(PlacementError, match="no room"):
        make(arena_size_m=0.3, tiles_per_side=3, robot_count=20)


def test_time_and_steps():
    arena = make(robot_count=3)
    for _ in range(25):
        arena.step()
    assert arena.steps == 25 and arena.time_s == pytest.approx(2.5)

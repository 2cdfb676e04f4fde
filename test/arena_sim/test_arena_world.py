"""World facade: the node's tick protocol, determinism, sleeping robots."""
import dataclasses
import math
from dataclasses import dataclass

import pytest

from arena_sim import ArenaConfig, Command, CommandError, Observation, World

R = 0.035


@dataclass(frozen=True)
class Pkt:
    sender: int
    tick: int
    payload: bytes = b"vote"


def policy(obs: Observation, rng_value: float) -> Command:
    """A toy controller: turn away from obstacles, chat now and then, sometimes sleep."""
    if max(obs.proximity) > 0.2:
        left, right = -0.1, 0.1
    else:
        left, right = 0.16, 0.16 - 0.05 * rng_value
    outbox = [Pkt(obs.robot_id, obs.tick)] if (obs.tick + obs.robot_id) % 7 == 0 else []
    sleep = obs.tick + 1 + int(rng_value * 4)
    return Command(left, right, outbox, sleep_until_tick=sleep, wake_on_radio=True,
                   wake_on_proximity=0.3)


def run(world, ticks, order=1):
    trace = []
    for _ in range(ticks):
        due = world.due_robots()
        answers = {}
        for rid in due:
            obs = world.observation(rid)
            trace.append(obs)
            answers[rid] = policy(obs, ((obs.tick * 31 + rid * 17) % 100) / 100)
        for rid in sorted(answers)[::order]:
            world.apply(rid, answers[rid])
        assert world.pending_answers() == []
        world.step_tick()
    return trace


def test_world_is_deterministic_for_a_seed():
    a, b = World(ArenaConfig(seed=21)), World(ArenaConfig(seed=21))
    ta, tb = run(a, 500), run(b, 500)
    assert ta == tb
    assert a.snapshot().poses == b.snapshot().poses
    assert a.radio_stats() == b.radio_stats() and a.radio_stats().delivered > 0
    c = World(ArenaConfig(seed=22))
    assert run(c, 500) != ta


def test_apply_order_does_not_matter():
    a, b = World(ArenaConfig(seed=5)), World(ArenaConfig(seed=5))
    assert run(a, 200, order=1) == run(b, 200, order=-1)
    assert a.snapshot().poses == b.snapshot().poses


def test_each_tick_sample_is_counted_exactly_once():
    world = World(ArenaConfig(seed=8))
    trace = run(world, 300)
    for rid in world.robot_ids:
        mine = [o for o in trace if o.robot_id == rid]
        assert mine[0].tick == 0 and mine[0].ground_white_ticks + mine[0].ground_black_ticks == 1
        for prev, cur in zip(mine, mine[1:]):
            assert cur.ground_white_ticks + cur.ground_black_ticks == cur.tick - prev.tick
    assert any(o.ground_white_ticks + o.ground_black_ticks > 1 for o in trace)  # sleepers


def test_robot_stepped_every_tick_gets_its_current_ground():
    world = World(ArenaConfig(seed=3, robot_count=4))
    for _ in range(100):
        for rid in world.due_robots():
            obs = world.observation(rid)
            assert (obs.ground_white_ticks, obs.ground_black_ticks) == \
                ((1, 0) if obs.ground == 0 else (0, 1))
            world.apply(rid, Command(0.16, 0.1))
        assert world.due_robots() == list(world.robot_ids)
        world.step_tick()


def test_ground_counts_of_a_sleeper_match_the_tiles_it_crossed():
    world = World(ArenaConfig(seed=4, robot_count=1), {0: (0.2, 1.0, 0.0)})
    world.observation(0)
    world.apply(0, Command(0.1, 0.1, sleep_until_tick=100))
    colours = []
    for _ in range(100):
        world.step_tick()
        colours.append(world.arena.ground(0))
        assert world.due_robots() == ([0] if world.tick == 100 else [])
    obs = world.observation(0)
    assert obs.tick == 100
    assert (obs.ground_white_ticks, obs.ground_black_ticks) == \
        (colours.count(0), colours.count(1))


def two_robots(gap=0.3, **kw):
    return World(ArenaConfig(seed=1, robot_count=2, **kw),
                 {0: (1.0, 1.0, 0.0), 1: (1.0 + gap, 1.0, 0.0)})


def test_radio_arrives_in_the_next_observation():
    world = two_robots()
    world.observation(0), world.observation(1)
    world.apply(0, Command(outbox=[Pkt(0, 0)]))
    world.apply(1, Command())
    world.step_tick()
    assert world.observation(1).radio == (Pkt(0, 0),)
    assert world.observation(0).radio == ()


def test_out_of_range_robot_hears_nothing():
    world = two_robots(gap=0.51)
    world.observation(0)
    world.apply(0, Command(outbox=[Pkt(0, 0)]))
    world.step_tick()
    assert world.observation(1).radio == ()
    assert world.radio_stats().unheard == 1


def test_sleeper_keeps_packets_and_wakes_on_radio():
    world = two_robots()
    for rid in (0, 1):
        world.observation(rid)
    world.apply(0, Command(sleep_until_tick=3))
    world.apply(1, Command(sleep_until_tick=1000, wake_on_radio=True))
    for _ in range(3):
        world.step_tick()
    assert world.due_robots() == [0]
    world.observation(0)
    world.apply(0, Command(outbox=[Pkt(0, 3), Pkt(0, 3, b"second")], sleep_until_tick=1000))
    world.step_tick()
    assert world.due_robots() == [1]
    assert world.observation(1).radio == (Pkt(0, 3), Pkt(0, 3, b"second"))
    assert world.observation(1).ground_white_ticks + world.observation(1).ground_black_ticks == 4


def test_sleeping_robot_keeps_driving_and_wakes_before_the_wall():
    world = World(ArenaConfig(seed=1, robot_count=1), {0: (1.5, 1.0, 0.0)})
    world.observation(0)
    world.apply(0, Command(0.16, 0.16, sleep_until_tick=10_000, wake_on_proximity=0.5))
    ticks = 0
    while not world.due_robots():
        world.step_tick()
        ticks += 1
        assert ticks < 100
    obs = world.observation(0)
    assert max(obs.proximity) >= 0.5
    x = world.arena.pose(0)[0]
    assert x > 1.8 and 2.0 - R - x > 0.005     # woken near, but before touching, the wall


def test_a_robot_watching_its_front_sleeps_through_an_obstacle_behind_it():
    # robot 1 drives into robot 0 from behind-left, along robot 0's ps4 axis (150 degrees);
    # robot 0 stands still and watches ps0, ps1, ps6, ps7 only
    back = (1.0 + 0.2 * math.cos(math.radians(150)), 1.0 + 0.2 * math.sin(math.radians(150)),
            math.radians(-30))
    world = World(ArenaConfig(seed=1, robot_count=2), {0: (1.0, 1.0, 0.0), 1: back})
    for rid in (0, 1):
        world.observation(rid)
    world.apply(0, Command(0.0, 0.0, sleep_until_tick=200, wake_on_proximity=0.5,
                           wake_proximity_mask=0b11000011))
    world.apply(1, Command(0.16, 0.16, sleep_until_tick=200))
    rear_woken = World(ArenaConfig(seed=1, robot_count=2), {0: (1.0, 1.0, 0.0), 1: back})
    for rid in (0, 1):
        rear_woken.observation(rid)
    rear_woken.apply(0, Command(0.0, 0.0, sleep_until_tick=200, wake_on_proximity=0.5))
    rear_woken.apply(1, Command(0.16, 0.16, sleep_until_tick=200))
    woken_at = None
    for tick in range(1, 100):  # (later it is pushed into the wall ahead: its front wakes it)
        world.step_tick()
        rear_woken.step_tick()
        assert 0 not in world.due_robots()
        if woken_at is None and 0 in rear_woken.due_robots():
            woken_at = tick
            rear_woken.observation(0)
            rear_woken.apply(0, Command(0.0, 0.0, sleep_until_tick=200, wake_on_proximity=0.5))
    assert woken_at is not None  # the all-sensor lease did wake on the robot behind
    assert world.arena.proximity(0)[4] >= 0.5   # it is right there


def test_a_robot_turning_away_from_a_wall_sleeps_until_its_front_is_clear():
    # facing the east wall from 2 cm, turning in place: due at the first tick its front
    # sensors all read below the threshold, not before (and not at each tick of the turn)
    front, threshold = (0, 1, 6, 7), 0.3
    world = World(ArenaConfig(seed=1, robot_count=1), {0: (2.0 - R - 0.02, 1.0, 0.0)})
    assert max(world.observation(0).proximity[i] for i in front) >= threshold
    world.apply(0, Command(0.16, -0.16, sleep_until_tick=10_000, wake_on_proximity=threshold,
                           wake_proximity_mask=sum(1 << i for i in front), wake_when_clear=True))
    for tick in range(1, 200):
        world.step_tick()
        clear = max(world.arena.proximity(0)[i] for i in front) < threshold
        assert (0 in world.due_robots()) == clear, tick
        if clear:
            break
    assert clear and tick > 1  # it took a few ticks of turning, slept through them


def test_a_robot_resumed_at_a_clear_drives_its_resume_wheels_asleep_and_is_told_so():
    # as above, but the answer says what to do at a clear before tick 150: stop there (so that
    # nothing comes into view again before 150)
    front, threshold = (0, 1, 6, 7), 0.3
    world = World(ArenaConfig(seed=1, robot_count=1), {0: (2.0 - R - 0.02, 1.0, 0.0)})
    world.observation(0)
    world.apply(0, Command(0.16, -0.16, sleep_until_tick=10_000, wake_on_proximity=threshold,
                           wake_proximity_mask=sum(1 << i for i in front), wake_when_clear=True,
                           resume_before_tick=150, resume_left=0.0, resume_right=0.0))
    resumed_at = None
    for tick in range(1, 150):
        world.step_tick()
        assert world.due_robots() == []  # the clear does not wake it
        if resumed_at is None and world.arena.wheels(0) == (0.0, 0.0):
            resumed_at = world.tick
            assert max(world.arena.proximity(0)[i] for i in front) < threshold  # at its clear
            lease = world.scheduler.lease(0)
            assert (lease.sleep_until_tick, lease.wake_when_clear) == (150, False)
    assert resumed_at is not None and resumed_at > 1
    world.step_tick()
    assert world.tick == 150 and world.due_robots() == [0]  # the walk's next change: stepped
    assert world.observation(0).resumed
    world.apply(0, Command(0.0, 0.0, sleep_until_tick=155))
    for _ in range(5):
        world.step_tick()
    assert world.due_robots() == [0] and not world.observation(0).resumed  # told once


def test_a_bad_resume_is_refused_and_changes_nothing():
    world = two_robots()
    world.observation(0)
    with pytest.raises(CommandError, match="resume_left"):
        world.apply(0, Command(0.1, 0.1, sleep_until_tick=50, wake_on_proximity=0.3, wake_when_clear=True,
                               resume_before_tick=9, resume_left=float("nan")))
    with pytest.raises(CommandError, match="needs wake_when_clear"):
        world.apply(0, Command(0.1, 0.1, sleep_until_tick=50, resume_before_tick=9))
    assert world.arena.wheels(0) == (0.0, 0.0) and world.scheduler.lease(0) is None


@dataclass(frozen=True)
class Kinded:
    sender: int
    stamp_tick: int
    kind: int


def test_a_radio_filter_hands_over_only_what_the_robot_reads_and_does_not_wake_it_for_the_rest():
    world = two_robots()
    world.observation(0), world.observation(1)
    # robot 1 reads kind 1 stamped from tick 4 on, and would wake on radio
    world.apply(1, Command(sleep_until_tick=9, wake_on_radio=True, radio_from_tick=4, radio_kinds=(1,)))
    world.apply(0, Command(outbox=[Kinded(0, 0, 1), Kinded(0, 0, 2)]))
    woken = []
    for tick in range(1, 9):
        world.step_tick()  # delivers what robot 0 sent at the tick before
        due = world.due_robots()
        if 1 in due:
            woken.append(tick)
            break
        world.observation(0)
        world.apply(0, Command(outbox=[Kinded(0, tick, 1), Kinded(0, tick, 2)]))
    # packets stamped 0-3 of either kind and kind 2 never woke it; kind 1 stamped 4 did, at 5
    assert woken == [5]
    assert world.radio_stats().delivered == 10  # all of them reached its radio
    assert [(p.stamp_tick, p.kind) for p in world.observation(1).radio] == [(4, 1)]


def test_a_bad_radio_filter_is_refused_and_changes_nothing():
    world = two_robots()
    world.observation(0)
    for kw, match in ((dict(radio_from_tick=-1), "radio_from_tick"), (dict(radio_from_tick=2.5), "radio_from_tick"),
                      (dict(radio_kinds=(1, 300)), "radio_kinds"),
                      (dict(radio_kinds=tuple(range(257))), "radio_kinds")):
        with pytest.raises(CommandError, match=match):
            world.apply(0, Command(0.1, 0.1, sleep_until_tick=50, **kw))
        assert world.arena.wheels(0) == (0.0, 0.0) and world.scheduler.lease(0) is None


def _heard(world, rid):
    return [(p.sender, p.stamp_tick) for p in world.observation(rid).radio]


@dataclass(frozen=True)
class Beacon:
    sender: int
    stamp_tick: int
    payload: bytes = b"opinion"


def _robot_0_repeating(sleep_until, start, period, until, ticks):
    """Two robots at tick 0: robot 0 answers with a repeat schedule, robot 1 just sleeps."""
    world = two_robots()
    for rid in (0, 1):
        world.observation(rid)
    world.apply(0, Command(sleep_until_tick=sleep_until, repeat=[Beacon(0, 0)], repeat_from_tick=start,
                           repeat_period_ticks=period, repeat_until_tick=until))
    world.apply(1, Command(sleep_until_tick=50))
    for _ in range(ticks):
        world.step_tick()
    return world


def test_a_repeat_goes_out_on_its_schedule_while_the_robot_sleeps_as_if_it_had_sent_it():
    world = _robot_0_repeating(50, 3, 4, 12, ticks=20)
    # sent at 3, 7, 11 (not 15: before until), stamped with those ticks; robot 0 never stepped
    assert world.due_robots() == []
    assert [(s, t) for s, t in _heard(world, 1)] == [(0, 3), (0, 7), (0, 11)]
    assert world.radio_stats().sent == 3
    assert world.take_sent_by_kind() == {None: 3} and world.take_sent_by_kind() == {}


def test_a_repeat_ends_when_the_robot_is_next_due():
    world = _robot_0_repeating(5, 1, 1, 100, ticks=5)
    assert world.due_robots() == [0]
    world.observation(0)
    world.apply(0, Command(sleep_until_tick=50))  # its new answer has no repeat
    for _ in range(10):
        world.step_tick()
    assert [t for _, t in _heard(world, 1)] == [1, 2, 3, 4]  # tick 5 was its own step


@pytest.mark.parametrize("kw, match", [
    (dict(repeat=[Beacon(1, 0)], repeat_from_tick=2, repeat_period_ticks=1, repeat_until_tick=9), "sender"),
    (dict(repeat=[Beacon(0, 0)], repeat_from_tick=0, repeat_period_ticks=1, repeat_until_tick=9), "first tick"),
    (dict(repeat=[Beacon(0, 0)], repeat_from_tick=2, repeat_period_ticks=0, repeat_until_tick=9), "period"),
    (dict(repeat=[Beacon(0, 0)], repeat_from_tick=2.0, repeat_period_ticks=1, repeat_until_tick=9), "int"),
    (dict(repeat=[Beacon(0, 0)] * 9, repeat_from_tick=2, repeat_period_ticks=1, repeat_until_tick=9), "at most"),
])
def test_a_bad_repeat_is_refused_and_changes_nothing(kw, match):
    world = two_robots()
    world.observation(0)
    with pytest.raises(CommandError, match=match):
        world.apply(0, Command(0.1, 0.1, sleep_until_tick=50, **kw))
    assert world.arena.wheels(0) == (0.0, 0.0) and world.scheduler.lease(0) is None
    world.step_tick()
    world.step_tick()
    assert world.radio_stats().sent == 0


def test_protocol_errors_leave_no_side_effects():
    world = two_robots()
    with pytest.raises(CommandError, match="without an observation"):
        world.apply(0, Command())
    world.observation(0)
    with pytest.raises(CommandError, match="sender"):
        world.apply(0, Command(0.1, 0.1, outbox=[Pkt(1, 0)]))
    with pytest.raises(CommandError, match="wake_on_proximity"):
        world.apply(0, Command(0.1, 0.1, wake_on_proximity=3.0))
    with pytest.raises(CommandError, match="proximity_mask"):
        world.apply(0, Command(0.1, 0.1, wake_on_proximity=0.5, wake_proximity_mask=300))
    with pytest.raises(CommandError, match="wake_when_clear"):
        world.apply(0, Command(0.1, 0.1, wake_when_clear=True))
    with pytest.raises(CommandError, match="left"):
        world.apply(0, Command(float("inf"), 0.1))
    assert world.arena.wheels(0) == (0.0, 0.0) and world.radio_stats().sent == 0
    world.apply(0, Command(0.1, 0.1))
    with pytest.raises(CommandError, match="second"):
        world.apply(0, Command())
    with pytest.raises(CommandError):
        world.observation(1)
        world.apply(1, "go")


def test_observation_is_stable_within_a_tick_and_frozen():
    world = two_robots()
    obs = world.observation(0)
    assert world.observation(0) is obs
    with pytest.raises(dataclasses.FrozenInstanceError):
        obs.ground = 1
    assert len(obs.proximity) == 8 and obs.tick == 0 and obs.robot_id == 0


def test_unanswered_robot_holds_wheels_and_is_due_again():
    world = two_robots()
    world.observation(0)
    world.apply(0, Command(0.1, 0.1, sleep_until_tick=50))
    world.observation(1)
    world.apply(1, Command(0.05, 0.05))
    world.step_tick()
    assert world.due_robots() == [1]
    world.observation(1)
    assert world.pending_answers() == [1]
    x = world.arena.pose(1)[0]
    world.step_tick()                          # robot 1 never answered tick 1
    assert world.arena.pose(1)[0] - x == pytest.approx(0.005, abs=1e-4)
    assert world.due_robots() == [1]


def test_snapshot():
    world = World(ArenaConfig(seed=2))
    run(world, 10)
    snap = world.snapshot()
    assert snap.tick == 10 and snap.time_s == pytest.approx(1.0)
    assert sorted(snap.poses) == list(range(20))
    assert snap.tiles.shape == (20, 20) and int(snap.tiles.sum()) == 136
    assert (snap.arena_size_m, snap.tile_size_m, snap.robot_radius_m) == \
        (2.0, pytest.approx(0.1), 0.035)


def trace_digest():
    import hashlib
    w = World(ArenaConfig(seed=13, radio_loss_prob=0.2))
    trace = run(w, 150)
    blob = repr((w.snapshot().poses, [(o.tick, o.robot_id, o.ground, o.proximity, o.radio)
                                      for o in trace], w.radio_stats()))
    return hashlib.sha256(blob.encode()).hexdigest()


_CHILD = """
import sys
sys.path[:0] = {paths!r}
from test_arena_world import trace_digest
print(trace_digest())
"""


def test_separate_processes_agree_bit_for_bit():
    # Guards against anything keyed on hash(), set order or object addresses.
    import os
    import pathlib
    import subprocess
    import sys
    here = pathlib.Path(__file__).resolve().parent
    paths = [str(here), str(here.parents[1] / "src" / "arena_sim")]
    digests = {trace_digest()}
    for hash_seed in ("1", "2"):
        env = dict(os.environ, PYTHONHASHSEED=hash_seed)
        out = subprocess.run([sys.executable, "-c", _CHILD.format(paths=paths)], env=env,
                             capture_output=True, text=True, check=True, timeout=300)
        digests.add(out.stdout.strip())
    assert len(digests) == 1


def test_tiny_swarms_work():
    empty = World(ArenaConfig(robot_count=0))
    assert empty.due_robots() == [] and empty.robot_ids == ()
    empty.step_tick()
    assert empty.tick == 1 and empty.snapshot().poses == {}
    solo = World(ArenaConfig(robot_count=1, seed=3))
    solo.observation(0)
    solo.apply(0, Command(0.1, 0.1, outbox=[Pkt(0, 0)]))
    solo.step_tick()
    assert solo.observation(0).radio == () and solo.radio_stats().unheard == 1

"""Wake scheduler: lease rules, consumption, ground accumulation."""
import numpy as np
import pytest

from arena_sim import BLACK, WHITE, SchedulerError, UnknownRobotError, WakeScheduler

NO_RADIO: dict = {}


def never(rid, thr, mask):
    return False


def test_robots_without_lease_are_due_every_tick():
    s = WakeScheduler([0, 1, 2])
    for t in range(5):
        assert s.due(t, NO_RADIO, never) == [0, 1, 2]


def test_sleep_until_tick():
    s = WakeScheduler([0, 1])
    s.due(3, NO_RADIO, never)
    s.set_lease(0, 3, sleep_until=10)
    s.set_lease(1, 3)                        # default: next tick
    assert s.due(4, NO_RADIO, never) == [1]
    for t in range(5, 10):
        assert 0 not in s.due(t, NO_RADIO, never)
    assert s.due(10, NO_RADIO, never) == [0, 1]


def test_lease_is_consumed_when_due():
    s = WakeScheduler([0])
    s.set_lease(0, 0, sleep_until=2)
    assert s.due(1, NO_RADIO, never) == []
    assert s.due(2, NO_RADIO, never) == [0]
    assert s.lease(0) is None
    assert s.due(3, NO_RADIO, never) == [0]   # did not answer with a new lease


def test_wake_on_radio():
    s = WakeScheduler([0, 1])
    s.set_lease(0, 0, sleep_until=100, wake_on_radio=True)
    s.set_lease(1, 0, sleep_until=100, wake_on_radio=False)
    assert s.due(1, NO_RADIO, never) == []
    assert s.due(2, {0: True, 1: True}, never) == [0]
    assert s.due(3, {0: False}, never) == [0]   # consumed at tick 2


def test_wake_on_proximity_passes_threshold_and_skips_disabled():
    calls = []

    def check(rid, thr, mask):
        calls.append((rid, thr, mask))
        return rid == 1

    s = WakeScheduler([0, 1, 2])
    s.set_lease(0, 0, sleep_until=50, wake_on_proximity=0.0)
    s.set_lease(1, 0, sleep_until=50, wake_on_proximity=0.4)
    s.set_lease(2, 0, sleep_until=50, wake_on_proximity=0.7, proximity_mask=0b11000011)
    assert s.due(1, NO_RADIO, check) == [1]
    assert calls == [(1, 0.4, 0), (2, 0.7, 0b11000011)]   # robot 0 never checked; masks passed on


def test_wake_when_clear_wakes_once_the_watched_readings_drop_below_the_threshold():
    blocked = {0: True}

    def check(rid, thr, mask):
        return blocked[rid]

    s = WakeScheduler([0])
    s.set_lease(0, 0, sleep_until=50, wake_on_proximity=0.3, proximity_mask=0b11000011, wake_when_clear=True)
    assert s.due(1, NO_RADIO, check) == []      # still blocked: keeps turning, asleep
    assert s.due(2, NO_RADIO, check) == []
    blocked[0] = False
    assert s.due(3, NO_RADIO, check) == [0]     # clear: step it


def test_a_clear_before_resume_before_tick_resumes_the_robot_instead_of_stepping_it():
    blocked = {0: True, 1: True}

    def check(rid, thr, mask):
        return blocked[rid]

    s = WakeScheduler([0, 1])
    for rid in (0, 1):  # robot 0 resumes before tick 5, robot 1 before tick 3
        s.set_lease(rid, 0, sleep_until=50, wake_on_proximity=0.3, proximity_mask=0b11000011,
                    wake_when_clear=True, resume_before_tick=5 if rid == 0 else 3)
    assert s.due(1, NO_RADIO, check) == [] and s.resumed == []
    blocked[0] = False
    assert s.due(2, NO_RADIO, check) == [] and s.resumed == [0]  # clear at 2 < 5: resumed, asleep
    lease = s.lease(0)
    assert (lease.sleep_until_tick, lease.wake_when_clear, lease.resume_before_tick) == (5, False, 0)
    assert (lease.wake_on_proximity, lease.proximity_mask) == (0.3, 0b11000011)
    assert s.due(2, NO_RADIO, check) == [] and s.resumed == [0]  # the same tick: the same answer
    assert s.due(3, NO_RADIO, check) == [] and s.resumed == []   # clear now: not woken by it any more
    blocked[0] = True
    assert s.due(4, NO_RADIO, check) == [0]                      # an obstacle ahead again: due
    s.set_lease(0, 4, sleep_until=50)
    blocked[1] = False
    assert s.due(5, NO_RADIO, check) == [1] and s.resumed == []  # clear at 5 >= 3: stepped, as before


def test_a_resumed_lease_still_ends_at_its_sleep_until_tick():
    s = WakeScheduler([0])
    s.set_lease(0, 0, sleep_until=4, wake_on_proximity=0.3, wake_when_clear=True, resume_before_tick=10)
    assert s.due(2, NO_RADIO, never) == [] and s.resumed == [0]  # never blocked: clear at once
    assert s.due(3, NO_RADIO, never) == []
    assert s.due(4, NO_RADIO, never) == [0]  # min(sleep_until 4, resume_before 10)


@pytest.mark.parametrize("kw, match", [
    (dict(resume_before_tick=9, wake_on_proximity=0.3), "needs wake_when_clear"),
    (dict(resume_before_tick=2, wake_on_proximity=0.3, wake_when_clear=True), "not after tick 2"),
    (dict(resume_before_tick=-1, wake_on_proximity=0.3, wake_when_clear=True), "int >= 0"),
    (dict(resume_before_tick=9.0, wake_on_proximity=0.3, wake_when_clear=True), "int >= 0"),
])
def test_a_bad_resume_is_refused(kw, match):
    s = WakeScheduler([0])
    with pytest.raises(SchedulerError, match=match):
        s.set_lease(0, 2, sleep_until=50, **kw)
    assert s.lease(0) is None


def test_cheaper_rules_short_circuit_the_proximity_check():
    def boom(rid, thr, mask):
        raise AssertionError("must not be called")

    s = WakeScheduler([0])
    s.set_lease(0, 0, sleep_until=1, wake_on_proximity=0.5)
    assert s.due(1, NO_RADIO, boom) == [0]


def test_same_tick_is_idempotent_and_past_ticks_rejected():
    s = WakeScheduler([0, 1])
    assert s.due(4, NO_RADIO, never) == [0, 1]
    s.set_lease(0, 4, sleep_until=9)
    assert s.due(4, NO_RADIO, never) == [0, 1]
    with pytest.raises(SchedulerError):
        s.due(3, NO_RADIO, never)
    with pytest.raises(SchedulerError):
        s.set_lease(1, 2)


@pytest.mark.parametrize("kw", [{"wake_on_proximity": 1.5}, {"wake_on_proximity": -0.1},
                                {"wake_on_proximity": float("nan")},
                                {"sleep_until": 2.5}, {"sleep_until": True},
                                {"proximity_mask": 256}, {"proximity_mask": -1}, {"proximity_mask": True},
                                {"proximity_mask": 3.0}, {"wake_when_clear": 1},
                                {"wake_when_clear": True}])  # (no threshold to be clear of)
def test_invalid_leases(kw):
    with pytest.raises(SchedulerError):
        WakeScheduler([0]).set_lease(0, 0, **kw)


def test_unknown_robot():
    with pytest.raises(UnknownRobotError):
        WakeScheduler([0]).set_lease(3, 0)


def test_ground_counts_accumulate_and_reset():
    s = WakeScheduler([0, 1])
    for c in (WHITE, BLACK, BLACK, WHITE, BLACK):
        s.record_ground(0, c)
    s.record_grounds(np.array([BLACK, WHITE]))
    assert s.peek_ground_counts(0) == (2, 4)
    assert s.take_ground_counts(0) == (2, 4)
    assert s.take_ground_counts(0) == (0, 0)
    assert s.take_ground_counts(1) == (1, 0)
    with pytest.raises(SchedulerError):
        s.record_ground(0, 2)
    with pytest.raises(SchedulerError):
        s.record_grounds(np.array([0]))

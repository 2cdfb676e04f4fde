"""Phase and random-walk durations: means roughly right for a fixed seed."""
import statistics

import pytest

from epuck_agent.behaviour import Agent
from epuck_agent.config import AgentConfig
from epuck_agent.decision import DISSEMINATION, EXPLORATION
from epuck_agent.observation import Observation
from epuck_agent.rng import make_rng
from epuck_agent.walk import STRAIGHT, TURN_LEFT, TURN_RIGHT, RandomWalk


def phase_log(cfg, n_ticks, ground_at):
    """Step only at the requested ticks; return [(phase, start, end, quality)] per phase."""
    agent = Agent(cfg)
    phases = []
    k, last = 0, -1
    while k < n_ticks:
        white = sum(1 for t in range(last + 1, k + 1) if ground_at(t) == 0)
        cmd = agent.step(Observation(k, cfg.robot_id, ground_at(k), white, (k - last) - white))
        st = agent.state
        if not phases or phases[-1][1] != st.phase_start_tick:
            phases.append((st.phase, st.phase_start_tick, st.phase_end_tick, st.quality))
        last, k = k, cmd.sleep_until_tick
    return phases[:-1]  # last phase may be cut short


def durations(phases, which):
    return [(end - start) / 10.0 for ph, start, end, _q in phases if ph == which]


def test_exploration_mean_10s():
    cfg = AgentConfig(robot_id=1, rule="dc", seed="phases-a", initial_opinion=0)
    d = durations(phase_log(cfg, 700_000, lambda k: 0), EXPLORATION)
    assert len(d) > 2500
    assert statistics.mean(d) == pytest.approx(10.0, rel=0.06)
    assert min(d) >= 0.1  # at least one tick
    # exponential: sd close to the mean
    assert statistics.pstdev(d) == pytest.approx(10.0, rel=0.12)


def test_dc_dissemination_mean_g_regardless_of_quality():
    cfg = AgentConfig(robot_id=2, rule="dc", seed="phases-b", initial_opinion=0)
    phases = phase_log(cfg, 700_000, lambda k: 1)  # never on own colour -> quality 0
    assert all(q == 0.0 for ph, _s, _e, q in phases if ph == DISSEMINATION)
    d = durations(phases, DISSEMINATION)
    assert statistics.mean(d) == pytest.approx(10.0, rel=0.06)


@pytest.mark.parametrize("rule", ["dmmd", "dmvd"])
def test_modulated_dissemination_mean_g_times_quality(rule):
    cfg = AgentConfig(robot_id=3, rule=rule, seed="phases-c", initial_opinion=0)
    full = durations(phase_log(cfg, 600_000, lambda k: 0), DISSEMINATION)  # quality 1
    assert statistics.mean(full) == pytest.approx(10.0, rel=0.06)
    half_phases = phase_log(cfg, 400_000, lambda k: k % 2)  # quality ~0.5
    qs = [q for ph, _s, _e, q in half_phases if ph == DISSEMINATION]
    assert statistics.mean(qs) == pytest.approx(0.5, abs=0.02)
    half = durations(half_phases, DISSEMINATION)
    assert statistics.mean(half) == pytest.approx(5.0, rel=0.08)
    zero = durations(phase_log(cfg, 100_000, lambda k: 1), DISSEMINATION)  # quality 0
    assert set(zero) == {0.1}  # Exp(0): the one-tick minimum


def test_strobel_extra_time_added():
    cfg = AgentConfig(robot_id=3, rule="dmvd", seed="phases-d", initial_opinion=0,
                      dissemination_extra_s=3.0, listen_last_s=3.0)
    d = durations(phase_log(cfg, 400_000, lambda k: 0), DISSEMINATION)
    assert min(d) >= 3.0
    assert statistics.mean(d) == pytest.approx(13.0, rel=0.06)


def test_random_walk_segment_means_and_directions():
    cfg = AgentConfig(robot_id=5, rule="dmmd", seed="walk", initial_opinion=0)
    walk = RandomWalk(cfg, make_rng(cfg.seed, cfg.robot_id, "walk"))
    walk.start(0)
    segments = []
    k = 0
    for _ in range(8000):
        motion, begin = walk.motion, k
        k = walk.segment_end
        segments.append((motion, (k - begin) / 10.0))
        walk.advance(k)
    straight = [d for m, d in segments if m == STRAIGHT]
    turns = [(m, d) for m, d in segments if m != STRAIGHT]
    assert statistics.mean(straight) == pytest.approx(40.0, rel=0.06)
    turn_d = [d for _m, d in turns]
    assert statistics.mean(turn_d) == pytest.approx(2.25, rel=0.06)
    assert max(turn_d) <= 4.5 and min(turn_d) > 0
    left = sum(1 for m, _d in turns if m == TURN_LEFT) / len(turns)
    assert 0.45 < left < 0.55
    assert {m for m, _d in turns} == {TURN_LEFT, TURN_RIGHT}


def test_streams_are_deterministic_and_separate():
    a = make_rng(7, 3, "walk").random()
    assert a == make_rng(7, 3, "walk").random()
    assert a != make_rng(7, 3, "phases").random()
    assert a != make_rng(7, 4, "walk").random()
    assert a != make_rng(8, 3, "walk").random()


def test_dc_dissemination_weighted_by_the_majority_share_as_the_thesis_code():
    cfg = AgentConfig(robot_id=2, rule="dc", seed="phases-e", initial_opinion=0,
                      dc_duration="g_majority", majority_share=0.66)
    d = durations(phase_log(cfg, 500_000, lambda k: 1), DISSEMINATION)
    assert statistics.mean(d) == pytest.approx(6.6, rel=0.06)  # Exp(g * p) with g = 10 s, p = 0.66


def test_dc_duration_and_majority_share_are_validated():
    from epuck_agent.config import AgentConfigError

    with pytest.raises(AgentConfigError, match="dc_duration"):
        AgentConfig(robot_id=0, rule="dc", seed=1, initial_opinion=0, dc_duration="gq")
    with pytest.raises(AgentConfigError, match="majority_share"):
        AgentConfig(robot_id=0, rule="dc", seed=1, initial_opinion=0, majority_share=0.3)

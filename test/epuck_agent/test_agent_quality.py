"""Exploration quality estimator (thesis eq. 2.1) and its use by the agent."""
import pytest

from epuck_agent.behaviour import Agent
from epuck_agent.config import AgentConfig
from epuck_agent.decision import DISSEMINATION, EXPLORATION
from epuck_agent.observation import Observation
from epuck_agent.quality import QualityEstimator, estimate_quality


def test_thesis_example():
    # opinion black, 20 s exploring, 10 s on black -> 0.5 (thesis eq. 2.2)
    assert estimate_quality(1, white_ticks=100, black_ticks=100) == 0.5


def test_share_of_own_colour():
    assert estimate_quality(0, 30, 10) == 0.75
    assert estimate_quality(1, 30, 10) == 0.25
    assert estimate_quality(1, 0, 7) == 1.0
    assert estimate_quality(0, 0, 0) == 0.0


def test_rejects_bad_input():
    with pytest.raises(ValueError):
        estimate_quality(2, 1, 1)
    with pytest.raises(ValueError):
        estimate_quality(0, -1, 1)


def test_accumulates_and_resets():
    e = QualityEstimator()
    e.add(3, 1)
    e.add(0, 4)
    assert e.total_ticks == 8
    assert e.quality(1) == 5 / 8
    e.reset()
    assert e.total_ticks == 0 and e.quality(0) == 0.0


def test_agent_quality_is_exact_from_batched_counts():
    """The agent's quality is ticks-on-own-colour / exploration ticks, counting ticks
    s+1..e of an exploration from step s to step e, whatever the stepping."""
    cfg = AgentConfig(robot_id=4, rule="dmmd", seed=11, initial_opinion=1)
    agent = Agent(cfg)
    def ground(k):
        return 1 if k % 4 == 0 else 0  # black on one tick in four

    cmd = agent.step(Observation(0, 4, ground(0), 0, 1))
    start, end = agent.state.phase_start_tick, agent.state.phase_end_tick
    last = 0
    k = cmd.sleep_until_tick
    while agent.phase == EXPLORATION:
        white = sum(1 for t in range(last + 1, k + 1) if ground(t) == 0)
        cmd = agent.step(Observation(k, 4, ground(k), white, (k - last) - white))
        last, k = k, cmd.sleep_until_tick
    assert agent.phase == DISSEMINATION and agent.state.phase_start_tick == end
    expected = sum(1 for t in range(start + 1, end + 1) if ground(t) == 1) / (end - start)
    assert agent.quality == pytest.approx(expected, abs=0, rel=1e-12)
    assert 0.15 < agent.quality < 0.35

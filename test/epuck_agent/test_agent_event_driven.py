"""KEY PROPERTY: stepping the agent only when it asks gives the same commands, broadcasts,
opinions and decisions as stepping it every tick, for the same observation stream."""
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from epuck_agent.behaviour import Agent
from epuck_agent.config import AgentConfig
from epuck_agent.decision import ClassicalBackend
from epuck_agent.observation import Observation
from epuck_agent.scripted_world import ScriptedWorld, run_event_driven, run_every_tick

N = 6000


def both(cfg, world_seed, backend_factory=None, **world_kw):
    world = ScriptedWorld(cfg.robot_id, world_seed, N, **world_kw)
    mk = (lambda: Agent(cfg)) if backend_factory is None else (lambda: Agent(cfg, backend_factory()))
    return run_every_tick(mk(), world), run_event_driven(mk(), world)


def assert_same(a, b):
    assert len(a.rows) == len(b.rows) == N
    for ra, rb in zip(a.rows, b.rows):
        assert ra == rb, f"first difference at tick {ra[0]}: every-tick {ra} vs event-driven {rb}"
    assert a.decisions == b.decisions


@pytest.mark.parametrize("rule", ["dmmd", "dmvd", "dc"])
@pytest.mark.parametrize("heard_window", [0, 2])
@pytest.mark.parametrize("world_seed", ["w1", "w2"])
def test_equivalent(rule, heard_window, world_seed):
    cfg = AgentConfig(robot_id=3, rule=rule, seed=f"run-{world_seed}", initial_opinion=1,
                      heard_window=heard_window)
    every, event = both(cfg, world_seed)
    assert_same(every, event)
    assert len(every.decisions) >= 25
    assert event.steps < 0.25 * every.steps  # and it is much cheaper
    assert event.resumes >= 10  # turns ended at a clear without a step, as the arena does


def test_decisions_are_not_trivial():
    """Across rules the scripted radio really moves opinions, so equality above means something."""
    changed = 0
    for rule in ("dmmd", "dmvd", "dc"):
        cfg = AgentConfig(robot_id=3, rule=rule, seed="nontrivial", initial_opinion=0, heard_window=0)
        every, event = both(cfg, "w1")
        assert_same(every, event)
        changed += sum(1 for d in every.decisions if d[1] != d[3])
    assert changed >= 10


@pytest.mark.parametrize("kw", [
    dict(dissemination_extra_s=3.0, listen_last_s=3.0, heard_window=2),  # Strobel
    dict(broadcast_period_ticks=1),  # range-and-bearing every tick
    dict(broadcast_period_ticks=7, avoid_threshold=0.5),
    dict(byzantine=True, byzantine_style=5, initial_opinion=1),
    dict(byzantine=True, byzantine_style=3, initial_opinion=1),
])
def test_equivalent_other_settings(kw):
    base = dict(robot_id=2, rule="dc", seed="other", initial_opinion=0)
    base.update(kw)
    every, event = both(AgentConfig(**base), "w3")
    assert_same(every, event)


def test_a_beacon_every_tick_costs_no_step_per_tick():
    # Strobel's range-and-bearing repeats the opinion every tick: the arena repeats it for the
    # sleeping robot, so disseminating costs about as few steps as exploring
    cfg = AgentConfig(robot_id=2, rule="dmvd", seed="beacon", initial_opinion=0, broadcast_period_ticks=1)
    every, event = both(cfg, "w4", obstacles=False)
    assert_same(every, event)
    sent = sum(1 for row in every.rows if row[3])
    assert sent > 0.2 * N  # it is disseminating (and so beaconing) a good part of the time
    assert event.steps < 0.05 * every.steps


class RadioWakingBackend(ClassicalBackend):
    def wake_on_radio(self, agent_state):
        return agent_state.phase == 1


def test_equivalent_with_radio_wake():
    cfg = AgentConfig(robot_id=1, rule="dmvd", seed="rw", initial_opinion=0)
    every, event = both(cfg, "w4", backend_factory=lambda: RadioWakingBackend("dmvd", 2))
    assert_same(every, event)
    _every, plain = both(cfg, "w4")
    assert event.steps > plain.steps  # radio wakes really happened


class SamplesOnlyCurrentGround(Agent):
    """A broken agent that ignores the batched ground counts (would be wrong when sleeping)."""

    def step(self, obs):
        g = obs.ground
        return super().step(Observation(obs.tick, obs.robot_id, g, int(g == 0), int(g == 1),
                                        obs.proximity, obs.radio))


def test_harness_catches_an_agent_that_is_not_sleep_safe():
    cfg = AgentConfig(robot_id=3, rule="dmmd", seed="broken", initial_opinion=1)
    world = ScriptedWorld(3, "w1", N)
    every = run_every_tick(SamplesOnlyCurrentGround(cfg), world)
    event = run_event_driven(SamplesOnlyCurrentGround(cfg), world)
    assert every.rows != event.rows


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10**6), rule=st.sampled_from(["dmmd", "dmvd", "dc"]),
       hw=st.integers(0, 3), period=st.integers(1, 12), delay=st.integers(0, 15),
       listen=st.sampled_from([0.0, 1.5, 3.0]))
def test_equivalent_property(seed, rule, hw, period, delay, listen):
    cfg = AgentConfig(robot_id=0, rule=rule, seed=seed, initial_opinion=seed % 2, heard_window=hw,
                      broadcast_period_ticks=period, listen_last_s=listen)
    world = ScriptedWorld(0, seed, 2500, max_delay=delay)
    a = run_every_tick(Agent(cfg), world)
    b = run_event_driven(Agent(cfg), world)
    assert a.rows == b.rows and a.decisions == b.decisions

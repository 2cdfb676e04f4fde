"""``avoidance: vector``, the thesis's published controller's obstacle avoidance
(EPuck_Environment_Classification::ControlStep): mean reading vector over the 8 sensors; go on
unless it points more than 10 deg off ahead or is >= 0.5 long; then pivot on one wheel away."""
import pytest

from epuck_agent.behaviour import ANY_READING, Agent
from epuck_agent.config import AgentConfig, AgentConfigError
from epuck_agent.observation import Observation
from epuck_agent.scripted_world import ScriptedWorld, run_event_driven, run_every_tick
from epuck_agent.walk import vector_avoidance

V = 0.1
PS0, PS1, PS2, PS3, PS4, PS5, PS6, PS7 = range(8)  # -17, -49, -90, -150, 150, 90, 49, 17 deg


def readings(**by_index):
    r = [0.0] * 8
    for k, v in by_index.items():
        r[int(k[2:])] = v
    return tuple(r)


def test_nothing_sensed_goes_on():
    assert vector_avoidance((0.0,) * 8, V, 10.0, 0.5) is None


def test_symmetric_front_reading_drives_on_into_it():
    # the published rule's blind spot: a wall dead ahead gives a mean vector at 0 deg
    assert vector_avoidance(readings(ps0=0.9, ps7=0.9), V, 10.0, 0.5) is None


def test_obstacle_on_the_left_pivots_right_and_vice_versa():
    assert vector_avoidance(readings(ps7=0.3), V, 10.0, 0.5) == (V, 0.0)   # left wheel on
    assert vector_avoidance(readings(ps0=0.3), V, 10.0, 0.5) == (0.0, V)
    assert vector_avoidance(readings(ps5=0.01), V, 10.0, 0.5) == (V, 0.0)  # anything off-axis turns it


def test_a_long_mean_vector_turns_even_straight_ahead():
    # length < delta is needed to go on: 8 sensors at 1.0 ahead-ish would exceed 0.5 only with
    # a delta this small
    assert vector_avoidance(readings(ps0=1.0, ps7=1.0), V, 10.0, 0.2) == (0.0, V)


def _obs(tick, prox):
    return Observation(tick, 0, 0, 1, 0, prox, [])


def test_agent_pivots_for_one_tick_and_wakes_on_any_reading():
    cfg = AgentConfig(robot_id=0, rule="dc", seed="v", initial_opinion=0, avoidance="vector", max_speed_m_s=V)
    a = Agent(cfg)
    c = a.step(_obs(0, (0.0,) * 8))
    assert c.wake_on_proximity == ANY_READING and c.wake_proximity_sensors == tuple(range(8))
    assert not c.wake_when_clear
    c = a.step(_obs(1, readings(ps6=0.2)))
    assert (c.left, c.right) == (V, 0.0) and c.sleep_until_tick == 2
    c = a.step(_obs(2, (0.0,) * 8))
    assert (c.left, c.right) in ((V, V), (-V, V), (V, -V)) and c.sleep_until_tick > 2


def test_bad_settings_are_named():
    for kw, name in ((dict(avoidance="pivot"), "avoidance"), (dict(avoid_alpha_deg=-1.0), "avoid_alpha_deg"),
                     (dict(avoid_delta=float("nan")), "avoid_delta")):
        with pytest.raises(AgentConfigError, match=name):
            AgentConfig(robot_id=0, rule="dc", seed="v", initial_opinion=0, **kw)


@pytest.mark.parametrize("rule", ["dmvd", "dc"])
@pytest.mark.parametrize("noise", [True, False])
def test_event_driven_equals_every_tick(rule, noise):
    """Stepping only when asked gives the commands of stepping every tick, with the rule."""
    cfg = AgentConfig(robot_id=3, rule=rule, seed=f"vec-{rule}", initial_opinion=1, avoidance="vector",
                      dissemination_extra_s=3.0, listen_last_s=3.0, broadcast_period_ticks=1)
    n = 4000
    world = ScriptedWorld(cfg.robot_id, f"vw-{rule}", n)
    if not noise:  # readings of 0 between obstacles, so the robot really sleeps
        world._prox = [p if max(p) > 0.1 else (0.0,) * 8 for p in world._prox]
    every = run_every_tick(Agent(cfg), world)
    event = run_event_driven(Agent(cfg), world)
    assert len(every.rows) == len(event.rows) == n
    for ra, rb in zip(every.rows, event.rows):
        assert ra == rb, f"first difference at tick {ra[0]}"
    assert every.decisions == event.decisions and len(every.decisions) >= 10
    pivots = sum(1 for row in every.rows if (row[1], row[2]) in ((cfg.max_speed_m_s, 0.0), (0.0, cfg.max_speed_m_s)))
    assert pivots > 20
    if not noise:
        assert event.steps < 0.5 * every.steps

"""Byzantine assignment (Strobel's rule) and Byzantine agents never changing opinion."""
import pytest

from epuck_agent.behaviour import Agent
from epuck_agent.byzantine import ByzantineAssignmentError, assign_byzantine
from epuck_agent.config import AgentConfig
from epuck_agent.messages import KIND_OPINION, decode_opinion
from epuck_agent.scripted_world import ScriptedWorld, run_event_driven

# 20 robots, half white (even ids) half black (odd ids)
SWARM = {i: i % 2 for i in range(20)}


@pytest.mark.parametrize("style,colour", [(1, 0), (2, 1), (5, 1)])
def test_single_colour_styles_pick_only_that_colour(style, colour):
    for count in range(0, 11):
        chosen = assign_byzantine(SWARM, count, style, seed=42)
        assert len(chosen) == count
        assert all(SWARM[i] == colour for i in chosen)


def test_style3_half_from_each_colour_extra_to_black():
    for count in range(0, 21):
        chosen = assign_byzantine(SWARM, count, 3, seed="s")
        white = [i for i in chosen if SWARM[i] == 0]
        black = [i for i in chosen if SWARM[i] == 1]
        assert len(white) == count // 2 and len(black) == count - count // 2


def test_deterministic_from_seed_and_seed_matters():
    a = assign_byzantine(SWARM, 5, 2, seed=7)
    assert a == assign_byzantine(dict(reversed(list(SWARM.items()))), 5, 2, seed=7)  # order-free
    draws = {frozenset(assign_byzantine(SWARM, 5, 2, seed=s)) for s in range(10)}
    assert len(draws) > 1


def test_not_enough_qualifying_robots():
    with pytest.raises(ByzantineAssignmentError) as exc:
        assign_byzantine(SWARM, 11, 2, seed=0)
    e = exc.value
    assert e.problem == "not_enough" and e.details["needed"] == 11 and e.details["available"] == 10
    assert "black" in str(e) and "11" in str(e) and "10" in str(e)
    with pytest.raises(ByzantineAssignmentError) as exc:
        assign_byzantine({0: 0, 1: 0, 2: 1}, 3, 3, seed=0)  # needs 2 black, only 1
    assert exc.value.problem == "not_enough" and exc.value.details["colour"] == 1
    with pytest.raises(ByzantineAssignmentError):
        assign_byzantine({0: 1, 1: 1}, 1, 1, seed=0)  # nobody white


@pytest.mark.parametrize("count,style,problem", [(-1, 2, "count"), (2, 4, "style"), (2, 0, "style"),
                                                 (1.5, 2, "count")])
def test_bad_arguments(count, style, problem):
    with pytest.raises(ByzantineAssignmentError) as exc:
        assign_byzantine(SWARM, count, style, seed=0)
    assert exc.value.problem == problem


def test_bad_initial_opinion():
    with pytest.raises(ByzantineAssignmentError) as exc:
        assign_byzantine({0: 0, 1: 2}, 1, 1, seed=0)
    assert exc.value.problem == "opinion"


def _opinion_packets(trace):
    out = []
    for row in trace.rows:
        for p in row[3]:
            if p.kind == KIND_OPINION:
                out.append(decode_opinion(p.payload))
    return out


@pytest.mark.parametrize("rule", ["dmmd", "dmvd", "dc"])
def test_honest_robot_is_converted_by_unanimous_better_neighbours(rule):
    # every neighbour says white with quality 1.0; an honest black robot must flip
    world = ScriptedWorld(0, "conv", 8000, neighbour_opinion=0, neighbour_quality=1.0, black_share=0.5)
    agent = Agent(AgentConfig(robot_id=0, rule=rule, seed=3, initial_opinion=1))
    trace = run_event_driven(agent, world)
    assert any(d[1] == 1 and d[3] == 0 for d in trace.decisions)


@pytest.mark.parametrize("rule", ["dmmd", "dmvd", "dc"])
@pytest.mark.parametrize("style,initial", [(1, 0), (2, 1), (3, 0), (3, 1), (5, 1)])
def test_byzantine_never_changes_and_broadcasts_fixed_colour(rule, style, initial):
    other = 1 - initial
    world = ScriptedWorld(0, f"byz{style}", 8000, neighbour_opinion=other, neighbour_quality=1.0)
    cfg = AgentConfig(robot_id=0, rule=rule, seed=5, initial_opinion=initial, byzantine=True,
                      byzantine_style=style)
    agent = Agent(cfg)
    trace = run_event_driven(agent, world)
    assert len(trace.decisions) > 5
    if not (style == 5 and rule == "dc"):  # (quality 1.0 can never be beaten under DC)
        assert any(d[2] == other for d in trace.decisions)  # the rule did propose switching...
    assert all(row[4][0] == initial for row in trace.rows)  # ...but the opinion never moved
    assert all(row[4][3] is True for row in trace.rows)
    pkts = _opinion_packets(trace)
    assert pkts and all(p.opinion == initial for p in pkts)
    if style == 5:
        assert all(p.quality == 1.0 for p in pkts)
    else:  # measured quality is reported
        assert any(p.quality != 1.0 for p in pkts)

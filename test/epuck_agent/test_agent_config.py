"""AgentConfig validation names the offending key."""
import dataclasses

import pytest

from epuck_agent.config import AgentConfig, AgentConfigError

BASE = dict(robot_id=0, rule="dmmd", seed=1, initial_opinion=0)


def test_defaults_are_the_benchmark_values():
    c = AgentConfig(**BASE)
    assert (c.exploration_mean_s, c.dissemination_g_s, c.straight_mean_s, c.turn_max_s) == (10.0, 10.0, 40.0, 4.5)
    assert (c.max_speed_m_s, c.ticks_per_second) == (0.16, 10)
    assert c.byzantine is False and c.fixed_opinion is None
    assert c.heard_window == 2 and c.broadcast_period_ticks == 10


def test_frozen():
    c = AgentConfig(**BASE)
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.rule = "dc"


@pytest.mark.parametrize("key,value", [
    ("rule", "majority"), ("rule", "DMMD"), ("robot_id", -1), ("robot_id", "3"), ("seed", 1.5),
    ("initial_opinion", 2), ("initial_opinion", True), ("byzantine", 1), ("byzantine_style", 4),
    ("byzantine_style", 10), ("exploration_mean_s", -1.0), ("exploration_mean_s", 0.0),
    ("dissemination_g_s", -10.0), ("straight_mean_s", -40.0), ("turn_max_s", -4.5),
    ("dissemination_extra_s", -3.0), ("listen_last_s", -1.0), ("max_speed_m_s", 0.0),
    ("avoid_threshold", 0.0), ("avoid_threshold", 1.5), ("ticks_per_second", 0),
    ("heard_window", -1), ("broadcast_period_ticks", 0), ("front_sensors", (0, 9)),
    ("exploration_mean_s", float("nan")),
])
def test_bad_value_names_key(key, value):
    with pytest.raises(AgentConfigError) as exc:
        AgentConfig(**{**BASE, key: value})
    assert exc.value.key == key
    assert exc.value.value is value or exc.value.value == value
    assert key in str(exc.value) and repr(value) in str(exc.value)


def test_byzantine_needs_a_style():
    with pytest.raises(AgentConfigError) as exc:
        AgentConfig(**{**BASE, "byzantine": True, "byzantine_style": 0})
    assert exc.value.key == "byzantine_style"


@pytest.mark.parametrize("style,initial", [(1, 1), (2, 0), (5, 0)])
def test_byzantine_colour_must_match_initial_opinion(style, initial):
    with pytest.raises(AgentConfigError) as exc:
        AgentConfig(**{**BASE, "initial_opinion": initial, "byzantine": True, "byzantine_style": style})
    assert exc.value.key == "initial_opinion"


@pytest.mark.parametrize("style,initial,colour", [(1, 0, 0), (2, 1, 1), (5, 1, 1), (3, 0, 0), (3, 1, 1)])
def test_fixed_opinion(style, initial, colour):
    c = AgentConfig(**{**BASE, "initial_opinion": initial, "byzantine": True, "byzantine_style": style})
    assert c.fixed_opinion == colour


def test_style_ignored_for_honest_robot():
    assert AgentConfig(**{**BASE, "byzantine_style": 2}).fixed_opinion is None


def test_from_mapping():
    c = AgentConfig.from_mapping({**BASE, "rule": "dc", "front_sensors": [0, 7]})
    assert c.rule == "dc" and c.front_sensors == (0, 7)
    with pytest.raises(AgentConfigError) as exc:
        AgentConfig.from_mapping({**BASE, "heard_windw": 2})
    assert exc.value.key == "heard_windw"
    with pytest.raises(AgentConfigError) as exc:
        AgentConfig.from_mapping({"robot_id": 1, "seed": 0, "initial_opinion": 0})
    assert exc.value.key == "rule"
    assert AgentConfig.from_mapping(AgentConfig(**BASE).to_dict()) == AgentConfig(**BASE)

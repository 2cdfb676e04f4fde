"""One sensor convention for arena and agent: the real arena's readings steer the real agent.

ps0 is the e-puck's front-right sensor (-17 deg), ps7 its front-left one (+17 deg). A robot
driving at a wall on its left must read it on ps6/ps7 in the arena and turn right (clockwise)
in the agent -- before the fix the arena put ps0 at -17 deg and the agent read it as +17 deg,
so robots turned towards walls.
"""
import math

import pytest

from arena_sim.config import ArenaConfig
from arena_sim.physics import Arena
from arena_sim.sensors import SENSOR_ANGLES_DEG
from arena_sim.tiles import TileMap
from epuck_agent.behaviour import Agent
from epuck_agent.config import PROXIMITY_ANGLES_DEG, AgentConfig
from epuck_agent.observation import Observation

V = 0.16


def test_arena_and_agent_share_the_e_puck_bearings():
    assert SENSOR_ANGLES_DEG == PROXIMITY_ANGLES_DEG
    assert PROXIMITY_ANGLES_DEG[0] == -17.0 and PROXIMITY_ANGLES_DEG[7] == 17.0  # ps0 right, ps7 left


def _arena(x, y, heading_deg):
    cfg = ArenaConfig(robot_count=1, black_share=0.34, seed=1)
    tiles = TileMap.from_config(cfg)
    return Arena(cfg, tiles, initial_poses={0: (x, y, math.radians(heading_deg))})


@pytest.mark.parametrize("heading_deg, wall_side", [(60.0, "left"), (120.0, "right")])
def test_wall_read_by_the_arena_turns_the_agent_away(heading_deg, wall_side):
    # Heading north-east (60 deg) towards the top wall at y = 2 m: the wall is ahead-left.
    # Heading north-west (120 deg): ahead-right.
    arena = _arena(1.0, 2.0 - 0.06, heading_deg)
    p = arena.proximity(0)
    left, right = max(p[6], p[7]), max(p[0], p[1])
    assert (left > right) == (wall_side == "left")
    agent = Agent(AgentConfig(robot_id=0, rule="dmvd", seed=5, initial_opinion=0))
    agent.step(Observation(0, 0, 0, 1, 0, (0.0,) * 8))
    cmd = agent.step(Observation(1, 0, 0, 1, 0, p))
    clockwise = (V, -V)
    assert ((cmd.left, cmd.right) == clockwise) == (wall_side == "left")


def test_closed_loop_in_the_arena_keeps_off_the_wall():
    """The agent drives the real physics towards a wall on its left; it never touches it."""
    arena = _arena(1.0, 1.80, 70.0)
    agent = Agent(AgentConfig(robot_id=0, rule="dmvd", seed=5, initial_opinion=0))
    radius = arena.config.robot_radius_m
    closest = math.inf
    for k in range(300):
        cmd = agent.step(Observation(k, 0, 0, 1, 0, arena.proximity(0)))
        arena.set_wheels(0, cmd.left, cmd.right)
        arena.step()
        x, y, _h = arena.pose(0)
        closest = min(closest, 2.0 - y - radius)
    assert closest > 0.005  # turned away before touching the top wall

"""Obstacle avoidance: turn in place away from the obstacle side until the front is clear."""
import math

import pytest

from epuck_agent.behaviour import Agent
from epuck_agent.config import PROXIMITY_ANGLES_DEG, AgentConfig
from epuck_agent.observation import Observation
from epuck_agent.walk import obstacle_side

V = 0.16


def make_agent(**kw):
    return Agent(AgentConfig(robot_id=0, rule="dmmd", seed="avoid", initial_opinion=0, **kw))


def prox(**readings):
    r = [0.0] * 8
    for k, v in readings.items():
        r[int(k[1:])] = v
    return tuple(r)


def step(agent, k, p):
    return agent.step(Observation(k, 0, 0, 1, 0, p))


def test_side_sign():
    assert obstacle_side(prox(s7=0.5, s6=0.5)) > 0  # ps7, ps6: front-left
    assert obstacle_side(prox(s0=0.5, s1=0.5)) < 0  # ps0, ps1: front-right (e-puck)


def test_wall_on_left_turns_right_until_clear():
    a = make_agent()
    c = step(a, 0, prox())
    assert (c.left, c.right) == (V, V)  # first segment is straight
    assert c.wake_on_proximity == a.config.avoid_threshold
    c = step(a, 1, prox(s7=0.6, s6=0.3))
    assert (c.left, c.right) == (V, -V)  # clockwise: away from the left
    # no need to look every tick while turning: wake me once the front is clear
    assert c.wake_when_clear and c.sleep_until_tick > 2
    assert c.sleep_until_tick <= a.state.phase_end_tick
    # obstacle drifts to the right of the front while turning: keep the direction
    c = step(a, 2, prox(s0=0.5))
    assert (c.left, c.right) == (V, -V)
    c = step(a, 3, prox(s5=0.9))  # only the side sensor now: front clear
    assert (c.left, c.right) == (V, V)
    assert c.sleep_until_tick > 4


def test_a_classical_robot_asks_to_be_woken_by_its_front_sensors_only():
    a = make_agent(front_sensors=(0, 7))
    c = step(a, 0, prox())
    assert c.wake_proximity_sensors == (0, 7)  # what avoidance reads: a reading behind changes nothing


def test_a_backend_whose_steps_do_something_keeps_all_eight_sensors():
    from epuck_agent.decision import ClassicalBackend

    class Busy(ClassicalBackend):
        idle_steps_are_no_ops = False

    cfg = AgentConfig(robot_id=0, rule="dmmd", seed="avoid", initial_opinion=0)
    a = Agent(cfg, Busy.from_config(cfg))
    assert step(a, 0, prox()).wake_proximity_sensors == ()  # () = all eight
    c = step(a, 1, prox(s7=0.6, s6=0.3))
    assert (c.left, c.right) == (V, -V)
    assert not c.wake_when_clear and c.sleep_until_tick == 2  # every tick while turning


def test_wall_on_right_turns_left():
    a = make_agent()
    step(a, 0, prox())
    c = step(a, 1, prox(s0=0.4, s1=0.2))
    assert (c.left, c.right) == (-V, V)


def test_below_threshold_or_behind_is_ignored():
    a = make_agent(avoid_threshold=0.3)
    step(a, 0, prox())
    c = step(a, 1, prox(s0=0.29, s7=0.29))
    assert (c.left, c.right) == (V, V)
    c = step(a, 2, prox(s3=1.0, s4=1.0))  # touching from behind: not in front
    assert (c.left, c.right) == (V, V)
    c = step(a, 3, prox(s7=0.3))
    assert (c.left, c.right) == (V, -V)


def _simulate_wall(wall_on_left: bool, ticks=400):
    """Closed loop: a straight wall, e-puck kinematics, proximity = 1 - distance/10 cm."""
    a = make_agent()
    radius, axle, rng_max, dt = 0.035, 0.053, 0.10, 0.1
    x, y, h = 0.0, 0.0, math.radians(45.0 if wall_on_left else -45.0)
    wall = 0.30 if wall_on_left else -0.30

    def readings():
        out = []
        for ang in PROXIMITY_ANGLES_DEG:
            t = h + math.radians(ang)
            sy = y + radius * math.sin(t)
            s = math.sin(t)
            d = (wall - sy) / s if s * (wall - sy) > 0 else math.inf
            out.append(max(0.0, 1.0 - d / rng_max))
        return tuple(out)

    cmd = None
    clearance = []
    first_avoid = None
    for k in range(ticks):
        p = readings()
        if cmd is None or k >= cmd.sleep_until_tick or max(p) >= cmd.wake_on_proximity:
            cmd = a.step(Observation(k, 0, 0, 1, 0, p))
            if first_avoid is None and cmd.left == -cmd.right:
                first_avoid = (cmd.left, cmd.right)
        v = (cmd.left + cmd.right) / 2
        w = (cmd.right - cmd.left) / axle
        x += v * math.cos(h) * dt
        y += v * math.sin(h) * dt
        h += w * dt
        clearance.append(abs(wall - y) - radius)
    return first_avoid, min(clearance), clearance[-1]


@pytest.mark.parametrize("left", [True, False])
def test_closed_loop_wall_is_avoided(left):
    first_avoid, min_clear, end_clear = _simulate_wall(left)
    assert first_avoid == ((V, -V) if left else (-V, V))  # turned away from the wall
    assert min_clear > 0.0  # never touched it
    assert end_clear > 0.10  # and walked away from it

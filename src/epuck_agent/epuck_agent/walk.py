"""Random walk and obstacle avoidance (thesis 2.3.5; Strobel's controller).

Random walk: go straight for Exp(mean ``straight_mean_s``), then turn in place for
U(0, ``turn_max_s``) in a direction drawn 50/50, repeat.  The schedule is a pure function
of time and of the ``walk`` random stream: it keeps running while the robot avoids an
obstacle (as in Strobel's controller, where ``RandomWalk()`` counts down every tick and
obstacle avoidance only overrides the wheel speeds), so the agent always knows the tick
of the next segment change and can sleep until then.  Straight segments last at least
one tick; a turn rounded to 0 ticks is skipped.

Obstacle avoidance: when ``max(proximity[i] for i in front_sensors) >= avoid_threshold``
the robot stops going forward and turns in place away from the obstacle side -- the side
of ``sum(p_i * sin(angle_i))`` over all 8 sensors (positive = obstacle on the left ->
turn clockwise/right; a perfectly symmetric reading turns right).  The direction is
chosen when avoidance starts and kept until the front sensors are all below the
threshold ("until clear"); then the random walk command resumes.

``avoidance = "vector"`` is the thesis's published controller instead
(:func:`vector_avoidance`): the 8 readings, as vectors at their sensors' angles, are averaged;
unless that mean points within ``avoid_alpha_deg`` (10 deg) of ahead *and* is shorter than
``avoid_delta`` (0.5), the robot pivots on one wheel away from it -- (v, 0) when the mean
points left, (0, v) otherwise -- for that tick only, the walk's command underneath. An
obstacle dead ahead (symmetric front readings) therefore does not turn the robot: it drives
on into it until the walk turns, as the published code's e-pucks do against walls.
"""
from __future__ import annotations

import math
import random
from typing import Optional, Sequence, Tuple

from .config import PROXIMITY_ANGLES_DEG, AgentConfig

STRAIGHT = 0
TURN_LEFT = 1  # counter-clockwise
TURN_RIGHT = 2  # clockwise

_SINES = tuple(math.sin(math.radians(a)) for a in PROXIMITY_ANGLES_DEG)


def wheels_for(motion: int, speed: float) -> Tuple[float, float]:
    """(left, right) wheel speeds in m/s of a motion primitive."""
    if motion == STRAIGHT:
        return (speed, speed)
    if motion == TURN_LEFT:
        return (-speed, speed)
    if motion == TURN_RIGHT:
        return (speed, -speed)
    raise ValueError(f"unknown motion {motion!r}")


_COSINES = tuple(math.cos(math.radians(a)) for a in PROXIMITY_ANGLES_DEG)


def vector_avoidance(proximity: Sequence[float], speed: float, alpha_deg: float,
                     delta: float) -> Optional[Tuple[float, float]]:
    """The published controller's avoidance: the (left, right) wheels of a pivot away from the
    mean reading vector, or None to go on with the walk."""
    n = len(proximity)
    x = sum(p * c for p, c in zip(proximity, _COSINES)) / n
    y = sum(p * s for p, s in zip(proximity, _SINES)) / n
    angle = math.atan2(y, x)  # atan2(0, 0) == 0: nothing sensed is "ahead and short"
    if abs(angle) <= math.radians(alpha_deg) and math.hypot(x, y) < delta:
        return None
    return (speed, 0.0) if angle > 0.0 else (0.0, speed)


class RandomWalk:
    """Straight/turn segment schedule driven by the ``walk`` random stream."""

    __slots__ = ("_cfg", "_rng", "motion", "segment_end")

    def __init__(self, config: AgentConfig, rng: random.Random):
        self._cfg = config
        self._rng = rng
        self.motion: Optional[int] = None
        self.segment_end: Optional[int] = None

    def straight_ticks(self) -> int:
        return self._cfg.seconds_to_ticks(self._rng.expovariate(1.0) * self._cfg.straight_mean_s)

    def turn(self) -> Tuple[int, int]:
        """(ticks, direction) of a turn; ticks may be 0 (turn skipped)."""
        ticks = int(round(self._rng.uniform(0.0, self._cfg.turn_max_s) * self._cfg.ticks_per_second))
        direction = TURN_LEFT if self._rng.random() < 0.5 else TURN_RIGHT
        return ticks, direction

    def start(self, tick: int) -> None:
        self.motion = STRAIGHT
        self.segment_end = tick + self.straight_ticks()

    def advance(self, tick: int) -> None:
        """Move the schedule forward so that ``tick`` falls inside the current segment."""
        while tick >= self.segment_end:
            begin = self.segment_end
            if self.motion == STRAIGHT:
                ticks, direction = self.turn()
                if ticks > 0:
                    self.motion = direction
                    self.segment_end = begin + ticks
                    continue
            self.motion = STRAIGHT
            self.segment_end = begin + self.straight_ticks()


def front_level(proximity: Sequence[float], front_sensors: Sequence[int]) -> float:
    return max(proximity[i] for i in front_sensors)


def obstacle_side(proximity: Sequence[float]) -> float:
    """Lateral component of the obstacle vector: > 0 obstacle on the left, < 0 on the right."""
    return sum(p * s for p, s in zip(proximity, _SINES))


class ObstacleAvoidance:
    """Turn-away-until-clear state machine."""

    __slots__ = ("_front", "_threshold", "direction")

    def __init__(self, config: AgentConfig):
        self._front = config.front_sensors
        self._threshold = config.avoid_threshold
        self.direction: Optional[int] = None  # TURN_LEFT / TURN_RIGHT while avoiding

    @property
    def active(self) -> bool:
        return self.direction is not None

    def reset(self) -> None:
        """The turn ended at a clear this object did not see (the arena resumed the walk)."""
        self.direction = None

    def update(self, proximity: Sequence[float]) -> Optional[int]:
        if front_level(proximity, self._front) >= self._threshold:
            if self.direction is None:
                self.direction = TURN_LEFT if obstacle_side(proximity) < 0 else TURN_RIGHT
        else:
            self.direction = None
        return self.direction


__all__ = [
    "STRAIGHT", "TURN_LEFT", "TURN_RIGHT", "wheels_for", "RandomWalk",
    "front_level", "obstacle_side", "ObstacleAvoidance", "vector_avoidance",
]

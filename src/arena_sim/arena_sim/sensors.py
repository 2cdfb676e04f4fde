"""Pure geometry of the 8 e-puck IR proximity sensors.

Each sensor is a ray that starts on the body edge at a fixed angle from the heading and
sees up to ``sensor_range`` metres. The reading is linear in the free distance:
1 when the obstacle touches the body (or overlaps it), 0 when nothing is within range.
Real IR response is non-linear, but the avoidance routine only needs "near" vs "far" and a
bearing, and a linear model keeps the threshold of a proximity wake easy to reason about.

One ray per sensor, as in ARGoS's e-puck model: an obstacle between two rays (e.g. a robot
dead astern, between ps3 and ps4 at +-150 deg) is not seen until it moves onto a ray.

Obstacles are the four axis-aligned walls (inner faces at 0 and ``arena_size``) and other
robots (circles). Everything is closed-form: cheaper and exact compared with pymunk
segment queries, and it does not touch the physics space.
"""
from __future__ import annotations

import math
from typing import Optional, Sequence

from poi_interfaces.msg import Proximity

# ps0..ps7 of the e-puck, degrees counter-clockwise from the heading (positive = left): ps0
# front-right round to ps7 front-left. One definition, in the interface, for arena and agent.
SENSOR_ANGLES_DEG: tuple[float, ...] = tuple(float(getattr(Proximity, f"PS{i}_DEG")) for i in range(8))
SENSOR_ANGLES_RAD: tuple[float, ...] = tuple(math.radians(a) for a in SENSOR_ANGLES_DEG)
_SENSOR_COS_SIN = tuple((math.cos(a), math.sin(a)) for a in SENSOR_ANGLES_RAD)
SENSOR_COUNT = len(SENSOR_ANGLES_DEG)
NO_READING: tuple[float, ...] = (0.0,) * SENSOR_COUNT


def wall_clearance(x: float, y: float, arena_size: float) -> float:
    """Distance from a centre to the nearest wall face (negative if outside)."""
    return min(x, y, arena_size - x, arena_size - y)


def proximity_readings(x: float, y: float, theta: float, radius: float,
                       sensor_range: float, arena_size: float, check_walls: bool,
                       others: Sequence[tuple[float, float]],
                       other_radius: float,
                       sensors: Optional[Sequence[int]] = None) -> tuple[float, ...]:
    """Readings of the 8 sensors of a robot at (x, y, theta) -- or of ``sensors`` only, in
    that order (each computed exactly as among all eight: a wake check that watches four
    sensors need not trace the other four rays).

    ``check_walls`` lets the caller skip the walls when its own pre-check proved them out
    of range; ``others`` are the centres of the robots worth testing (the caller pre-filters).
    """
    ct, st = math.cos(theta), math.sin(theta)
    r2 = other_radius * other_radius
    out = []
    rays = _SENSOR_COS_SIN if sensors is None else [_SENSOR_COS_SIN[i] for i in sensors]
    for ca, sa in rays:
        ux = ct * ca - st * sa
        uy = st * ca + ct * sa
        ox = x + radius * ux
        oy = y + radius * uy
        best = sensor_range
        if check_walls:
            # Distance along the ray to each wall face it travels towards; an origin
            # already beyond a face (body pressed into the wall) reads as touching.
            if ux > 1e-12:
                best = min(best, max((arena_size - ox) / ux, 0.0))
            elif ux < -1e-12:
                best = min(best, max(-ox / ux, 0.0))
            if uy > 1e-12:
                best = min(best, max((arena_size - oy) / uy, 0.0))
            elif uy < -1e-12:
                best = min(best, max(-oy / uy, 0.0))
        for cx, cy in others:
            fx = ox - cx
            fy = oy - cy
            c = fx * fx + fy * fy - r2
            if c <= 0.0:          # sensor origin inside the other body: touching
                best = 0.0
                break
            b = fx * ux + fy * uy
            if b >= 0.0:          # circle is behind or beside the ray origin
                continue
            disc = b * b - c
            if disc < 0.0:
                continue
            t = -b - math.sqrt(disc)
            if t < best:
                best = t
        out.append(0.0 if best >= sensor_range else 1.0 - best / sensor_range)
    return tuple(out)

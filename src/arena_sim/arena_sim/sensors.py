"""Pure geometry of the 8 e-puck IR proximity sensors.

Each sensor is a ray that starts on the body edge at a fixed angle from the heading and
sees up to ``sensor_range`` metres. The reading is linear in the free distance:
1 when the obstacle touches the body (or overlaps it), 0 when nothing is within range.
Real IR response is non-linear, but the avoidance routine only needs "near" vs "far" and a
bearing, and a linear model keeps the threshold of a proximity wake easy to reason about.

One ray per sensor, as in ARGoS's e-puck model: an obstacle between two rays (e.g. a robot
dead astern, between ps3 and ps4 at +-150 deg) is not seen until it moves onto a ray.

Two models (``arena.proximity_model``): ``linear`` (the above; rays at the e-puck's sensor
angles) and ``argos``, the e-puck of ARGoS's demiurge plugin (v48) that the thesis's published
code ran: its 8 rays leave a ring 1 mm outside the body at 11.25 deg + k * 45 deg (not at the
angles the readings are labelled with), reach 5 cm, and read 298.701 d^2 - 36.8961 d + 1.08212
(clipped to [0, 1]; 0 from d = 4.79 cm on). Reading i keeps the label of our ps_i, the ARGoS ray
that carries that label: ps7 (+17 deg) is the ray at +11.25 deg, ps0 (-17 deg) the one at
-33.75 deg, and so on round the ring.

Obstacles are the four axis-aligned walls (inner faces at 0 and ``arena_size``) and other
robots (circles). Everything is closed-form: cheaper and exact compared with pymunk
segment queries, and it does not touch the physics space.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

from poi_interfaces.msg import Proximity

# ps0..ps7 of the e-puck, degrees counter-clockwise from the heading (positive = left): ps0
# front-right round to ps7 front-left. One definition, in the interface, for arena and agent.
SENSOR_ANGLES_DEG: tuple[float, ...] = tuple(float(getattr(Proximity, f"PS{i}_DEG")) for i in range(8))
SENSOR_ANGLES_RAD: tuple[float, ...] = tuple(math.radians(a) for a in SENSOR_ANGLES_DEG)
_SENSOR_COS_SIN = tuple((math.cos(a), math.sin(a)) for a in SENSOR_ANGLES_RAD)
SENSOR_COUNT = len(SENSOR_ANGLES_DEG)
NO_READING: tuple[float, ...] = (0.0,) * SENSOR_COUNT


def _linear(free: float, sensor_range: float) -> float:
    return 0.0 if free >= sensor_range else 1.0 - free / sensor_range


def _linear_reach(threshold: float, sensor_range: float) -> float:
    return (1.0 - threshold) * sensor_range


_A, _B, _C = 298.701, -36.8961, 1.08212   # CEPuckProximityDefaultSensor::CalculateReading
_ARGOS_CUTOFF_M = 0.05


def _argos(free: float, sensor_range: float) -> float:
    if free >= sensor_range or free > _ARGOS_CUTOFF_M:
        return 0.0
    return min(1.0, max(0.0, (_A * free + _B) * free + _C))


def _argos_reach(threshold: float, sensor_range: float) -> float:
    # the smaller root of A d^2 + B d + (C - t): the response falls from C at 0 to 0 at 4.79 cm
    disc = _B * _B - 4.0 * _A * (_C - threshold)
    root = (-_B - math.sqrt(max(disc, 0.0))) / (2.0 * _A)
    return min(sensor_range, max(root, 0.0) + 1e-9)  # a hair wider: a cheap reject must never be wrong


@dataclass(frozen=True)
class SensorModel:
    name: str
    ray_angles_rad: tuple            # per ps_i, the direction its ray leaves the body in
    origin_offset_m: float           # ray origins this far outside the body edge
    response: Callable[[float, float], float]   # (free distance, range) -> reading in [0, 1]
    reach: Callable[[float, float], float]      # (threshold, range) -> farthest free distance reading >= it
    cos_sin: tuple = ()                         # (cos, sin) of each ray angle, filled in by _model



def _argos_ray_angles() -> tuple:
    # ARGoS ring ray k at 11.25 + 45 k deg carries the reading labelled 17, 50, 90, 150, 210,
    # 270, 310, 343 deg (ci_epuck_proximity_sensor.cpp); our ps_i is labelled SENSOR_ANGLES_DEG[i]
    labels = (17.0, 50.0, 90.0, 150.0, 210.0, 270.0, 310.0, 343.0)
    out = []
    for ours in SENSOR_ANGLES_DEG:
        k = min(range(8), key=lambda j: abs((labels[j] - ours + 180.0) % 360.0 - 180.0))
        out.append(math.radians((11.25 + 45.0 * k + 180.0) % 360.0 - 180.0))
    return tuple(out)


def _model(name, angles, offset, response, reach) -> SensorModel:
    return SensorModel(name, angles, offset, response, reach, tuple((math.cos(a), math.sin(a)) for a in angles))


LINEAR = SensorModel("linear", SENSOR_ANGLES_RAD, 0.0, _linear, _linear_reach, _SENSOR_COS_SIN)
ARGOS = _model("argos", _argos_ray_angles(), 0.001, _argos, _argos_reach)
SENSOR_MODELS = {m.name: m for m in (LINEAR, ARGOS)}


def wall_clearance(x: float, y: float, arena_size: float) -> float:
    """Distance from a centre to the nearest wall face (negative if outside)."""
    return min(x, y, arena_size - x, arena_size - y)


def proximity_readings(x: float, y: float, theta: float, radius: float,
                       sensor_range: float, arena_size: float, check_walls: bool,
                       others: Sequence[tuple[float, float]],
                       other_radius: float,
                       sensors: Optional[Sequence[int]] = None,
                       model: SensorModel = LINEAR) -> tuple[float, ...]:
    """Readings of the 8 sensors of a robot at (x, y, theta) -- or of ``sensors`` only, in
    that order (each computed exactly as among all eight: a wake check that watches four
    sensors need not trace the other four rays).

    ``check_walls`` lets the caller skip the walls when its own pre-check proved them out
    of range; ``others`` are the centres of the robots worth testing (the caller pre-filters).
    """
    ct, st = math.cos(theta), math.sin(theta)
    r2 = other_radius * other_radius
    out = []
    rays = model.cos_sin if sensors is None else [model.cos_sin[i] for i in sensors]
    start = radius + model.origin_offset_m
    response = model.response
    for ca, sa in rays:
        ux = ct * ca - st * sa
        uy = st * ca + ct * sa
        ox = x + start * ux
        oy = y + start * uy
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
        out.append(response(best, sensor_range))
    return tuple(out)

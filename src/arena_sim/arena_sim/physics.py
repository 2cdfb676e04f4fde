"""pymunk arena: square walls, e-pucks as differential-drive discs.

Why the control looks the way it does
-------------------------------------
Chipmunk integrates positions *before* it solves contacts. Writing a robot's velocity
directly before each step would therefore move it into a wall by ``v * dt`` every step and
discard the solver's correction. Instead each substep applies the force that brings the
body's velocity exactly to the wheel-commanded one during the velocity integration
(``f = m * (v_cmd - v) / dt``), and the contact solver then removes what the walls or other
robots forbid. Contacts are frictionless and all shapes are circles or straight walls, so
contact normals pass through the centre and the heading is driven only by the wheels.

The commanded velocity takes effect from the next substep (Chipmunk integrates positions
with the velocity left by the previous solve): a 1/(ticks * substeps) s actuation lag,
20 ms by default, identical in every run.

Speed: all per-robot reads and writes go through ``pymunk.batch`` (one C call each for the
whole swarm), the headings of all substeps of a tick come from one vectorised cos/sin,
and proximity is closed-form geometry (``sensors``) on cached poses, so a tick costs ~10
microseconds of Python per substep rather than a few per robot per substep.

Determinism: bodies are added in sorted id order, never removed, and never sleep, so the
native iteration order (checked every tick) and every call sequence are identical between
runs with the same seed; Chipmunk is deterministic given identical calls.
"""
from __future__ import annotations

import math
from typing import Mapping, Optional

import numpy as np
import pymunk
import pymunk.batch as pb

try:  # the C step without Space.step's Python bookkeeping (~7 us per call), see _step_fn
    from pymunk._chipmunk_cffi import lib as _cp_lib
except ImportError:  # pragma: no cover - other pymunk layouts fall back to Space.step
    _cp_lib = None

from .config import ArenaConfig
from .errors import CommandError, PlacementError, UnknownRobotError
from .rng import stream_rng
from .sensors import NO_READING, SENSOR_COUNT, SENSOR_MODELS, proximity_readings, wall_clearance
from .tiles import TileMap

#: mask -> the sensor indices it names (bit i = ps_i), for the 254 partial masks
_MASK_SENSORS = {m: tuple(i for i in range(SENSOR_COUNT) if m >> i & 1) for m in range(1, 0xFF)}
#: per sensor model, mask -> whether all of those rays point forwards (every point of them ahead of the centre)
_MASK_FORWARD = {name: {m: all(math.cos(model.ray_angles_rad[i]) > 0 for i in s) for m, s in _MASK_SENSORS.items()}
                 for name, model in SENSOR_MODELS.items()}

Pose = tuple[float, float, float]

ROBOT_MASS_KG = 0.2          # e-puck ~200 g; only ratios matter with frictionless contacts
WALL_THICKNESS_M = 0.05      # thick static walls: nothing tunnels through in one substep
COLLISION_SLOP_M = 2e-4      # pymunk's default (0.1) assumes pixels, not metres
COLLISION_BIAS = pow(1.0 - 0.3, 50.0)   # fix ~30 % of any overlap per 20 ms substep
PLACEMENT_GAP_M = 0.01       # free space between initial robots and to the walls
PLACEMENT_ATTEMPTS = 10_000  # per robot, before giving up

_F = pb.BodyFields
_GET_MOTION = _F.VELOCITY
_SET_DRIVE = _F.ANGULAR_VELOCITY | _F.FORCE
_GET_POSE = _F.BODY_ID | _F.ANGLE | _F.POSITION


class Arena:
    """Physics of the robots on the floor; robot ids are ``0 .. robot_count - 1``."""

    def __init__(self, config: ArenaConfig, tiles: TileMap,
                 initial_poses: Optional[Mapping[int, Pose]] = None) -> None:
        self._cfg = config
        self._tiles = tiles
        self._ids: tuple[int, ...] = tuple(range(config.robot_count))
        self._index = {rid: i for i, rid in enumerate(self._ids)}
        n = len(self._ids)
        self._size = config.arena_size_m
        self._radius = config.robot_radius_m
        self._range = config.proximity_range_m
        self._sensor_model = SENSOR_MODELS[config.proximity_model]
        self._mask_forward = _MASK_FORWARD[config.proximity_model]
        self._vmax = config.max_speed_m_s
        self._substeps = config.physics_substeps
        self._dt = 1.0 / (config.ticks_per_second * config.physics_substeps)
        self._steps = 0

        poses = self._initial_poses(initial_poses)
        self._space = space = pymunk.Space()
        space.collision_slop = COLLISION_SLOP_M
        space.collision_bias = COLLISION_BIAS
        self._add_walls(space)
        self._bodies: list[pymunk.Body] = []
        moment = pymunk.moment_for_circle(ROBOT_MASS_KG, 0.0, self._radius)
        for rid in self._ids:
            body = pymunk.Body(ROBOT_MASS_KG, moment)
            body.position = poses[rid][0], poses[rid][1]
            body.angle = poses[rid][2]
            shape = pymunk.Circle(body, self._radius)
            shape.friction = 0.0
            shape.elasticity = 0.0
            space.add(body, shape)
            self._bodies.append(body)

        # Wheel commands as differential-drive (v, omega), vectorised for the substep loop.
        # Python lists: a numpy scalar write costs more than the one conversion per tick.
        self._wheels: list[tuple[float, float]] = [(0.0, 0.0)] * n
        self._v = [0.0] * n
        self._w = [0.0] * n
        self._axle = config.axle_length_m

        self._init_batch()
        self._read_poses()

    # -- construction -------------------------------------------------------------------
    def _add_walls(self, space: pymunk.Space) -> None:
        # Segment centre lines sit half a thickness outside the floor so the inner faces
        # are exactly x = 0, x = L, y = 0, y = L; they overlap at the corners (no gaps).
        h, lo, hi = WALL_THICKNESS_M, -WALL_THICKNESS_M, self._size + WALL_THICKNESS_M
        for a, b in (((lo, lo), (hi, lo)), ((hi, lo), (hi, hi)),
                     ((hi, hi), (lo, hi)), ((lo, hi), (lo, lo))):
            wall = pymunk.Segment(space.static_body, a, b, h)
            wall.friction = 0.0
            wall.elasticity = 0.0
            space.add(wall)

    def _initial_poses(self, given: Optional[Mapping[int, Pose]]) -> dict[int, Pose]:
        r, size = self._radius, self._size
        if given is not None:
            if sorted(given) != list(self._ids):
                raise PlacementError(f"initial poses must cover exactly robots "
                                     f"{list(self._ids)}, got {sorted(given)}")
            poses = {rid: (float(p[0]), float(p[1]), float(p[2])) for rid, p in given.items()}
            for rid, (x, y, th) in sorted(poses.items()):
                if not all(math.isfinite(v) for v in (x, y, th)):
                    raise PlacementError(f"robot {rid}: non-finite pose {(x, y, th)}")
                if not (r <= x <= size - r and r <= y <= size - r):
                    raise PlacementError(f"robot {rid}: pose ({x}, {y}) puts the body "
                                         f"outside the {size} m arena")
            for a in self._ids:
                for b in self._ids[a + 1:]:
                    d = math.hypot(poses[a][0] - poses[b][0], poses[a][1] - poses[b][1])
                    if d < 2 * r - 1e-9:
                        raise PlacementError(f"robots {a} and {b} overlap ({d:.4f} m apart)")
            return poses

        rng = stream_rng(self._cfg.seed, "placement")
        lo, hi = r + PLACEMENT_GAP_M, size - r - PLACEMENT_GAP_M
        min_d2 = (2 * r + PLACEMENT_GAP_M) ** 2
        placed = np.empty((len(self._ids), 2))
        poses = {}
        for i, rid in enumerate(self._ids):
            for _ in range(PLACEMENT_ATTEMPTS):
                x, y = rng.uniform(lo, hi, 2)
                if i == 0 or (((placed[:i] - (x, y)) ** 2).sum(axis=1) >= min_d2).all():
                    break
            else:
                raise PlacementError(f"no room for robot {rid} after {PLACEMENT_ATTEMPTS} "
                                     f"attempts ({len(self._ids)} robots in {size} m)")
            placed[i] = x, y
            poses[rid] = (float(x), float(y), float(rng.uniform(-math.pi, math.pi)))
        return poses

    def _init_batch(self) -> None:
        ids_buf = pb.Buffer()
        pb.get_space_bodies(self._space, _F.BODY_ID, ids_buf)
        native = np.frombuffer(ids_buf.int_buf(), dtype=np.uintp).copy()
        row_of = {int(bid): row for row, bid in enumerate(native)}
        rows = np.array([row_of[b.id] for b in self._bodies], dtype=np.intp)
        self._native_ids = native
        self._native_id_bytes = bytes(ids_buf.int_buf())
        # Robots normally come first in native order; a slice then avoids fancy indexing.
        self._rows = slice(0, len(rows)) if np.array_equal(rows, np.arange(len(rows))) \
            else rows
        self._n_records = len(native)

        motion = pb.get_body_layout(_GET_MOTION)
        self._m_stride = motion.float_stride
        self._m_vel = motion[_F.VELOCITY][0]
        self._sub_index = np.arange(self._substeps, dtype=np.float64)[:, None]
        drive = pb.get_body_layout(_SET_DRIVE)
        self._drive = np.zeros((self._n_records, drive.float_stride))
        self._d_w = drive[_F.ANGULAR_VELOCITY][0]
        self._d_f = drive[_F.FORCE][0]
        self._drive_buf = pb.Buffer()
        self._drive_buf.set_float_buf(self._drive)  # exported: updated in place every substep
        pose = pb.get_body_layout(_GET_POSE)
        self._p_stride = pose.float_stride
        self._p_angle = pose[_F.ANGLE][0]
        self._p_pos = pose[_F.POSITION][0]
        self._get_buf = pb.Buffer()
        self._step_fn = self._make_step_fn()

    def _make_step_fn(self):
        """Space.step only adds Python bookkeeping for add/remove/post-step callbacks,
        none of which this private space ever uses after construction; calling the C
        step directly is the same computation."""
        space = self._space
        raw = getattr(_cp_lib, "cpSpaceStep", None)
        if raw is None or getattr(space, "threaded", False):
            return space.step
        space.step(0.0)   # runs the one-off mass checks; a zero step moves nothing
        handle = space._space
        return lambda dt: raw(handle, dt)

    # -- public API ---------------------------------------------------------------------
    @property
    def robot_ids(self) -> tuple[int, ...]:
        return self._ids

    @property
    def config(self) -> ArenaConfig:
        return self._cfg

    @property
    def tiles(self) -> TileMap:
        return self._tiles

    @property
    def steps(self) -> int:
        """Number of ticks stepped so far."""
        return self._steps

    @property
    def time_s(self) -> float:
        return self._steps / self._cfg.ticks_per_second

    def _idx(self, robot_id: int) -> int:
        try:
            return self._index[robot_id]
        except (KeyError, TypeError):
            raise UnknownRobotError(robot_id) from None

    def set_wheels(self, robot_id: int, left_m_s: float, right_m_s: float) -> tuple[float, float]:
        """Command wheel speeds (held until the next command); returns the clamped pair."""
        i = self._idx(robot_id)
        for name, value in (("left", left_m_s), ("right", right_m_s)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise CommandError(f"robot {robot_id}: {name} wheel speed {value!r} "
                                   f"is not a finite number")
        vmax = self._vmax
        left = min(max(float(left_m_s), -vmax), vmax)
        right = min(max(float(right_m_s), -vmax), vmax)
        self._wheels[i] = (left, right)
        self._v[i] = 0.5 * (left + right)
        self._w[i] = (right - left) / self._axle
        return left, right

    def wheels(self, robot_id: int) -> tuple[float, float]:
        return self._wheels[self._idx(robot_id)]

    def step(self) -> None:
        """Advance one tick (``physics_substeps`` fixed solver steps)."""
        space, rows, dt, n_sub = self._space, self._rows, self._dt, self._substeps
        step_fn, get, put = self._step_fn, pb.get_space_bodies, pb.set_space_bodies
        drive, buf, drive_buf = self._drive, self._get_buf, self._drive_buf
        v, w = np.array(self._v), np.array(self._w)
        drive[rows, self._d_w] = w
        # Frictionless contacts through the centre never change omega, so the heading at
        # the start of substep s is theta0 + s * omega * dt: all commanded velocities of
        # the tick come from one vectorised cos/sin.
        heading = self._theta[None, :] + self._sub_index * (w * dt)[None, :]
        v_cmd = np.empty((n_sub, len(self._ids), 2))
        np.multiply(np.cos(heading), v, out=v_cmd[:, :, 0])
        np.multiply(np.sin(heading), v, out=v_cmd[:, :, 1])
        force = drive[rows, self._d_f:self._d_f + 2]   # a view when rows is a slice
        gain = ROBOT_MASS_KG / dt
        vel_cols = slice(self._m_vel, self._m_vel + 2)
        stride = self._m_stride
        for s in range(n_sub):
            buf.clear()
            get(space, _GET_MOTION, buf)
            vel = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(-1, stride)[rows, vel_cols]
            # the force that makes the pre-solve velocity exactly the commanded one
            np.subtract(v_cmd[s], vel, out=force)
            force *= gain
            if not isinstance(rows, slice):
                drive[rows, self._d_f:self._d_f + 2] = force
            put(space, _SET_DRIVE, drive_buf)
            step_fn(dt)
        self._steps += 1
        self._read_poses()

    def _read_poses(self) -> None:
        buf = self._get_buf
        buf.clear()
        pb.get_space_bodies(self._space, _GET_POSE, buf)
        if buf.int_buf()[:] != self._native_id_bytes:
            raise RuntimeError("pymunk body iteration order changed; determinism is lost")
        rec = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(-1, self._p_stride)
        rows = self._rows
        # Copies: the batch buffer is reused, and the radio keeps position snapshots.
        self._xy = rec[rows, self._p_pos:self._p_pos + 2].copy()
        self._theta = rec[rows, self._p_angle].copy()
        self._pose_list: Optional[list[list[float]]] = None
        self._near: Optional[list[list[int]]] = None
        self._nearest: Optional[list[float]] = None
        self._prox: dict[int, tuple[float, ...]] = {}
        self._grounds: Optional[np.ndarray] = None
        self._ground_list: Optional[list[int]] = None

    def _poses_as_lists(self) -> list[list[float]]:
        if self._pose_list is None:
            self._pose_list = np.column_stack((self._xy, self._theta)).tolist()
        return self._pose_list

    def pose(self, robot_id: int) -> Pose:
        """(x, y, theta) with theta wrapped to [-pi, pi]."""
        x, y, th = self._poses_as_lists()[self._idx(robot_id)]
        return x, y, math.remainder(th, math.tau)

    def poses(self) -> dict[int, Pose]:
        return {rid: self.pose(rid) for rid in self._ids}

    def positions(self) -> np.ndarray:
        """(N, 2) array of centres in robot-id order (a fresh array each tick; do not
        mutate)."""
        return self._xy

    def ground(self, robot_id: int) -> int:
        """Colour of the tile under the robot centre."""
        i = self._idx(robot_id)
        if self._ground_list is None:
            self._ground_list = self.grounds().tolist()
        return self._ground_list[i]

    def grounds(self) -> np.ndarray:
        """Colour under every robot, in robot-id order (cached per tick; do not mutate)."""
        if self._grounds is None:
            self._grounds = self._tiles.colours_at_clamped(self._xy[:, 0], self._xy[:, 1])
        return self._grounds

    # -- proximity ----------------------------------------------------------------------
    def _neighbourhood(self) -> tuple[list[list[int]], list[float]]:
        """Per robot: indices of robots close enough to be seen by any sensor, and the
        nearest centre distance. Computed once per tick, only if someone asks."""
        if self._near is None:
            n = len(self._ids)
            near: list[list[int]] = [[] for _ in range(n)]
            if n > 1:
                d = self._xy[:, None, :] - self._xy[None, :, :]
                d2 = np.einsum("ijk,ijk->ij", d, d)
                np.fill_diagonal(d2, np.inf)
                reach = 2 * self._radius + self._range + self._sensor_model.origin_offset_m
                for a, b in zip(*np.nonzero(d2 <= reach * reach)):
                    near[a].append(int(b))
                nearest = np.sqrt(d2.min(axis=1)).tolist()
            else:
                nearest = [math.inf] * n
            self._near, self._nearest = near, nearest
        return self._near, self._nearest  # type: ignore[return-value]

    def proximity(self, robot_id: int) -> tuple[float, ...]:
        """The 8 readings ps0..ps7 in [0, 1] (see ``sensors``); cached per tick."""
        i = self._idx(robot_id)
        cached = self._prox.get(i)
        if cached is not None:
            return cached
        x, y, th = self._poses_as_lists()[i]
        near_walls = wall_clearance(x, y, self._size) - self._radius <= self._range + self._sensor_model.origin_offset_m
        near = self._neighbourhood()[0][i]
        if not near_walls and not near:
            reading = NO_READING
        else:
            xy = self._poses_as_lists()
            reading = proximity_readings(x, y, th, self._radius, self._range, self._size,
                                         near_walls, [(xy[j][0], xy[j][1]) for j in near],
                                         self._radius, model=self._sensor_model)
        self._prox[i] = reading
        return reading

    def _watched_reach(self, i: int, x: float, y: float, th: float, threshold: float, mask: int,
                       reach: float, near_walls: bool) -> bool:
        """Whether a sensor of ``mask`` reads >= threshold: only those rays, each traced exactly
        as :meth:`proximity` traces it, and only against what could bring a reading that high --
        the walls and the robots within ``reach`` of the body, and for rays that all point
        forwards not a robot wholly behind the centre line (an obstacle farther away can only
        lower a reading below the threshold, never raise one above it)."""
        r = self._radius
        xy = self._poses_as_lists()
        limit2 = (2 * r + reach) ** 2
        front = self._mask_forward[mask]
        hx, hy = math.cos(th), math.sin(th)
        others = []
        for j in self._neighbourhood()[0][i]:
            ox, oy = xy[j][0], xy[j][1]
            dx, dy = ox - x, oy - y
            if dx * dx + dy * dy <= limit2 and not (front and dx * hx + dy * hy < -r):
                others.append((ox, oy))
        if not others and not near_walls:
            return False
        readings = proximity_readings(x, y, th, r, self._range, self._size, near_walls, others, r,
                                      _MASK_SENSORS[mask], model=self._sensor_model)
        return max(readings) >= threshold

    def any_proximity_at_least(self, robot_id: int, threshold: float, mask: int = 0) -> bool:
        """True iff some reading >= threshold -- of the sensors in ``mask`` (bit i = ps_i;
        0 = all eight); rejects cheaply when nothing is that close."""
        if not (0.0 < threshold <= 1.0):
            raise CommandError(f"proximity threshold {threshold!r} must be in (0, 1]")
        if not (0 <= mask <= 0xFF):
            raise CommandError(f"proximity sensor mask {mask!r} must be in 0..255")
        i = self._idx(robot_id)
        cached = self._prox.get(i)
        if cached is None:
            # A reading >= t needs an obstacle within the model's reach of t (linear: (1 - t) *
            # range) of the ray origins.
            reach = self._sensor_model.reach(threshold, self._range) + self._sensor_model.origin_offset_m
            x, y, th = self._poses_as_lists()[i]
            near_walls = wall_clearance(x, y, self._size) - self._radius <= reach
            if not near_walls and self._neighbourhood()[1][i] - 2 * self._radius > reach:
                return False
            if mask == 0 or mask == 0xFF:
                cached = self.proximity(robot_id)
            else:
                return self._watched_reach(i, x, y, th, threshold, mask, reach, near_walls)
        if mask == 0 or mask == 0xFF:
            return max(cached) >= threshold
        return any(v >= threshold for i, v in enumerate(cached) if mask >> i & 1)

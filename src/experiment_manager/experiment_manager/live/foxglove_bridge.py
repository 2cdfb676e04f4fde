"""Watch a running or replayed run live in Foxglove (``--foxglove`` on ``sweep`` and ``replay``).

Three layers, from the bottom:

* pure conversions (no ROS, no SDK): our messages (``Poses``, ``RobotState``, ``ChainStatus``;
  rclpy or rosbags objects alike, only their fields are read) become plain dicts: a Foxglove
  ``SceneUpdate`` in that schema's field names (tiles as flat cubes, robots as spheres filled
  with their opinion, a heading arrow, a red ring under a Byzantine robot, the id as text) and
  JSON records with numeric fields for Foxglove's Plot panel. Every field is checked: a bad
  message raises :class:`FoxgloveInputError` naming what was wrong and changes nothing.
* :class:`RunView`: one run's channels in a ``foxglove.Context`` (the ``foxglove-sdk``
  package), fed message by message; it keeps the latest state of each *known* robot only, so
  its memory is bounded by the run's robot count whatever arrives.
* a thin rclpy node (:func:`make_bridge_node`) that subscribes to the run's observer topics
  (raw bytes, deserialised here so bad bytes become a typed error) and feeds a view; and the
  helpers the CLIs use (:func:`sweep_extra_nodes`, :func:`serve_replay`).

Foxglove channels of a run: ``/arena/scene`` (foxglove.SceneUpdate; tiles re-sent every
10 simulated seconds and at the next poses after a client subscribes, so a late client gets
the floor), ``/epuck_<i>/state`` and, for chain runs,
``/epuck_<i>/chain/status`` (JSON), and ``/swarm/opinions`` (JSON counts). Message log times
are simulated time (from each message's tick), and the server broadcasts simulated time, so
a run's view is a function of the run, not of the machine's clock.

The server binds 127.0.0.1 only and speaks the SDK's WebSocket protocol (subprotocol
``foxglove.sdk.v1``, what the Foxglove app opens with "Foxglove WebSocket"). A browser page
may open it only if it is served from this machine (``Origin`` of 127.0.0.1, localhost or
[::1]); clients that send no ``Origin`` (the Foxglove desktop app, scripts) are served.
"""
from __future__ import annotations

import contextlib
import math
import threading
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, Iterator, List, Mapping, Optional, Sequence, Tuple

from epuck_agent.config import BLACK, WHITE
from experiment_manager.bags import io as bagio
from experiment_manager.bags.analyze import read_config
from experiment_manager.bags.io import chain_status_topic, state_topic, tick_to_ns
from experiment_manager.bags.recorder import rclpy_qos  # the recorder's QoS matches every publisher
from experiment_manager.live.foxglove_relay import OriginRelay, RelayError, loopback_tls
from experiment_manager.run.plan import BLOCKCHAIN_APPROACHES, arena_config_kwargs
from experiment_manager.spec.flags import add_bool_flag

__all__ = [
    "DEFAULT_PORT",
    "HOST",
    "SCENE_TOPIC",
    "OPINIONS_TOPIC",
    "FoxgloveInputError",
    "FoxgloveServeError",
    "ArenaLayout",
    "stamp_of_tick",
    "poses_from_msg",
    "state_record",
    "chain_status_record",
    "opinion_counts_record",
    "tiles_entity",
    "robot_entity",
    "scene_update",
    "sdk_scene_update",
    "RunView",
    "FoxgloveServer",
    "serve",
    "stop_serving",
    "add_foxglove_arguments",
    "check_port",
    "sweep_port",
    "port_is_free",
    "make_bridge_node",
    "sweep_extra_nodes",
    "serve_replay",
]

DEFAULT_PORT = 8765
HOST = "127.0.0.1"  # never another interface: the viewer has no authentication
SCENE_TOPIC = "/arena/scene"
OPINIONS_TOPIC = "/swarm/opinions"
ARENA_FRAME = "arena"
TILES_REFRESH_NS = 10_000_000_000  # re-send the floor every 10 simulated seconds (and on subscribe)
DEFAULT_ROBOT_RADIUS_M = 0.035
DEFAULT_TICKS_PER_SECOND = 10

# Bounds on what one message may carry (our nodes stay far below them).
MAX_ROBOTS = 4096
MAX_REASONS = 64
MAX_TEXT = 64
MAX_HEAD_BYTES = 64

OPINION_NAMES = {WHITE: "white", BLACK: "black"}
# Same conventions as the report's arena figure: robot fill = opinion, red = Byzantine.
OPINION_COLOURS = {WHITE: (0.97, 0.97, 0.97, 1.0), BLACK: (0.05, 0.05, 0.05, 1.0)}
UNKNOWN_COLOUR = (1.0, 0.6, 0.0, 1.0)  # no state received yet
TILE_COLOURS = {WHITE: (0.88, 0.88, 0.88, 1.0), BLACK: (0.38, 0.38, 0.38, 1.0)}
BYZANTINE_COLOUR = (0.85, 0.1, 0.1, 1.0)
HEADING_COLOUR = (0.12, 0.45, 0.85, 1.0)
LABEL_COLOUR = (0.12, 0.45, 0.85, 1.0)


class FoxgloveInputError(ValueError):
    """A message cannot be shown: the text names the topic or field and what is wrong."""


class FoxgloveServeError(RuntimeError):
    """The Foxglove server cannot serve (bad port, port in use, ...)."""


# --------------------------------------------------------------------------------------------
# The arena floor
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ArenaLayout:
    """What the scene needs of the arena: its size, its tiles (``tiles[iy][ix]``), the robot
    radius and the tick rate."""

    size_m: float
    tiles: Tuple[Tuple[int, ...], ...]
    robot_radius_m: float = DEFAULT_ROBOT_RADIUS_M
    ticks_per_second: int = DEFAULT_TICKS_PER_SECOND

    @classmethod
    def from_arena_params(cls, arena: Mapping[str, Any]) -> "ArenaLayout":
        """The floor the arena node builds from a plan's ``arena`` parameters (seeded, so the
        same tiles as the run), via the arena's own config and tile code."""
        from arena_sim.config import ArenaConfig
        from arena_sim.tiles import TileMap

        @dataclass(frozen=True)
        class _ArenaOnly:  # arena_config_kwargs reads only a plan's ``arena``
            arena: Mapping[str, Any]

        config = ArenaConfig(**arena_config_kwargs(_ArenaOnly(dict(arena))))  # type: ignore[arg-type]
        tiles = TileMap.from_config(config)
        return cls(size_m=float(config.arena_size_m),
                   tiles=tuple(tuple(int(v) for v in row) for row in tiles.grid),
                   robot_radius_m=float(config.robot_radius_m),
                   ticks_per_second=int(config.ticks_per_second))


# --------------------------------------------------------------------------------------------
# Pure conversions: our messages -> checked plain values
# --------------------------------------------------------------------------------------------
def stamp_of_tick(tick: int, ticks_per_second: int) -> int:
    """Sim time of a tick in ns, exactly as the arena stamps /clock."""
    return tick_to_ns(int(tick), ticks_per_second)


def _finite(where: str, value: Any) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise FoxgloveInputError(f"{where}: {value!r} is not a number") from None
    if not math.isfinite(out):
        raise FoxgloveInputError(f"{where}: {value!r} is not a finite number")
    return out


def _uint(where: str, value: Any, bits: int = 64) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        try:
            as_int = int(value)
        except (TypeError, ValueError):
            raise FoxgloveInputError(f"{where}: {value!r} is not an integer") from None
        if as_int != value:
            raise FoxgloveInputError(f"{where}: {value!r} is not an integer")
        value = as_int
    if not 0 <= value < (1 << bits):
        raise FoxgloveInputError(f"{where}: {value} is outside 0..2^{bits}-1")
    return int(value)


def _text(where: str, value: Any) -> str:
    text = str(value)
    if len(text) > MAX_TEXT:
        raise FoxgloveInputError(f"{where}: text of {len(text)} characters (at most {MAX_TEXT})")
    if not text.isprintable():
        raise FoxgloveInputError(f"{where}: {text!r} holds non-printable characters")
    return text


def _choice(where: str, value: Any, allowed: Mapping[int, str]) -> int:
    v = _uint(where, value, 8)
    if v not in allowed:
        raise FoxgloveInputError(f"{where}: {v} is not one of "
                                 + ", ".join(f"{k} ({n})" for k, n in sorted(allowed.items())))
    return v


def poses_from_msg(msg: Any, known_ids: Iterable[int]) -> Tuple[int, Dict[int, Tuple[float, float, float]]]:
    """``(tick, {robot id: (x, y, theta)})`` of a ``Poses`` message of this run's robots."""
    known = set(known_ids)
    tick = _uint("/arena/poses tick", msg.tick)
    ids, xs, ys, ths = list(msg.ids), list(msg.x), list(msg.y), list(msg.theta)
    if len(ids) > MAX_ROBOTS:
        raise FoxgloveInputError(f"/arena/poses: {len(ids)} ids (at most {MAX_ROBOTS})")
    if not len(ids) == len(xs) == len(ys) == len(ths):
        raise FoxgloveInputError(f"/arena/poses: arrays of different lengths (ids {len(ids)}, "
                                 f"x {len(xs)}, y {len(ys)}, theta {len(ths)})")
    out: Dict[int, Tuple[float, float, float]] = {}
    for i, rid in enumerate(ids):
        rid = _uint(f"/arena/poses ids[{i}]", rid, 32)
        if rid not in known:
            raise FoxgloveInputError(f"/arena/poses ids[{i}]: robot {rid} is not in this run")
        if rid in out:
            raise FoxgloveInputError(f"/arena/poses ids[{i}]: robot {rid} appears twice")
        out[rid] = (_finite(f"/arena/poses x[{i}]", xs[i]), _finite(f"/arena/poses y[{i}]", ys[i]),
                    _finite(f"/arena/poses theta[{i}]", ths[i]))
    return tick, out


def state_record(msg: Any, robot_id: int, ticks_per_second: int = DEFAULT_TICKS_PER_SECOND) -> Dict[str, Any]:
    """A ``RobotState`` of robot ``robot_id`` as a JSON record (numbers for Plot)."""
    where = f"/epuck_{robot_id}/state"
    rid = _uint(f"{where} id", msg.id, 32)
    if rid != robot_id:
        raise FoxgloveInputError(f"{where} id: {rid} is not the robot of the topic ({robot_id})")
    tick = _uint(f"{where} tick", msg.tick)
    return {
        "id": rid,
        "tick": tick,
        "time_s": tick / ticks_per_second,
        "opinion": _choice(f"{where} opinion", msg.opinion, OPINION_NAMES),
        "quality": _finite(f"{where} quality", msg.quality),
        "phase": _choice(f"{where} phase", msg.phase, {0: "exploration", 1: "dissemination"}),
        "byzantine": bool(msg.byzantine),
        "final": bool(msg.final),
    }


_CHAIN_COUNTERS = ("forks", "reorgs", "orphaned_blocks", "rejected_blocks", "deferred_blocks",
                   "equivocations", "blocks_sealed", "txs_sent", "mempool")


def chain_status_record(msg: Any, robot_id: int,
                        ticks_per_second: int = DEFAULT_TICKS_PER_SECOND) -> Dict[str, Any]:
    """A ``ChainStatus`` of robot ``robot_id`` as a JSON record; rejections by rule name."""
    where = f"/epuck_{robot_id}/chain/status"
    rid = _uint(f"{where} robot_id", msg.robot_id, 32)
    if rid != robot_id:
        raise FoxgloveInputError(f"{where} robot_id: {rid} is not the robot of the topic ({robot_id})")
    tick = _uint(f"{where} tick", msg.tick)
    head = bytes(bytearray(msg.head_hash))
    if len(head) > MAX_HEAD_BYTES:
        raise FoxgloveInputError(f"{where} head_hash: {len(head)} bytes (at most {MAX_HEAD_BYTES})")
    reasons, counts = list(msg.reject_reasons), list(msg.reject_counts)
    if len(reasons) > MAX_REASONS:
        raise FoxgloveInputError(f"{where} reject_reasons: {len(reasons)} names (at most {MAX_REASONS})")
    if len(reasons) != len(counts):
        raise FoxgloveInputError(f"{where}: {len(reasons)} reject_reasons but {len(counts)} reject_counts")
    rejections: Dict[str, int] = {}
    for i, (name, count) in enumerate(zip(reasons, counts)):
        name = _text(f"{where} reject_reasons[{i}]", name)
        if name in rejections:
            raise FoxgloveInputError(f"{where} reject_reasons[{i}]: {name!r} appears twice")
        rejections[name] = _uint(f"{where} reject_counts[{i}]", count, 32)
    record: Dict[str, Any] = {
        "robot_id": rid,
        "tick": tick,
        "time_s": tick / ticks_per_second,
        "engine": _text(f"{where} engine", msg.engine),
        "height": _uint(f"{where} height", msg.height),
        "head": head.hex(),
    }
    for name in _CHAIN_COUNTERS:
        record[name] = _uint(f"{where} {name}", getattr(msg, name), 32)
    record["rejections"] = dict(sorted(rejections.items()))
    record["seal_cpu_s"] = _finite(f"{where} seal_cpu_s", msg.seal_cpu_s)
    record["verify_cpu_s"] = _finite(f"{where} verify_cpu_s", msg.verify_cpu_s)
    record["final"] = bool(msg.final)
    return record


def opinion_counts_record(states: Mapping[int, Mapping[str, Any]], robot_ids: Sequence[int], tick: int,
                          ticks_per_second: int = DEFAULT_TICKS_PER_SECOND) -> Dict[str, Any]:
    """Opinions of the honest robots (as the report counts them), Byzantine and silent robots."""
    white = black = byzantine = unknown = 0
    for rid in sorted(robot_ids):
        st = states.get(rid)
        if st is None:
            unknown += 1
        elif st["byzantine"]:
            byzantine += 1
        elif st["opinion"] == WHITE:
            white += 1
        else:
            black += 1
    return {"tick": int(tick), "time_s": tick / ticks_per_second, "white": white, "black": black,
            "byzantine": byzantine, "unknown": unknown}


# --------------------------------------------------------------------------------------------
# Pure conversions: the scene (a foxglove.SceneUpdate as a dict in the schema's field names)
# --------------------------------------------------------------------------------------------
def _timestamp(stamp_ns: int) -> Dict[str, int]:
    sec, nsec = divmod(int(stamp_ns), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def _colour(rgba: Tuple[float, float, float, float]) -> Dict[str, float]:
    r, g, b, a = rgba
    return {"r": r, "g": g, "b": b, "a": a}


def _pose(x: float, y: float, z: float, yaw: float = 0.0) -> Dict[str, Any]:
    return {"position": {"x": x, "y": y, "z": z},
            "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2.0), "w": math.cos(yaw / 2.0)}}


def tiles_entity(layout: ArenaLayout, stamp_ns: int) -> Dict[str, Any]:
    """The floor: one flat cube per tile, at its centre, in the arena's corner-origin frame."""
    n = len(layout.tiles)
    side = layout.size_m / n
    cubes = []
    for iy, row in enumerate(layout.tiles):
        for ix, value in enumerate(row):
            cubes.append({"pose": _pose((ix + 0.5) * side, (iy + 0.5) * side, -0.001),
                          "size": {"x": side, "y": side, "z": 0.002},
                          "color": _colour(TILE_COLOURS[BLACK if value else WHITE])})
    return {"id": "tiles", "frame_id": ARENA_FRAME, "timestamp": _timestamp(stamp_ns),
            "metadata": [{"key": "tiles_per_side", "value": str(n)},
                         {"key": "black_tiles", "value": str(sum(sum(1 for v in r if v) for r in layout.tiles))}],
            "cubes": cubes}


def robot_entity(rid: int, pose: Tuple[float, float, float], state: Optional[Mapping[str, Any]],
                 radius_m: float, stamp_ns: int) -> Dict[str, Any]:
    """One robot: a sphere filled with its opinion, a heading arrow, its id, a red ring if Byzantine."""
    x, y, theta = pose
    opinion = None if state is None else state["opinion"]
    byzantine = bool(state and state["byzantine"])
    d = 2.0 * radius_m
    entity: Dict[str, Any] = {
        "id": f"robot_{rid}", "frame_id": ARENA_FRAME, "timestamp": _timestamp(stamp_ns),
        "metadata": [{"key": "robot_id", "value": str(rid)},
                     {"key": "opinion", "value": OPINION_NAMES.get(opinion, "unknown")},
                     {"key": "byzantine", "value": "true" if byzantine else "false"}],
        "spheres": [{"pose": _pose(x, y, radius_m), "size": {"x": d, "y": d, "z": d},
                     "color": _colour(OPINION_COLOURS.get(opinion, UNKNOWN_COLOUR))}],
        "arrows": [{"pose": _pose(x, y, d, theta), "shaft_length": 1.2 * radius_m,
                    "shaft_diameter": 0.25 * radius_m, "head_length": 0.5 * radius_m,
                    "head_diameter": 0.6 * radius_m, "color": _colour(HEADING_COLOUR)}],
        "texts": [{"pose": _pose(x, y, 2.0 * d), "billboard": True, "font_size": 14.0,
                   "scale_invariant": True, "color": _colour(LABEL_COLOUR), "text": str(rid)}],
    }
    if byzantine:
        entity["cylinders"] = [{"pose": _pose(x, y, 0.002), "size": {"x": 1.4 * d, "y": 1.4 * d, "z": 0.004},
                                "bottom_scale": 1.0, "top_scale": 1.0, "color": _colour(BYZANTINE_COLOUR)}]
    return entity


def scene_update(poses: Mapping[int, Tuple[float, float, float]], states: Mapping[int, Mapping[str, Any]],
                 stamp_ns: int, layout: Optional[ArenaLayout] = None, with_tiles: bool = False,
                 radius_m: Optional[float] = None) -> Dict[str, Any]:
    """A SceneUpdate (as a dict): every robot with a pose, in id order; the floor if asked."""
    radius = radius_m if radius_m is not None else (layout.robot_radius_m if layout else DEFAULT_ROBOT_RADIUS_M)
    entities = []
    if with_tiles and layout is not None:
        entities.append(tiles_entity(layout, stamp_ns))
    entities += [robot_entity(rid, poses[rid], states.get(rid), radius, stamp_ns) for rid in sorted(poses)]
    return {"entities": entities}


# --------------------------------------------------------------------------------------------
# The SDK side
# --------------------------------------------------------------------------------------------
def sdk_scene_update(scene: Mapping[str, Any]):
    """The ``foxglove.messages.SceneUpdate`` of a :func:`scene_update` dict."""
    from foxglove import messages as fm

    def pose(p):
        return fm.Pose(position=fm.Vector3(**p["position"]), orientation=fm.Quaternion(**p["orientation"]))

    nested = {"pose": pose, "size": lambda v: fm.Vector3(**v), "color": lambda v: fm.Color(**v)}
    kinds = {"cubes": fm.CubePrimitive, "spheres": fm.SpherePrimitive, "arrows": fm.ArrowPrimitive,
             "cylinders": fm.CylinderPrimitive, "texts": fm.TextPrimitive}

    def primitive(cls, fields):
        return cls(**{k: nested[k](v) if k in nested else v for k, v in fields.items()})

    def entity(e):
        kwargs = {k: [primitive(kinds[k], p) for p in e[k]] for k in kinds if k in e}
        return fm.SceneEntity(id=e["id"], frame_id=e["frame_id"], timestamp=fm.Timestamp(**e["timestamp"]),
                              metadata=[fm.KeyValuePair(**kv) for kv in e.get("metadata", ())], **kwargs)

    return fm.SceneUpdate(entities=[entity(e) for e in scene["entities"]])


def _schema(title: str, properties: Mapping[str, str]) -> Dict[str, Any]:
    types = {"int": {"type": "integer"}, "num": {"type": "number"}, "bool": {"type": "boolean"},
             "str": {"type": "string"},
             "counts": {"type": "object", "additionalProperties": {"type": "integer"}}}
    return {"title": title, "type": "object",
            "properties": {k: types[v] for k, v in properties.items()}}


STATE_SCHEMA = _schema("poi.RobotState", {
    "id": "int", "tick": "int", "time_s": "num", "opinion": "int", "quality": "num", "phase": "int",
    "byzantine": "bool", "final": "bool"})
CHAIN_STATUS_SCHEMA = _schema("poi.ChainStatus", dict(
    {"robot_id": "int", "tick": "int", "time_s": "num", "engine": "str", "height": "int", "head": "str"},
    **{k: "int" for k in _CHAIN_COUNTERS}, rejections="counts", seal_cpu_s="num", verify_cpu_s="num",
    final="bool"))
OPINIONS_SCHEMA = _schema("poi.OpinionCounts", {
    "tick": "int", "time_s": "num", "white": "int", "black": "int", "byzantine": "int", "unknown": "int"})


def _json_channel(topic: str, schema: Mapping[str, Any], context: Any):
    import foxglove

    return foxglove.Channel(topic, schema=foxglove.Schema(name=schema["title"], encoding="jsonschema",
                                                          data=_json_bytes(schema)),
                            message_encoding="json", context=context)


def _json_bytes(value: Any) -> bytes:
    import json

    return json.dumps(value, sort_keys=True).encode("utf-8")


class RunView:
    """One run's Foxglove channels, fed with our messages (no ROS here).

    Holds the latest state and chain status of the run's robots only (a message about any
    other robot is refused), so memory is bounded by the run. Each ``/arena/poses`` message
    produces a scene update and re-logs every robot's latest records, so a Plot panel has a
    value at every observer tick and a client that connects late sees the whole swarm.
    """

    def __init__(self, context: Any, robot_ids: Iterable[int], with_chain: bool,
                 layout: Optional[ArenaLayout] = None, *, ticks_per_second: Optional[int] = None,
                 broadcast_time: Optional[Callable[[int], None]] = None) -> None:
        from foxglove.channels import SceneUpdateChannel

        self.robot_ids = tuple(sorted({int(r) for r in robot_ids}))
        if len(self.robot_ids) > MAX_ROBOTS:
            raise FoxgloveInputError(f"{len(self.robot_ids)} robots (at most {MAX_ROBOTS})")
        self.with_chain = bool(with_chain)
        self.layout = layout
        self.tps = int(ticks_per_second or (layout.ticks_per_second if layout else DEFAULT_TICKS_PER_SECOND))
        self._broadcast_time = broadcast_time
        self._lock = threading.Lock()  # the replay bridge and a ServerListener may call in from two threads
        self.states: Dict[int, Dict[str, Any]] = {}
        self.chain: Dict[int, Dict[str, Any]] = {}
        self.rejected = 0  # messages refused (bad fields)
        self._last_tiles_ns: Optional[int] = None
        self._tiles_wanted = True
        self._closed = False
        self.scene_channel = SceneUpdateChannel(SCENE_TOPIC, context=context)
        self.opinions_channel = _json_channel(OPINIONS_TOPIC, OPINIONS_SCHEMA, context)

        self.state_channels = {r: _json_channel(state_topic(r), STATE_SCHEMA, context) for r in self.robot_ids}
        self.chain_channels = ({r: _json_channel(chain_status_topic(r), CHAIN_STATUS_SCHEMA, context)
                                for r in self.robot_ids} if self.with_chain else {})

    # -- input ---------------------------------------------------------------------------
    def _refuse(self, problem: str) -> None:
        self.rejected += 1
        raise FoxgloveInputError(problem)

    def _known(self, rid: int, topic: str) -> None:
        if rid not in self.state_channels:
            self._refuse(f"{topic}: robot {rid} is not in this run")

    def on_state(self, robot_id: int, msg: Any) -> Dict[str, Any]:
        self._known(robot_id, state_topic(robot_id))
        record = self._refused_if_bad(state_record, msg, robot_id, self.tps)
        with self._lock:
            self.states[robot_id] = record
            self._log_json(self.state_channels[robot_id], record)
        return record

    def on_chain_status(self, robot_id: int, msg: Any) -> Dict[str, Any]:
        topic = chain_status_topic(robot_id)
        if not self.with_chain:
            self._refuse(f"{topic}: this run has no chains")
        self._known(robot_id, topic)
        record = self._refused_if_bad(chain_status_record, msg, robot_id, self.tps)
        with self._lock:
            self.chain[robot_id] = record
            self._log_json(self.chain_channels[robot_id], record)
        return record

    def on_poses(self, msg: Any) -> Dict[str, Any]:
        tick, poses = self._refused_if_bad(poses_from_msg, msg, self.robot_ids)
        stamp = stamp_of_tick(tick, self.tps)
        with self._lock:
            tiles_due = self.layout is not None and (
                self._tiles_wanted or stamp < self._last_tiles_ns  # a looping replay restarts
                or stamp - self._last_tiles_ns >= TILES_REFRESH_NS)
            if tiles_due:
                self._last_tiles_ns, self._tiles_wanted = stamp, False
            scene = scene_update(poses, self.states, stamp, self.layout, with_tiles=tiles_due)
            if not self._closed:
                self.scene_channel.log(sdk_scene_update(scene), log_time=stamp)
            for rid in self.robot_ids:  # the latest values again, at this observer tick
                if rid in self.states:
                    self._log_json(self.state_channels[rid], self.states[rid], stamp)
                if rid in self.chain:
                    self._log_json(self.chain_channels[rid], self.chain[rid], stamp)
            self._log_json(self.opinions_channel, opinion_counts_record(self.states, self.robot_ids, tick, self.tps),
                           stamp)
            if self._broadcast_time is not None and not self._closed:
                self._broadcast_time(stamp)
        return scene

    def want_tiles(self) -> None:
        """Send the floor with the next scene update (a client just subscribed to the scene)."""
        with self._lock:
            self._tiles_wanted = True

    def _refused_if_bad(self, convert, *args):
        try:
            return convert(*args)
        except FoxgloveInputError:
            self.rejected += 1
            raise

    def _log_json(self, channel: Any, record: Mapping[str, Any], stamp: Optional[int] = None) -> None:
        if self._closed:
            return
        when = stamp if stamp is not None else stamp_of_tick(record["tick"], self.tps)
        channel.log(_json_bytes(record), log_time=when)

    def close(self) -> None:
        """Unadvertise the run's channels (a client then drops them)."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            channels = [self.scene_channel, self.opinions_channel, *self.state_channels.values(),
                        *self.chain_channels.values()]
        for ch in channels:
            ch.close()


class FoxgloveServer:
    """The SDK's WebSocket server with a context of its own, reached on 127.0.0.1:``port``
    through a relay that refuses browser pages of other origins (:mod:`foxglove_relay`)."""

    def __init__(self, port: int = DEFAULT_PORT, name: str = "PoI Swarm") -> None:
        import foxglove
        from foxglove.websocket import Capability

        check_port(port, allow_ephemeral=True)
        self.context = foxglove.Context()
        self._view: Optional[RunView] = None
        cert, key, trust = loopback_tls()
        try:  # internal: any free port, TLS only the relay trusts
            self._server = foxglove.start_server(name=name, host=HOST, port=0, context=self.context,
                                                 capabilities=[Capability.Time],
                                                 server_listener=_scene_subscriptions(self),
                                                 tls_cert=cert, tls_key=key)
        except Exception as exc:  # noqa: BLE001 - the SDK raises RuntimeError with the OS error text
            raise FoxgloveServeError(f"--foxglove-port {port}: cannot start the Foxglove server: {exc}") from None
        try:
            self._relay = OriginRelay(HOST, int(port), f"wss://{HOST}:{self._server.port}", upstream_ssl=trust)
        except RelayError as exc:
            self._server.stop()
            raise FoxgloveServeError(f"--foxglove-port {port}: cannot serve on {HOST}:{port}: {exc}") from None
        self.port = self._relay.port

    @property
    def url(self) -> str:
        return f"ws://{HOST}:{self.port}"

    @property
    def internal_port(self) -> int:
        """The SDK's own port (TLS with a certificate only the relay trusts)."""
        return int(self._server.port)

    def new_run(self, run_id: str, robot_ids: Iterable[int], with_chain: bool,
                layout: Optional[ArenaLayout] = None, ticks_per_second: Optional[int] = None) -> RunView:
        """Channels for a new run; clients are told to drop the previous run's data."""
        self._server.clear_session(str(run_id))
        self._view = RunView(self.context, robot_ids, with_chain, layout, ticks_per_second=ticks_per_second,
                             broadcast_time=self._server.broadcast_time)
        return self._view

    def on_scene_subscribed(self) -> None:
        view = self._view
        if view is not None:
            view.want_tiles()

    def stop(self) -> None:
        self._relay.stop()
        self._server.stop()


def _scene_subscriptions(server: FoxgloveServer):
    """The SDK's ServerListener: a client subscribing to the scene gets the floor next."""
    from foxglove.websocket import ServerListener

    class SceneSubscriptions(ServerListener):
        def on_subscribe(self, client: Any, channel: Any) -> None:
            if channel.topic == SCENE_TOPIC:
                server.on_scene_subscribed()

    return SceneSubscriptions()


_servers: Dict[int, FoxgloveServer] = {}
_servers_lock = threading.Lock()


def serve(port: int = DEFAULT_PORT) -> FoxgloveServer:
    """This process's server on ``port`` (started at the first call: a sweep worker serves all
    its runs on one port, one after the other)."""
    with _servers_lock:
        if port not in _servers:
            _servers[port] = FoxgloveServer(port)
        return _servers[port]


def stop_serving(port: int) -> None:
    """Stop this process's server on ``port`` (if ``serve`` started one)."""
    with _servers_lock:
        server = _servers.pop(port, None)
    if server is not None:
        server.stop()


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------
def add_foxglove_arguments(parser: Any, what: str) -> None:
    """``--foxglove [true|false]`` / ``--no-foxglove`` and ``--foxglove-port N``."""
    add_bool_flag(parser, "--foxglove", dest="foxglove", default=False,
                  help=f"serve {what} over the Foxglove WebSocket protocol on {HOST} "
                       "(open it in Foxglove: Open connection, Foxglove WebSocket)")
    parser.add_argument("--foxglove-port", dest="foxglove_port", type=int, default=DEFAULT_PORT, metavar="PORT",
                        help=f"port of the Foxglove server (default {DEFAULT_PORT}, bound to {HOST})")


def check_port(port: Any, allow_ephemeral: bool = False) -> int:
    """A usable TCP port number, else :class:`FoxgloveServeError` naming the flag."""
    low = 0 if allow_ephemeral else 1
    if isinstance(port, bool) or not isinstance(port, int) or not low <= port <= 65535:
        raise FoxgloveServeError(f"--foxglove-port: {port!r} is not a port number ({low}..65535)")
    return port


def sweep_port(enabled: bool, port: Any, parallel_runs: int) -> Optional[int]:
    """The port a sweep serves its runs on (None without ``--foxglove``).

    One worker serves one port, so runs in parallel are refused rather than hidden."""
    if not enabled:
        return None
    port = check_port(port)
    if parallel_runs > 1:
        raise FoxgloveServeError(f"--foxglove shows one run at a time: use it with --jobs 1 "
                                 f"(this sweep would run {parallel_runs} in parallel)")
    if not port_is_free(port):
        raise FoxgloveServeError(f"--foxglove-port {port}: {HOST}:{port} is already in use")
    return port


def port_is_free(port: int) -> bool:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((HOST, port))
        except OSError:
            return False
    return True


# --------------------------------------------------------------------------------------------
# The ROS adapter
# --------------------------------------------------------------------------------------------
def make_bridge_node(view: RunView, context: Any = None, node_name: str = "foxglove_bridge",
                     close_view: bool = True):
    """An rclpy node feeding ``view`` from the run's observer topics (raw, deserialised here).

    A message that cannot be deserialised or shown is dropped with a throttled warning: the
    run goes on. Destroying the node closes the view unless ``close_view`` is false.
    """
    from rclpy.node import Node
    from rclpy.serialization import deserialize_message

    from poi_interfaces.msg import ChainStatus, Poses, RobotState

    class FoxgloveBridgeNode(Node):
        def __init__(self) -> None:
            super().__init__(node_name, **({"context": context} if context is not None else {}))
            self.view = view
            self._subs = []
            self._subscribe("/arena/poses", Poses, view.on_poses)
            for rid in view.robot_ids:
                self._subscribe(state_topic(rid), RobotState, partial(view.on_state, rid))
                if view.with_chain:
                    self._subscribe(chain_status_topic(rid), ChainStatus, partial(view.on_chain_status, rid))

        def _subscribe(self, topic: str, cls: Any, handler: Callable[[Any], Any]) -> None:
            self._subs.append(self.create_subscription(cls, topic, partial(self._on_raw, topic, cls, handler),
                                                       rclpy_qos(topic), raw=True))

        def _on_raw(self, topic: str, cls: Any, handler: Callable[[Any], Any], raw: bytes) -> None:
            try:
                try:
                    msg = deserialize_message(raw, cls)
                except Exception as exc:  # noqa: BLE001 - rclpy raises several kinds for bad CDR
                    view.rejected += 1
                    raise FoxgloveInputError(f"{topic}: cannot deserialise {len(raw)} bytes: {exc}") from None
                handler(msg)
            except FoxgloveInputError as exc:
                self.get_logger().warning(f"foxglove: dropped a message: {exc}", throttle_duration_sec=5.0)

        def destroy_node(self) -> None:
            if close_view:
                view.close()
            super().destroy_node()

    return FoxgloveBridgeNode()


@dataclass(frozen=True)
class FoxgloveObserver:
    """``--foxglove`` as a sweep observer (:mod:`experiment_manager.sweep.observers`): each run
    of this worker appears on the Foxglove server on ``port`` (started at its first run)."""

    port: int

    def __call__(self, run: Any, plan: Any, out_dir: Any,
                 extra_nodes: Optional[Callable[[Any], List[Any]]] = None):
        return sweep_extra_nodes(run, plan, self.port, extra_nodes), None


def sweep_extra_nodes(run: Any, plan: Any, port: int,
                      inner: Optional[Callable[[Any], List[Any]]] = None) -> Callable[[Any], List[Any]]:
    """``extra_nodes`` for a sweep run: ``inner``'s nodes (e.g. the recorder) plus a bridge to
    this worker's Foxglove server (started at its first run)."""
    robot_ids = [int(r["robot_id"]) for r in plan.robots]
    with_chain = bool(plan.robots) and plan.robots[0].get("approach") in BLOCKCHAIN_APPROACHES
    layout = ArenaLayout.from_arena_params(plan.arena)

    def factory(context: Any) -> List[Any]:
        nodes = list(inner(context)) if inner is not None else []
        view = serve(port).new_run(run.run_id, robot_ids, with_chain, layout)
        nodes.append(make_bridge_node(view, context=context))
        return nodes

    return factory


def replay_view_of_bag(bag: "str | Path") -> Tuple[str, List[int], bool, Optional[ArenaLayout]]:
    """(run id, robot ids, with chain, floor) of a bag: robots from its topics, the floor from
    its run configuration (None for a bag without one)."""
    bag = Path(bag)
    with bagio.open_reader(bag) as reader:
        topics = [c.topic for c in reader.connections]
        robot_ids = sorted({r for t in topics if (r := bagio.robot_of_topic(t)) is not None
                            and t == bagio.state_topic(r)})
        with_chain = any(t.endswith("/chain/status") for t in topics)
        texts: Dict[str, List[str]] = {}
        conns = [c for c in reader.connections if c.topic == bagio.CONFIG_TOPIC]
        for conn, _, raw in reader.messages(connections=conns):
            texts[bagio.CONFIG_TOPIC] = [reader.deserialize(raw, conn.msgtype).data]
            break
        try:
            config = read_config(reader, bag, texts)
        except bagio.BagError:
            return bag.name, robot_ids, with_chain, None
    arena = (config.get("plan") or {}).get("arena") or {}
    try:
        layout = ArenaLayout.from_arena_params(arena) if arena else None
    except (ValueError, TypeError):  # a config this arena version cannot build: robots only
        layout = None
    return str(config.get("run_id") or bag.name), robot_ids, with_chain, layout


@contextlib.contextmanager
def serve_replay(bag: "str | Path", port: int, context: Any,
                 log: Callable[[str], None] = lambda s: None) -> Iterator[RunView]:
    """While the block runs, serve the bag's run in Foxglove from its republished topics: a
    bridge node in ``context`` spun by a thread of its own (the replay publishes from the
    caller's thread)."""
    from rclpy.executors import SingleThreadedExecutor

    run_id, robot_ids, with_chain, layout = replay_view_of_bag(bag)
    server = FoxgloveServer(port)
    view = server.new_run(run_id, robot_ids, with_chain, layout)
    node = make_bridge_node(view, context=context, node_name="foxglove_replay_bridge")
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)

    thread = threading.Thread(target=spin, name="foxglove-bridge", daemon=True)
    thread.start()
    log(f"replay: Foxglove WebSocket on {server.url} ({len(robot_ids)} robots"
        + (", chain status" if with_chain else "") + (", no tiles: the bag has no run configuration"
                                                      if layout is None else "") + ")")
    try:
        yield view
    finally:
        stop.set()
        thread.join(timeout=5)
        executor.shutdown()
        node.destroy_node()
        server.stop()

"""Per-tick robot traces, from the thesis's ARGoS code or from one of our bags, in one form.

The calibration compares the two worlds quantity by quantity (:mod:`.metrics`), so both are
first turned into the same :class:`Trace`: for every robot, its pose at every tick and its
phase, and for every exploration and dissemination that ended, what the controller knew then.

- ARGoS: the ``TRACE`` lines of ``tools/thesis_reference`` (``build.sh`` with ``TRACE=1``,
  ``run.sh`` with ``BUILD=build_trace TRACE_DIR=...``): ``TRACE clock id x y yaw state heard
  quality opinion``, one line per robot and tick, printed by the loop functions' ``PreStep``.
  ``heard`` is the controller's ``receivedOpinions.size()``; ``opinion`` 1 is white, 2 black.
- Ours: a bag recorded with ``--set arena.observer_period_ticks=1`` (a pose every tick); the
  phases, qualities and opinions heard come from ``/epuck_<i>/state``.
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import numpy as np

__all__ = ["ARGOS_GEOMETRY", "Geometry", "RobotTrack", "Trace", "TraceError", "read_argos_trace",
           "trace_from_bag"]

WHITE, BLACK = 0, 1
EXPLORING, DISSEMINATING = 0, 1


class TraceError(ValueError):
    """A trace file or bag that cannot give a calibration trace; the message names it and why."""

    def __init__(self, source: "os.PathLike[str] | str", problem: str) -> None:
        super().__init__(f"{source}: {problem}")
        self.source = str(source)
        self.problem = problem


@dataclass(frozen=True)
class Geometry:
    """Where the walls' inner faces are (the square [lo, hi]^2), the robots' size and speed."""

    lo: float
    hi: float
    robot_radius_m: float
    comm_range_m: float
    max_speed_m_s: float
    ticks_per_second: int


# The thesis's experiment template: walls 2.5 cm thick centred at 0.0075 and 2.0075 m, so the
# inner faces are at 0.02 and 1.995 m; e-puck radius 3.5 cm; range-and-bearing range 0.22 m;
# wheels at 10 cm/s; 10 ticks a second.
ARGOS_GEOMETRY = Geometry(0.02, 1.995, 0.035, 0.22, 0.10, 10)


@dataclass
class RobotTrack:
    ticks: np.ndarray                 # every tick the pose was sampled, increasing
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    phase: np.ndarray                 # EXPLORING / DISSEMINATING at each sampled tick
    # (start tick, end tick, quality at its end, opinion during it) of each completed exploration
    explorations: List[Tuple[int, int, float, int]] = field(default_factory=list)
    # (start tick, end tick, distinct senders heard) of each completed dissemination
    disseminations: List[Tuple[int, int, int]] = field(default_factory=list)


@dataclass
class Trace:
    source: str                       # "argos" or "ours"
    name: str                         # the run (file or bag name)
    rule: str
    black_share: float
    geometry: Geometry
    tracks: Dict[int, RobotTrack]

    @property
    def duration_s(self) -> float:
        t = next(iter(self.tracks.values())).ticks
        return float(t[-1] - t[0]) / self.geometry.ticks_per_second


_ARGOS_NAME = re.compile(r"rule(?P<rule>\d)_black(?P<black>\d+)_run\d+_seed\d+")
_ARGOS_RULES = {1: "dmvd", 2: "dc", 3: "dmmd"}


def read_argos_trace(path: "os.PathLike[str] | str", *, rule: Optional[str] = None,
                     black_share: Optional[float] = None, geometry: Geometry = ARGOS_GEOMETRY) -> Trace:
    """The trace of one ARGoS run from its ``.trace`` file (rule and black share from the file
    name ``rule{R}_black{PB}_run{i}_seed{S}.trace`` unless given)."""
    p = Path(path)
    m = _ARGOS_NAME.search(p.name)
    if rule is None or black_share is None:
        if m is None:
            raise TraceError(p, "cannot tell the rule and black share: name it "
                                "rule{R}_black{PB}_run{i}_seed{S}.trace or pass them")
        rule = rule or _ARGOS_RULES.get(int(m["rule"]))
        black_share = float(m["black"]) / 100.0 if black_share is None else black_share
    if rule is None:
        raise TraceError(p, "unknown rule number in the file name (1 DMVD, 2 DC, 3 DMMD)")
    rows: Dict[int, List[Tuple[int, float, float, float, int, int, float, int]]] = {}
    try:
        with open(p, encoding="utf-8") as fh:
            for n, line in enumerate(fh, 1):
                parts = line.split()
                if not parts or parts[0] != "TRACE":
                    continue
                if len(parts) != 10:
                    raise TraceError(p, f"line {n}: expected 10 fields (TRACE clock id x y yaw state "
                                        f"heard quality opinion), got {len(parts)}")
                try:
                    tick, x, y, yaw = int(parts[1]), float(parts[3]), float(parts[4]), float(parts[5])
                    state, heard, quality, opinion = int(parts[6]), int(parts[7]), float(parts[8]), int(parts[9])
                except ValueError as exc:
                    raise TraceError(p, f"line {n}: {exc}") from None
                robot = int(re.sub(r"\D", "", parts[2]) or -1)
                if robot < 0 or state not in (0, 1) or opinion not in (1, 2) or heard < 0:
                    raise TraceError(p, f"line {n}: bad robot id, state, heard count or opinion: {line.strip()!r}")
                if not all(math.isfinite(v) for v in (x, y, yaw, quality)):
                    raise TraceError(p, f"line {n}: a pose or quality is not finite")
                rows.setdefault(robot, []).append((tick, x, y, yaw, state, heard, quality,
                                                   WHITE if opinion == 1 else BLACK))
    except OSError as exc:
        raise TraceError(p, f"cannot read: {exc.strerror}") from None
    if not rows:
        raise TraceError(p, "no TRACE lines (was it run with BUILD=build_trace?)")
    tracks = {rid: _argos_track(p, rid, r) for rid, r in sorted(rows.items())}
    return Trace("argos", p.stem, rule, float(black_share), geometry, tracks)


def _argos_track(path: Path, rid: int, rows) -> RobotTrack:
    rows.sort(key=lambda r: r[0])
    a = np.array([r[:5] for r in rows], dtype=float)
    ticks = a[:, 0].astype(np.int64)
    if np.any(np.diff(ticks) <= 0):
        raise TraceError(path, f"robot {rid}: a tick appears twice")
    track = RobotTrack(ticks, a[:, 1], a[:, 2], a[:, 3], a[:, 4].astype(np.int8))
    # episodes from the state column: the quality a dissemination starts with is the one the
    # exploration just measured; the heard count grows during a dissemination until the decision
    start, heard = int(ticks[0]), 0
    for prev, cur in zip(rows, rows[1:]):
        heard = max(heard, prev[5])
        if prev[4] == EXPLORING and cur[4] == DISSEMINATING:
            track.explorations.append((start, cur[0], cur[6], prev[7]))
            start, heard = cur[0], 0
        elif prev[4] == DISSEMINATING and cur[4] == EXPLORING:
            track.disseminations.append((start, cur[0], int(heard)))
            start, heard = cur[0], 0
    return track


def trace_from_bag(path: "os.PathLike[str] | str") -> Trace:
    """The trace of one of our runs from its bag (recorded with a pose every tick)."""
    from experiment_manager.bags import io as bagio
    from experiment_manager.bags.analyze import read_config

    bag = Path(path)
    poses: List[Tuple[int, Tuple[int, ...], np.ndarray, np.ndarray, np.ndarray]] = []
    states: Dict[int, List[Tuple[int, int, float, int, int]]] = {}
    with bagio.open_reader(bag) as reader:
        wanted = [c for c in reader.connections if c.topic == "/arena/poses" or c.topic == bagio.CONFIG_TOPIC
                  or (bagio.robot_of_topic(c.topic) is not None and c.topic.endswith("/state"))]
        texts: Dict[str, List[str]] = {}
        for conn, _stamp, raw in reader.messages(connections=wanted):
            try:
                msg = reader.deserialize(raw, conn.msgtype)
            except Exception as exc:  # noqa: BLE001 - any decode failure means a bad bag
                raise TraceError(bag, f"cannot decode a message on {conn.topic}: {exc}") from None
            if conn.topic == bagio.CONFIG_TOPIC:
                texts.setdefault(conn.topic, []).append(msg.data)
            elif conn.topic == "/arena/poses":
                poses.append((int(msg.tick), tuple(int(i) for i in msg.ids), np.asarray(msg.x, float),
                              np.asarray(msg.y, float), np.asarray(msg.theta, float)))
            else:
                if not hasattr(msg, "heard"):
                    raise TraceError(bag, "its RobotState has no 'heard' field (recorded before it was added)")
                states.setdefault(int(msg.id), []).append((int(msg.tick), int(msg.phase), float(msg.quality),
                                                           int(msg.opinion), int(msg.heard)))
        config = read_config(reader, bag, texts)
    arena = config.get("plan", {}).get("arena", {})
    period = int(arena.get("observer_period_ticks", 10))
    if period != 1:
        raise TraceError(bag, f"poses every {period} ticks: record calibration runs with "
                              "--set arena.observer_period_ticks=1")
    if not poses:
        raise TraceError(bag, "no /arena/poses messages")
    size = float(arena.get("arena_size_m", 2.0))
    geometry = Geometry(0.0, size, float(arena.get("robot_radius_m", 0.035)), float(arena.get("comm_range", 0.5)),
                        float(arena.get("max_speed", 0.16)), int(arena.get("ticks_per_second", 10)))
    # the arena publishes the last tick's poses once more when the run ends: keep one per tick
    poses = sorted({p[0]: p for p in poses}.values(), key=lambda p: p[0])
    ids = poses[0][1]
    if any(p[1] != ids for p in poses):
        raise TraceError(bag, "the robots listed in /arena/poses change during the run")
    ticks = np.array([p[0] for p in poses], dtype=np.int64)
    xs, ys, ths = (np.stack([p[k] for p in poses]) for k in (2, 3, 4))
    rule = str(config.get("run", {}).get("rule", ""))
    black = float(arena.get("black_share", float("nan")))
    tracks = {}
    for col, rid in enumerate(ids):
        track = RobotTrack(ticks, xs[:, col], ys[:, col], ths[:, col], np.zeros(len(ticks), np.int8))
        _episodes_from_states(track, states.get(rid, []))
        tracks[rid] = track
    return Trace("ours", bag.name, rule, black, geometry, tracks)


def _episodes_from_states(track: RobotTrack, states) -> None:
    """Phases per tick and the completed episodes from a robot's state messages (published on
    change: a dissemination's first message carries the quality its exploration measured, the
    next exploration's first carries the senders heard in that dissemination)."""
    states = sorted(states, key=lambda s: s[0])
    phase, start = EXPLORING, int(track.ticks[0])
    for tick, ph, quality, op, heard in states:
        if ph == phase:
            continue
        if phase == EXPLORING:  # the opinion only changes at a decision: op is the explored one
            track.explorations.append((start, tick, quality, op))
        else:
            track.disseminations.append((start, tick, max(int(heard), 0)))
        track.phase[track.ticks >= tick] = ph
        phase, start = ph, tick

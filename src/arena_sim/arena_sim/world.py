"""The facade the arena node drives: one call sequence per tick, deterministic by design.

Per tick k the node does::

    due = world.due_robots()                 # sorted ids
    for rid in due: publish(world.observation(rid))
    ... wait for one Command per due robot ...
    for rid in sorted(answers): world.apply(rid, answers[rid])
    world.step_tick()                        # k -> k + 1

Nothing here depends on the order of ``apply`` calls: wheel commands and leases are per
robot, and the radio orders deliveries by sender id and send order, not by call order.
All randomness comes from named streams of ``config.seed``; nothing reads the wall clock.

Ground samples: one per robot per tick, taken at the end of every physics step (and once
at tick 0). An observation returns the samples since the robot's previous observation, so
a robot stepped every tick always gets exactly one sample (equal to ``ground``) and a robot
that slept from tick a to tick b gets ``b - a`` samples, each tick counted exactly once.

Repeats: a command may hand over packets to send again while the robot sleeps (``repeat``
at ``repeat_from_tick``, every ``repeat_period_ticks``, before ``repeat_until_tick``), as an
e-puck's range-and-bearing board keeps sending what it was last given. They go out at those
ticks exactly as if the robot had sent them (same send-time positions, each a copy stamped
with its tick); the schedule is part of the lease: it ends when the robot is next due.

Radio filters: a command may say which packets the robot will read at all (stamped at or
after ``radio_from_tick``, of ``radio_kinds``); the others stay in its inbox, bounded as
ever, and are dropped unread at its next observation, and they do not wake it.

Peer links (``config.peer_model == "geth"``, :mod:`.peer_links`): chain packets (kinds
``LINK_KINDS``) go over the sender's geth links instead of the radio, delivered at the next
tick whatever the range; a robot's ``KIND_PEER_STATE`` packets set its side of the
controller and are never broadcast; a link that comes up puts a ``KIND_PEER_UP`` packet into
both ends' inboxes. With ``radio`` (the default) none of this exists and every packet is radio.

Resumes: a robot turning away from an obstacle until its front is clear may say what it
would answer at that clear -- drive ``resume_left/right`` (its walk) and sleep on -- if it
comes before ``resume_before_tick`` (its walk's next change). The world then switches its
wheels at that tick, before physics, exactly as the robot's answer would have, keeps it
asleep (see :mod:`.scheduler`), and its next observation says ``resumed``.
"""
from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Optional

import numpy as np

from .config import ArenaConfig
from .errors import CommandError, UnknownRobotError
from .peer_links import KIND_PEER_STATE, KIND_PEER_UP, LINK_KINDS, LinkPacket, PeerLinks, decode_peer_state
from .physics import Arena, Pose
from .radio import RadioMedium, RadioStats
from .scheduler import WakeScheduler
from .tiles import TileMap


@dataclass(frozen=True)
class Observation:
    """Everything a robot senses at ``tick``."""
    tick: int
    robot_id: int
    ground: int                       # WHITE / BLACK under the centre now
    ground_white_ticks: int           # samples since the previous observation
    ground_black_ticks: int
    proximity: tuple[float, ...]      # ps0..ps7 in [0, 1]
    radio: tuple[Any, ...]            # packets received since the previous observation
    resumed: bool = False             # the world resumed it from a turn since then


@dataclass(frozen=True)
class Command:
    """A robot's answer to its observation."""
    left: float = 0.0                 # wheel speeds, m/s (clamped to max_speed_m_s)
    right: float = 0.0
    outbox: tuple[Any, ...] = field(default=())   # packets to broadcast this tick
    sleep_until_tick: Optional[int] = None        # None: step me next tick
    wake_on_radio: bool = False
    wake_on_proximity: float = 0.0                # (0, 1]; 0 disables
    wake_proximity_mask: int = 0                  # sensors that count (bit i = ps_i); 0 = all
    wake_when_clear: bool = False                 # reversed: due once none of them reaches it
    repeat: tuple[Any, ...] = field(default=())   # packets to send again while asleep, at
    repeat_from_tick: int = 0                     #   from, from + period, ... < until
    repeat_period_ticks: int = 0
    repeat_until_tick: int = 0
    resume_before_tick: int = 0                   # with wake_when_clear: resume at a clear
    resume_left: float = 0.0                      #   before this tick, driving these
    resume_right: float = 0.0                     #   (0 = wake me at the clear)
    radio_from_tick: int = 0                      # hand over only packets stamped >= this
    radio_kinds: tuple[int, ...] = ()             #   and of these kinds (empty = all)

    def __post_init__(self) -> None:
        object.__setattr__(self, "outbox", tuple(self.outbox))  # lists are accepted
        object.__setattr__(self, "repeat", tuple(self.repeat))
        object.__setattr__(self, "radio_kinds", tuple(self.radio_kinds))


#: what one answer may hand over for repeating (a range-and-bearing board holds one message;
#: a robot that wants more on the air pays for it with its own steps)
MAX_REPEAT_PACKETS = 8


@dataclass
class _Repeat:
    packets: tuple[Any, ...]
    next_tick: int
    period: int
    until: int


@dataclass(frozen=True)
class _RadioFilter:
    """What a robot wants handed over: packets stamped at or after ``from_tick``, of ``kinds``
    (None: any kind). The rest stays in the inbox (bounded as ever) and is dropped unread at
    its next observation: a receiver's own filter, like the opinions it would ignore."""
    from_tick: int
    kinds: Optional[frozenset]

    def passes(self, packet: Any) -> bool:
        return getattr(packet, "stamp_tick", 0) >= self.from_tick and (
            self.kinds is None or getattr(packet, "kind", None) in self.kinds)


def _checked_radio_filter(robot_id: int, command: Command) -> Optional[_RadioFilter]:
    start, kinds = command.radio_from_tick, command.radio_kinds
    if isinstance(start, bool) or not isinstance(start, int) or start < 0:
        raise CommandError(f"robot {robot_id!r}: radio_from_tick={start!r} is not an int >= 0")
    if len(kinds) > 256 or any(isinstance(k, bool) or not isinstance(k, int) or not 0 <= k <= 255
                               for k in kinds):
        raise CommandError(f"robot {robot_id!r}: radio_kinds must be at most 256 ints in 0..255")
    if not start and not kinds:
        return None
    return _RadioFilter(start, frozenset(kinds) if kinds else None)


class _Mail:
    """``has_radio`` for the scheduler, computed only for the robots it asks about (those
    woken by radio), through their radio filters."""

    def __init__(self, world: "World") -> None:
        self._world = world

    def get(self, robot_id: int, default: bool = False) -> bool:
        return self._world.has_mail(robot_id)


def restamped(packet: Any, tick: int) -> Any:
    """A copy of ``packet`` with ``stamp_tick = tick`` (dataclasses, or any object with a
    settable ``stamp_tick``, e.g. a ROS message)."""
    if dataclasses.is_dataclass(packet):
        return dataclasses.replace(packet, stamp_tick=tick)
    clone = copy.copy(packet)
    clone.stamp_tick = tick
    return clone


@dataclass(frozen=True)
class WorldSnapshot:
    """Plotting / logging view of the world."""
    tick: int
    time_s: float
    poses: dict[int, Pose]
    tiles: np.ndarray                 # grid[iy, ix], read-only
    arena_size_m: float
    tile_size_m: float
    robot_radius_m: float


class World:
    def __init__(self, config: ArenaConfig,
                 initial_poses: Optional[Mapping[int, Pose]] = None, packet_factory=None) -> None:
        """``packet_factory(sender, kind, payload, stamp_tick)`` makes the packets the world
        itself hands over (peer-link notices): the node's message type; by default
        :class:`.peer_links.LinkPacket`."""
        self.config = config
        self.links: Optional[PeerLinks] = PeerLinks.from_config(config) if config.peer_model == "geth" else None
        self._make_packet = LinkPacket if packet_factory is None else packet_factory
        self.tiles = TileMap.from_config(config)
        self.arena = Arena(config, self.tiles, initial_poses)
        self.radio = RadioMedium.from_config(config, buffered=True)
        self.scheduler = WakeScheduler(self.arena.robot_ids)
        self._tick = 0
        self._observed: dict[int, Observation] = {}
        self._answered: set[int] = set()
        self._due: Optional[list[int]] = None
        self._repeats: dict[int, _Repeat] = {}
        self._resume_wheels: dict[int, tuple[float, float]] = {}
        self._radio_filters: dict[int, _RadioFilter] = {}
        self._resumed: set[int] = set()
        self._sent_by_kind: dict[Any, int] = {}
        self.radio.set_positions_array(0, self.arena.positions())
        self.scheduler.record_grounds(self.arena.grounds())   # the tick-0 sample

    @property
    def robot_ids(self) -> tuple[int, ...]:
        return self.arena.robot_ids

    @property
    def tick(self) -> int:
        return self._tick

    @property
    def time_s(self) -> float:
        return self._tick / self.config.ticks_per_second

    def due_robots(self) -> list[int]:
        """Sorted ids to step at the current tick (stable within a tick)."""
        if self._due is None:
            self._due = self.scheduler.due(self._tick, _Mail(self), self.arena.any_proximity_at_least)
            for rid in self._due:  # a repeat is part of the lease: consumed when due
                self._repeats.pop(rid, None)
                self._resume_wheels.pop(rid, None)
            for rid in self.scheduler.resumed:  # its answer at this clear, given in advance
                self.arena.set_wheels(rid, *self._resume_wheels.pop(rid))
                self._resumed.add(rid)
        return list(self._due)

    def observation(self, robot_id: int) -> Observation:
        """What the robot senses now. Consumes its ground counts and inbox, so a second
        call in the same tick returns the same object rather than an empty one."""
        obs = self._observed.get(robot_id)
        if obs is not None:
            return obs
        if robot_id not in self.scheduler.robot_ids:
            raise UnknownRobotError(robot_id)
        white, black = self.scheduler.take_ground_counts(robot_id)
        obs = Observation(
            tick=self._tick, robot_id=robot_id, ground=self.arena.ground(robot_id),
            ground_white_ticks=white, ground_black_ticks=black,
            proximity=self.arena.proximity(robot_id),
            radio=self._handed_over(robot_id, self.radio.take_inbox(robot_id)),
            resumed=robot_id in self._resumed)
        self._resumed.discard(robot_id)
        self._observed[robot_id] = obs
        return obs

    def _handed_over(self, robot_id: int, packets: list) -> tuple:
        """The inbox as the robot's radio filter lets it through (all of it without one)."""
        f = self._radio_filters.get(robot_id)
        return tuple(packets) if f is None else tuple(p for p in packets if f.passes(p))

    def has_mail(self, robot_id: int) -> bool:
        """A packet waits for the robot that its radio filter lets through."""
        if not self.radio.inbox_size(robot_id):
            return False
        f = self._radio_filters.get(robot_id)
        return f is None or any(f.passes(p) for p in self.radio.peek_inbox(robot_id))

    def apply(self, robot_id: int, command: Command) -> None:
        """Apply a robot's answer to this tick's observation (at most once per tick)."""
        if robot_id not in self._observed:
            raise CommandError(f"robot {robot_id!r}: command at tick {self._tick} without "
                               f"an observation at this tick")
        if robot_id in self._answered:
            raise CommandError(f"robot {robot_id!r}: second command at tick {self._tick}")
        if not isinstance(command, Command):
            raise CommandError(f"robot {robot_id!r}: expected Command, got "
                               f"{type(command).__name__}")
        # Validate everything before changing anything, so a bad answer has no effect.
        for name in ("left", "right", "resume_left", "resume_right"):
            value = getattr(command, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise CommandError(f"robot {robot_id!r}: {name}={value!r} is not finite")
        for packet in command.outbox:
            if getattr(packet, "sender", None) != robot_id:
                raise CommandError(f"robot {robot_id!r}: outbox packet with sender "
                                   f"{getattr(packet, 'sender', None)!r}")
        repeat = self._checked_repeat(robot_id, command)
        peer_states = self._checked_peer_states(robot_id, command)
        radio_filter = _checked_radio_filter(robot_id, command)
        try:
            lease_args = (command.sleep_until_tick, command.wake_on_radio,
                          command.wake_on_proximity, command.wake_proximity_mask,
                          command.wake_when_clear, command.resume_before_tick)
            self.scheduler.set_lease(robot_id, self._tick, *lease_args)
        except ValueError as exc:
            raise CommandError(f"robot {robot_id!r}: {exc}") from exc
        self.arena.set_wheels(robot_id, command.left, command.right)
        for state in peer_states:
            self.links.set_state(robot_id, state)
        for packet in command.outbox:
            if peer_states and getattr(packet, "kind", None) == KIND_PEER_STATE:
                continue  # to the world, not the air
            self._send(robot_id, packet)
        if repeat is None:
            self._repeats.pop(robot_id, None)
        else:
            self._repeats[robot_id] = repeat
        if command.resume_before_tick:
            self._resume_wheels[robot_id] = (command.resume_left, command.resume_right)
        else:
            self._resume_wheels.pop(robot_id, None)
        if radio_filter is None:
            self._radio_filters.pop(robot_id, None)
        else:
            self._radio_filters[robot_id] = radio_filter
        self._answered.add(robot_id)

    def _checked_peer_states(self, robot_id: int, command: Command) -> list:
        """The robot's peer-state packets of this answer (geth peer model only; in order)."""
        if self.links is None:
            return []
        if any(getattr(p, "kind", None) == KIND_PEER_UP for p in command.outbox + command.repeat):
            raise CommandError(f"robot {robot_id!r}: peer-link notices come from the world, not from a robot")
        if any(getattr(p, "kind", None) == KIND_PEER_STATE for p in command.repeat):
            raise CommandError(f"robot {robot_id!r}: a peer-state packet cannot be repeated")
        return [decode_peer_state(robot_id, p.payload) for p in command.outbox
                if getattr(p, "kind", None) == KIND_PEER_STATE]

    def _checked_repeat(self, robot_id: int, command: Command) -> Optional[_Repeat]:
        if not command.repeat:
            return None
        if len(command.repeat) > MAX_REPEAT_PACKETS:
            raise CommandError(f"robot {robot_id!r}: {len(command.repeat)} packets to repeat, "
                               f"at most {MAX_REPEAT_PACKETS}")
        for packet in command.repeat:
            if getattr(packet, "sender", None) != robot_id:
                raise CommandError(f"robot {robot_id!r}: repeat packet with sender "
                                   f"{getattr(packet, 'sender', None)!r}")
        start, period, until = (command.repeat_from_tick, command.repeat_period_ticks,
                                command.repeat_until_tick)
        for name, value in (("repeat_from_tick", start), ("repeat_period_ticks", period),
                            ("repeat_until_tick", until)):
            if isinstance(value, bool) or not isinstance(value, int):
                raise CommandError(f"robot {robot_id!r}: {name}={value!r} is not an int")
        if period < 1 or start <= self._tick:
            raise CommandError(f"robot {robot_id!r}: repeat from tick {start} every {period} "
                               f"ticks: needs a period >= 1 and a first tick after {self._tick}")
        return _Repeat(tuple(command.repeat), start, period, until)

    def _send_repeats(self) -> None:
        """This tick's repeats of the sleeping robots, before physics moves them."""
        tick = self._tick
        for rid in sorted(self._repeats):
            r = self._repeats[rid]
            if r.next_tick >= r.until:
                del self._repeats[rid]
            elif r.next_tick == tick:
                for packet in r.packets:
                    self._send(rid, restamped(packet, tick))
                r.next_tick += r.period

    def _send(self, robot_id: int, packet: Any) -> None:
        kind = getattr(packet, "kind", None)
        if self.links is not None and kind in LINK_KINDS:
            self.links.send(robot_id, packet)
        else:
            self.radio.send(self._tick, robot_id, packet)
        self._sent_by_kind[kind] = self._sent_by_kind.get(kind, 0) + 1

    def take_sent_by_kind(self) -> dict[Any, int]:
        """Packets sent since the last call (answers and repeats), by ``packet.kind``; then reset."""
        out, self._sent_by_kind = self._sent_by_kind, {}
        return out

    def pending_answers(self) -> list[int]:
        """Due robots that have not answered this tick yet (what the node waits for)."""
        return [rid for rid in self.due_robots() if rid not in self._answered]

    def step_tick(self) -> None:
        """Advance physics by one tick, sample the ground, deliver last tick's radio.

        Unanswered due robots keep their previous wheels and (their lease having been
        consumed) are due again next tick."""
        self.due_robots()  # consumes the leases (and repeats) of the robots due now
        self._send_repeats()
        if self.links is not None:  # the controllers' UpdateNeighbors of this tick, positions of this tick
            self.links.update_neighbours(self._tick, self.radio.neighbours)
        self.arena.step()
        self._tick += 1
        self.scheduler.record_grounds(self.arena.grounds())
        self.radio.set_positions_array(self._tick, self.arena.positions())
        self.radio.deliver(self._tick)
        if self.links is not None:
            self._step_links()
        self._observed.clear()
        self._answered.clear()
        self._due = None

    def _step_links(self) -> None:
        """Last tick's link traffic into the inboxes, then the peer calls due now; a link that
        came up tells both ends (geth's handshake: they exchange heads and pending transactions)."""
        for rid, packets in self.links.deliver().items():
            self.radio.post(rid, packets)
        for a, b in self.links.complete_calls(self._tick):
            self.radio.post(a, [self._make_packet(b, KIND_PEER_UP, b"", self._tick)])
            self.radio.post(b, [self._make_packet(a, KIND_PEER_UP, b"", self._tick)])

    def radio_stats(self) -> RadioStats:
        return self.radio.stats

    def snapshot(self) -> WorldSnapshot:
        return WorldSnapshot(tick=self._tick, time_s=self.time_s, poses=self.arena.poses(),
                             tiles=self.tiles.grid, arena_size_m=self.tiles.arena_size_m,
                             tile_size_m=self.tiles.tile_size_m,
                             robot_radius_m=self.config.robot_radius_m)

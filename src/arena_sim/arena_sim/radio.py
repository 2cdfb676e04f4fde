"""Range-filtered, lossy broadcast radio with ground-truth positions.

Timing contract (chosen so that delivery never depends on message arrival order):
a packet sent at tick k is delivered at tick k+1 to exactly the robots other than the
sender whose centres were within ``comm_range`` of the sender's centre **at tick k**, the
time of sending. Using send-time positions means the recipients are fixed the moment the
robot speaks, as with a real radio, and the physics step in between cannot change them.

Loss: each (receiver, packet) delivery is dropped with probability ``loss_prob``. The
draws come from one seeded stream in a fixed order: by receiver id, then sender id, then
the sender's send order; the order in which ``send`` was called across senders is
irrelevant.

Buffering (for the event-driven scheduler): delivered packets are appended to the
receiver's inbox and stay there until ``take_inbox``; a robot that sleeps for many ticks
therefore still gets every packet, in (delivery tick, sender id, send order) order. Inboxes
are bounded by ``max_inbox``; on overflow the oldest packets go and are counted.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Hashable, Mapping, Optional, Sequence

import numpy as np

from .config import ArenaConfig
from .errors import RadioError, UnknownRobotError
from .rng import stream_rng


def _pairs_within(ids: Sequence[int], xy: np.ndarray, comm_range: float) -> list[list[int]]:
    """For each index, the sorted indices (self excluded) within range (<=, centre to
    centre). ``ids`` must be sorted so index order equals id order."""
    n = len(ids)
    out: list[list[int]] = [[] for _ in range(n)]
    if n < 2:
        return out
    # dx*dx + dy*dy, the same expression (and so the same rounding) as the per-sender
    # Python loop in deliver(): neighbours() and actual delivery never disagree.
    dx = xy[:, 0][:, None] - xy[:, 0][None, :]
    dy = xy[:, 1][:, None] - xy[:, 1][None, :]
    d2 = dx * dx + dy * dy
    np.fill_diagonal(d2, np.inf)
    for a, b in zip(*np.nonzero(d2 <= comm_range * comm_range)):  # row-major: sorted
        out[a].append(int(b))
    return out


def within_range(positions: Mapping[int, tuple[float, float]],
                 comm_range: float) -> dict[int, list[int]]:
    """Every id -> sorted ids of the *other* robots within ``comm_range`` (centre distance
    <= range)."""
    if not (isinstance(comm_range, (int, float)) and comm_range > 0):
        raise RadioError(f"comm_range={comm_range!r}: must be > 0")
    ids = sorted(positions)
    xy = np.array([positions[i][:2] for i in ids], dtype=np.float64).reshape(len(ids), 2)
    return {ids[a]: [ids[b] for b in row]
            for a, row in enumerate(_pairs_within(ids, xy, float(comm_range)))}


def packet_size(packet: Any) -> int:
    """Bytes of ``packet.payload`` if it has a sized payload, else 0."""
    payload = getattr(packet, "payload", None)
    try:
        return len(payload) if payload is not None else 0
    except TypeError:
        return 0


@dataclass(frozen=True)
class RadioStats:
    sent: int = 0             # packets handed to send()
    unheard: int = 0          # sent packets that had no receiver in range
    delivered: int = 0        # (receiver, packet) deliveries that survived loss
    dropped: int = 0          # (receiver, packet) deliveries lost to radio_loss_prob
    inbox_dropped: int = 0    # delivered packets evicted from a full inbox
    bytes_sent: int = 0
    bytes_delivered: int = 0


@dataclass
class _Batch:
    """Everything sent during one tick, with the positions of that tick."""
    xy: np.ndarray
    packets: dict[int, list[Any]] = field(default_factory=dict)  # sender -> send order
    sizes: dict[int, list[int]] = field(default_factory=dict)    # bytes, same order


class RadioMedium:
    """Broadcast medium for robots with ids ``robot_ids`` (sorted ints)."""

    def __init__(self, robot_ids: Sequence[int], comm_range_m: float, loss_prob: float = 0.0,
                 seed: int = 0, max_inbox: int = 256, buffered: bool = True) -> None:
        ids = tuple(robot_ids)
        if list(ids) != sorted(set(ids)):
            raise RadioError(f"robot_ids must be sorted and unique, got {ids!r}")
        if not (isinstance(comm_range_m, (int, float)) and math.isfinite(comm_range_m)
                and comm_range_m > 0):
            raise RadioError(f"comm_range_m={comm_range_m!r}: must be a finite number > 0")
        if not (isinstance(loss_prob, (int, float)) and 0.0 <= loss_prob <= 1.0):
            raise RadioError(f"loss_prob={loss_prob!r}: must be within [0, 1]")
        if isinstance(max_inbox, bool) or not isinstance(max_inbox, int) or max_inbox < 1:
            raise RadioError(f"max_inbox={max_inbox!r}: must be an int >= 1")
        self._ids = ids
        self._index = {rid: i for i, rid in enumerate(ids)}
        self._range = float(comm_range_m)
        self._loss = float(loss_prob)
        self._rng = stream_rng(seed, "radio-loss")
        self._max_inbox = max_inbox
        self._buffered = buffered
        self._inbox: list[deque] = [deque() for _ in ids]
        self._pos_tick: Optional[int] = None
        self._xy: Optional[np.ndarray] = None
        self._neigh: Optional[list[list[int]]] = None
        self._pending: dict[int, _Batch] = {}
        self._delivered_through = -1 << 62   # highest tick passed to deliver()
        self._stats = dict.fromkeys(RadioStats.__dataclass_fields__, 0)

    @classmethod
    def from_config(cls, config: ArenaConfig, buffered: bool = True) -> "RadioMedium":
        return cls(range(config.robot_count), config.comm_range_m, config.radio_loss_prob,
                   config.seed, config.max_inbox, buffered)

    def _idx(self, robot_id: Hashable) -> int:
        try:
            return self._index[robot_id]  # type: ignore[index]
        except (KeyError, TypeError):
            raise UnknownRobotError(robot_id) from None

    # -- positions ----------------------------------------------------------------------
    def set_positions(self, tick: int, positions: Mapping[int, tuple[float, float]]) -> None:
        """Ground-truth centres at ``tick`` (must cover every robot)."""
        if sorted(positions) != list(self._ids):
            raise RadioError(f"positions must cover robots {list(self._ids)}")
        xy = np.array([positions[i][:2] for i in self._ids], dtype=np.float64)
        self.set_positions_array(tick, xy.reshape(len(self._ids), 2))

    def set_positions_array(self, tick: int, xy: np.ndarray) -> None:
        """Same as ``set_positions`` with an (N, 2) array in robot-id order; the array is
        kept as the tick's snapshot, so the caller must not mutate it afterwards."""
        if xy.shape != (len(self._ids), 2):
            raise RadioError(f"positions array shape {xy.shape} != ({len(self._ids)}, 2)")
        if self._pos_tick is not None and tick < self._pos_tick:
            raise RadioError(f"positions for tick {tick} after tick {self._pos_tick}")
        self._pos_tick, self._xy, self._neigh = tick, xy, None

    def _neighbour_rows(self) -> list[list[int]]:
        if self._xy is None:
            raise RadioError("no positions set yet")
        if self._neigh is None:  # lazily: a silent tick costs nothing
            self._neigh = _pairs_within(self._ids, self._xy, self._range)
        return self._neigh

    def neighbours(self, robot_id: int) -> list[int]:
        """Sorted ids of the other robots in range at the latest positions."""
        i = self._idx(robot_id)
        return [self._ids[j] for j in self._neighbour_rows()[i]]

    # -- traffic ------------------------------------------------------------------------
    def send(self, tick: int, sender_id: int, packet: Any) -> None:
        """Broadcast ``packet`` (opaque; ``packet.sender`` must equal ``sender_id``) at
        ``tick``; it is delivered by ``deliver(tick + 1)``."""
        i = self._idx(sender_id)
        if getattr(packet, "sender", None) != sender_id:
            # The medium knows who transmits; a forged identity belongs in the payload
            # (where signatures are checked), not in the physical layer.
            raise RadioError(f"packet.sender={getattr(packet, 'sender', None)!r} sent by "
                             f"robot {sender_id!r}")
        if tick != self._pos_tick:
            raise RadioError(f"send at tick {tick} but positions are for tick "
                             f"{self._pos_tick}")
        if tick < self._delivered_through:
            raise RadioError(f"send at tick {tick} after delivery of tick "
                             f"{self._delivered_through}")
        batch = self._pending.get(tick)
        if batch is None:
            batch = self._pending[tick] = _Batch(self._xy)  # type: ignore[arg-type]
        size = packet_size(packet)
        if i in batch.packets:
            batch.packets[i].append(packet)
            batch.sizes[i].append(size)
        else:
            batch.packets[i] = [packet]
            batch.sizes[i] = [size]
        self._stats["sent"] += 1
        self._stats["bytes_sent"] += size

    def _receivers(self, xy: np.ndarray, senders: list[int]) -> list[list[int]]:
        """For each sender index, the ascending indices of the other robots in range."""
        r2 = self._range * self._range
        if len(senders) <= 5:
            # Few senders: a plain loop beats numpy's per-call overhead.
            pts = xy.tolist()
            out = []
            for s in senders:
                sx, sy = pts[s]
                row = []
                for r, (x, y) in enumerate(pts):
                    dx, dy = x - sx, y - sy
                    if dx * dx + dy * dy <= r2 and r != s:
                        row.append(r)
                out.append(row)
            return out
        # Same expression as above (and as _pairs_within), hence the same rounding.
        dx = xy[:, 0][None, :] - xy[senders, 0][:, None]
        dy = xy[:, 1][None, :] - xy[senders, 1][:, None]
        mask = dx * dx + dy * dy <= r2
        mask[np.arange(len(senders)), senders] = False
        out: list[list[int]] = [[] for _ in senders]
        rows, cols = np.nonzero(mask)          # row-major: ascending receivers per row
        for a, b in zip(rows.tolist(), cols.tolist()):
            out[a].append(b)
        return out

    def deliver(self, tick: int) -> dict[int, list[Any]]:
        """Deliver everything sent before ``tick``; returns receiver id -> new packets in
        (send tick, sender id, send order) order, only for receivers that got something.
        In buffered mode the packets are also appended to the inboxes."""
        if tick < self._delivered_through:
            raise RadioError(f"deliver({tick}) after deliver({self._delivered_through})")
        self._delivered_through = tick
        due = sorted(t for t in self._pending if t < tick)
        if not due:
            return {}
        out: dict[int, list[Any]] = {}
        stats = self._stats
        ids, loss = self._ids, self._loss
        for send_tick in due:
            batch = self._pending.pop(send_tick)
            senders = sorted(batch.packets)
            # receiver index -> the senders it hears, ascending (senders visited in order)
            heard_by: dict[int, list[int]] = {}
            for s, receivers in zip(senders, self._receivers(batch.xy, senders)):
                if not receivers:
                    stats["unheard"] += len(batch.packets[s])
                for r in receivers:
                    if r in heard_by:
                        heard_by[r].append(s)
                    else:
                        heard_by[r] = [s]
            if not heard_by:
                continue
            packets, sizes = batch.packets, batch.sizes
            order = sorted(heard_by)
            if loss > 0.0:
                # One draw per (receiver, packet) by receiver id, sender id, send order.
                n_draws = sum(len(packets[s]) for r in order for s in heard_by[r])
                keep = (self._rng.random(n_draws) >= loss).tolist()
            at = 0
            for r in order:
                rid = ids[r]
                box = out.get(rid)
                if box is None:
                    box = out[rid] = []
                for s in heard_by[r]:
                    if loss > 0.0:
                        n = len(packets[s])
                        flags = keep[at:at + n]
                        at += n
                        for p, size, k in zip(packets[s], sizes[s], flags):
                            if k:
                                box.append(p)
                                stats["delivered"] += 1
                                stats["bytes_delivered"] += size
                            else:
                                stats["dropped"] += 1
                    else:
                        box.extend(packets[s])
                        stats["delivered"] += len(packets[s])
                        stats["bytes_delivered"] += sum(sizes[s])
                if not box:
                    del out[rid]
        if len(due) > 1:
            out = dict(sorted(out.items()))
        if self._buffered:
            for rid, pkts in out.items():
                self._fill(self._inbox[self._index[rid]], pkts)
        return out

    # -- inboxes ------------------------------------------------------------------------
    def _box(self, robot_id: int) -> deque:
        if not self._buffered:
            raise RadioError("unbuffered medium has no inboxes")
        return self._inbox[self._idx(robot_id)]

    def _fill(self, box: deque, packets: Sequence[Any]) -> None:
        """Append to an inbox, bounded: the oldest go, counted in ``inbox_dropped``."""
        box.extend(packets)
        over = len(box) - self._max_inbox
        if over > 0:
            for _ in range(over):
                box.popleft()
            self._stats["inbox_dropped"] += over

    def post(self, robot_id: int, packets: Sequence[Any]) -> None:
        """Put packets that came another way (a peer link) into the robot's inbox, after what
        the radio delivered; bounded as ever."""
        self._fill(self._box(robot_id), packets)

    def take_inbox(self, robot_id: int) -> list[Any]:
        """Return and clear the robot's buffered packets, oldest first."""
        box = self._box(robot_id)
        packets = list(box)
        box.clear()
        return packets

    def peek_inbox(self, robot_id: int) -> tuple[Any, ...]:
        """The robot's buffered packets, oldest first, left in place."""
        return tuple(self._box(robot_id))

    def inbox_size(self, robot_id: int) -> int:
        return len(self._box(robot_id))

    def robots_with_mail(self) -> list[int]:
        """Sorted ids whose inbox is not empty."""
        if not self._buffered:
            raise RadioError("unbuffered medium has no inboxes")
        return [rid for rid, box in zip(self._ids, self._inbox) if box]

    @property
    def stats(self) -> RadioStats:
        return RadioStats(**self._stats)

    @property
    def robot_ids(self) -> tuple[int, ...]:
        return self._ids

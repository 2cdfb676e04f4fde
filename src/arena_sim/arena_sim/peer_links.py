"""The chain network as the thesis's robots had it: geth peers linked over IP (pure, no rclpy).

In the thesis's published controller (PoI-Research/blockchain-swarm-robotics,
``controllers/epuck_environment_classification/epuck_environment_classification.cpp``), the
blockchain traffic never goes over the range-and-bearing board; it goes between geth
processes (started ``--nodiscover --maxpeers 130``), linked as the controller says:

* ``ConnectAndListen()`` runs at every tick of the last 30 ticks of dissemination and while
  the robot waits for its decision (``remainingDiffusingTime < 30``). It takes the senders of
  the range-and-bearing packets of that tick, except those showing 5 (exploring robots set
  their board to 5,5,5,5), and calls ``UpdateNeighbors`` with them; it starts mining.
* ``UpdateNeighbors(new)`` removes the peers not in ``new`` and adds those not yet peers, each
  with a background ``geth attach`` process (``admin.addPeer`` / ``admin.removePeer``,
  ``use_background_geth_calls`` true in ``scripts/start_experiment.sh``), so a change takes
  effect late: :data:`DEFAULT_LAG_S`.
* Entering exploration calls ``UpdateNeighbors`` with the empty set (every peer removed)
  and stops mining.

A devp2p link is one connection for both ends: it is up while either end holds the other
as a peer. Once up it carries blocks and transactions whatever the distance, without
loss; a new link exchanges heads and pending transactions (the eth handshake and geth's
``syncTransactions``): the world tells both ends with a :data:`KIND_PEER_UP` packet, and
their gossip syncs from there (bounded requests, checked like radio traffic).

Robots tell the world their side of the controller with a :data:`KIND_PEER_STATE` packet
in their outbox (never broadcast): off (exploring), or on -- their board shows an opinion,
so listeners hear them -- and listening from a given tick on. Everything here is
deterministic and bounded: pending peer changes are at most one per robot pair and tick,
packets per sender and tick at most :data:`MAX_LINK_PACKETS_PER_TICK`.
"""
from __future__ import annotations

import math
import struct
from collections import deque
from dataclasses import dataclass
from typing import Any, Callable, Deque, Dict, List, Sequence, Set, Tuple

from .errors import ArenaConfigError, CommandError

#: chain packet kinds (poi_chain.gossip KIND_TX, KIND_BLOCK, KIND_GET_BLOCKS, KIND_BLOCKS):
#: with the geth peer model they travel over peer links, never over the radio
LINK_KINDS = frozenset({2, 3, 4, 5})
#: robot -> world, never broadcast: ``>BQ`` on (0/1), listening from this tick
KIND_PEER_STATE = 6
#: world -> robot: a link to ``sender`` came up at ``stamp_tick`` (empty payload)
KIND_PEER_UP = 7
PEER_MODELS = ("radio", "geth")
#: unheard: the published code (every tick of the window, peers = the robots heard at that
#: tick); explore: peers added in the window are kept until the robot explores
PEER_DROPS = ("unheard", "explore")
#: a background ``geth attach`` (process start, IPC connect, the console's JavaScript, then
#: geth's dial and handshakes) while ARGoS ran in real time next to ~10 geth processes a node:
#: the published code gives no figure; about a second is our estimate (a key, to vary)
DEFAULT_LAG_S = 1.0
#: a sender's packets per tick on its links (its gossip sends at most 4 a step): a flood
#: beyond this is dropped and counted, the receivers' inboxes are bounded as ever
MAX_LINK_PACKETS_PER_TICK = 64

_STATE = struct.Struct(">BQ")


@dataclass(frozen=True)
class LinkPacket:
    """A packet the world makes (:data:`KIND_PEER_UP`) when no factory is given."""

    sender: int
    kind: int
    payload: bytes
    stamp_tick: int


@dataclass(frozen=True)
class PeerState:
    on: bool = False  # my board shows an opinion: listeners hear me
    listen_from_tick: int = 0  # with ``on``: I add the robots I hear from this tick on


def decode_peer_state(robot_id: int, payload: Any) -> PeerState:
    """A robot's :data:`KIND_PEER_STATE` payload, or :class:`CommandError` naming what is wrong."""
    try:
        data = bytes(payload)
    except (TypeError, ValueError):
        raise CommandError(f"robot {robot_id!r}: peer-state payload is not bytes") from None
    if len(data) != _STATE.size:
        raise CommandError(f"robot {robot_id!r}: peer-state payload of {len(data)} bytes, expected {_STATE.size}")
    on, listen_from = _STATE.unpack(data)
    if on not in (0, 1) or (not on and listen_from):
        raise CommandError(f"robot {robot_id!r}: peer state on={on}, listen_from_tick={listen_from}: "
                           "on must be 0 or 1, and an off robot listens from tick 0")
    return PeerState(bool(on), int(listen_from))


@dataclass
class LinkStats:
    adds: int = 0  # addPeer calls (one per robot and newly heard robot)
    removes: int = 0  # removePeer calls
    links_up: int = 0
    links_down: int = 0
    sent: int = 0  # packets handed to the links
    delivered: int = 0  # (receiver, packet) deliveries
    unlinked: int = 0  # packets sent by a robot with no link up
    flood_dropped: int = 0  # beyond MAX_LINK_PACKETS_PER_TICK


class PeerLinks:
    """Which geth links exist among ``robot_ids``, when they come up and go, and what they carry."""

    def __init__(self, robot_ids: Sequence[int], lag_ticks: int, drop: str = "unheard",
                 max_packets_per_tick: int = MAX_LINK_PACKETS_PER_TICK) -> None:
        if isinstance(lag_ticks, bool) or not isinstance(lag_ticks, int) or lag_ticks < 0:
            raise ArenaConfigError("peer_link_lag_ticks", lag_ticks, "must be an int >= 0")
        if drop not in PEER_DROPS:
            raise ArenaConfigError("peer_drop", drop, f"must be one of {', '.join(PEER_DROPS)}")
        self._ids = tuple(robot_ids)
        self.lag_ticks = lag_ticks
        self.drop = drop
        self.max_packets_per_tick = int(max_packets_per_tick)
        self._state: Dict[int, PeerState] = {rid: PeerState() for rid in self._ids}
        self._wanted: Dict[int, Set[int]] = {rid: set() for rid in self._ids}  # the controller's `neighbors`
        self._holds: Dict[int, Set[int]] = {rid: set() for rid in self._ids}  # geth's peers, once a call is done
        self._held_by: Dict[int, Set[int]] = {rid: set() for rid in self._ids}  # _holds inverted: peers() per send
        #: (due tick, robot, peer, add) in call order; the lag is one constant, so due ticks never decrease
        self._calls: Deque[Tuple[int, int, int, bool]] = deque()
        self._outgoing: Dict[int, List[Tuple[int, Any]]] = {}  # receiver -> (sender, packet), this tick
        self._sent_this_tick: Dict[int, int] = {}
        self.stats = LinkStats()

    @classmethod
    def from_config(cls, config) -> "PeerLinks":
        lag = int(math.ceil(config.peer_link_lag_s * config.ticks_per_second - 1e-9))
        return cls(range(config.robot_count), lag, config.peer_drop)

    # -- the controller's side ---------------------------------------------------------
    def set_state(self, robot_id: int, state: PeerState) -> None:
        self._state[robot_id] = state

    def state(self, robot_id: int) -> PeerState:
        return self._state[robot_id]

    def _listening(self, robot_id: int, tick: int) -> bool:
        s = self._state[robot_id]
        return s.on and tick >= s.listen_from_tick

    def update_neighbours(self, tick: int, in_range: Callable[[int], Sequence[int]]) -> None:
        """Every robot's ``UpdateNeighbors`` of this tick: listeners with the robots in range
        (``in_range(robot)``, sorted ids) whose board shows an opinion, exploring robots with
        none; each change a call that completes ``lag_ticks`` later."""
        for rid in self._ids:
            state = self._state[rid]
            if not state.on:
                new: Set[int] = set()
            elif tick >= state.listen_from_tick:
                heard = {peer for peer in in_range(rid) if peer != rid and self._state[peer].on}
                new = heard | self._wanted[rid] if self.drop == "explore" else heard
            else:
                continue  # disseminating before the window: no UpdateNeighbors call
            old = self._wanted[rid]
            if new == old:
                continue
            due = tick + self.lag_ticks
            for peer in sorted(old - new):
                self._calls.append((due, rid, peer, False))
                self.stats.removes += 1
            for peer in sorted(new - old):
                self._calls.append((due, rid, peer, True))
                self.stats.adds += 1
            self._wanted[rid] = new

    def complete_calls(self, tick: int) -> List[Tuple[int, int]]:
        """Finish the peer calls due by ``tick``; the links that came up, as sorted pairs (a < b)."""
        touched: Dict[Tuple[int, int], bool] = {}
        while self._calls and self._calls[0][0] <= tick:
            _, rid, peer, add = self._calls.popleft()
            pair = (min(rid, peer), max(rid, peer))
            if pair not in touched:
                touched[pair] = self.is_linked(*pair)
            if add:
                self._holds[rid].add(peer)
                self._held_by[peer].add(rid)
            else:
                self._holds[rid].discard(peer)
                self._held_by[peer].discard(rid)
        up = []
        for pair in sorted(touched):
            now = self.is_linked(*pair)
            if now and not touched[pair]:
                up.append(pair)
                self.stats.links_up += 1
            elif touched[pair] and not now:
                self.stats.links_down += 1
        return up

    def pending_calls(self) -> int:
        return len(self._calls)

    # -- the links ---------------------------------------------------------------------
    def is_linked(self, a: int, b: int) -> bool:
        return b in self._holds[a] or a in self._holds[b]

    def peers(self, robot_id: int) -> List[int]:
        """Sorted ids of the robots linked with ``robot_id`` now."""
        return sorted(self._holds[robot_id] | self._held_by[robot_id])

    def send(self, robot_id: int, packet: Any) -> None:
        """Carry ``packet`` to every robot linked with ``robot_id`` now (delivered by :meth:`deliver`)."""
        count = self._sent_this_tick.get(robot_id, 0)
        if count >= self.max_packets_per_tick:
            self.stats.flood_dropped += 1
            return
        self._sent_this_tick[robot_id] = count + 1
        self.stats.sent += 1
        peers = self.peers(robot_id)
        if not peers:
            self.stats.unlinked += 1
        for peer in peers:
            self._outgoing.setdefault(peer, []).append((robot_id, packet))

    def deliver(self) -> Dict[int, List[Any]]:
        """What was sent since the last call: receiver -> packets in (sender id, send order)."""
        out = {}
        for rid in sorted(self._outgoing):
            items = self._outgoing[rid]
            items.sort(key=lambda item: item[0])  # stable: send order within a sender
            out[rid] = [packet for _, packet in items]
            self.stats.delivered += len(items)
        self._outgoing = {}
        self._sent_this_tick = {}
        return out


__all__ = [
    "DEFAULT_LAG_S", "KIND_PEER_STATE", "KIND_PEER_UP", "LINK_KINDS", "LinkPacket", "LinkStats",
    "MAX_LINK_PACKETS_PER_TICK", "PEER_DROPS", "PEER_MODELS", "PeerLinks", "PeerState", "decode_peer_state",
]

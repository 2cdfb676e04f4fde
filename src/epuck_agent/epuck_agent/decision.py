"""Decision backends: how a robot turns what it heard into a new opinion.

:class:`epuck_agent.behaviour.Agent` runs the exploration/dissemination cycle and the
opinion broadcasts itself; everything rule-specific goes through a
:class:`DecisionBackend`.  :class:`ClassicalBackend` applies the classical rules
(:mod:`epuck_agent.rules`) to the opinion packets received over the radio; a blockchain
backend (votes as transactions, opinion from a contract) implements the same protocol.

Which opinions count as "heard" (ClassicalBackend)
--------------------------------------------------
An opinion packet counts for the decision taken at the end of a dissemination period
``[start, end)`` iff its ``stamp_tick`` (the tick it was *sent*, not delivered) lies in
``[listen_start, end]``, where ``listen_start = start`` unless ``listen_last_s > 0``
(Strobel listens only in the last 3 s: ``listen_start = max(start, end - 3 s)``).
Using the send stamp makes the result independent of when the arena hands buffered
packets over, i.e. of how often the agent is stepped.

Packets are de-duplicated per sender, keeping the sender's latest (highest stamp) one,
so one chatty neighbour counts once.  Strobel's controller (from Valentini's code) also
de-duplicates per sender -- ``receivedOpinions`` skips a sender already saved, i.e. it
keeps the *first* packet; keeping the latest is more up to date and only changes the
recency order used by ``heard_window`` -- and the thesis (8.4.3.1) credits this
de-duplication for the classical approach's better exit probability.

``heard_window`` then limits how many senders count:

- ``0``: every distinct sender heard in the window (Valentini et al. 2016 -- "the
  opinions of the neighbours received during dissemination").
- ``N > 0`` (default ``2``): only the ``N`` senders heard most recently (latest stamp
  first; senders tied on the stamp are ordered by a shuffle of the ``rule`` stream, not
  by id, so low or high ids are not favoured).  Strobel's classical controller uses the
  last ``num_pack_saved = 2`` opinions received (prior-art notes), and the thesis'
  benchmark runs that controller with ``useClassicalApproach`` for its "Classical"
  approach (thesis appendix, backend of the benchmarking tool; 8.4.1), so ``2`` is the
  default that reproduces the results this project compares against.  Note that with
  ``N = 1`` DMMD can never change an opinion (own + one heard: agree or tie).

Two switches reproduce the thesis's code (``--profile thesis-code``):

- ``heard_keep = "first"``: the sender's *first* packet in the window counts (its
  ``receivedOpinions`` skips a sender already saved), so ``heard_window`` then takes the
  senders first heard most recently -- its ``receivedOpinions[size - 1 - j]``.  Default
  ``"latest"``: the sender's most recent packet.
- ``dmmd_overflow = "keep"``: DMMD keeps the own opinion when more than ``heard_window``
  senders were heard (its ``MajorityRule`` only counts when at most ``num_pack_saved``
  opinions were received, and silently does nothing otherwise).  Default ``"window"``: the
  majority over the window.

If nothing counts, :meth:`ClassicalBackend.decide` returns ``None`` and the robot keeps
its opinion.  Malformed opinion payloads are dropped and counted in ``malformed``;
packets of other kinds (chain traffic) and the robot's own packets are ignored.
"""
from __future__ import annotations

import random
from dataclasses import dataclass
from typing import Dict, List, Optional, Protocol, Tuple, runtime_checkable

from . import rules
from .command import OutPacket
from .config import DMMD_OVERFLOW, HEARD_KEEP, RULES, AgentConfig
from .messages import KIND_OPINION, MalformedPacket, decode_opinion

EXPLORATION = 0
DISSEMINATION = 1


class _Pending:
    """``decide`` returns :data:`PENDING` while its answer is not available yet."""

    def __repr__(self) -> str:
        return "PENDING"


#: A chain backend's decision is a transaction: until it is mined the robot waits in
#: dissemination (it keeps walking and mining, votes and broadcasts stop) and the agent
#: calls ``decide`` again at every later step.
PENDING = _Pending()


@dataclass(frozen=True)
class AgentState:
    """Snapshot of the agent handed to the backend (and to the node).

    ``quality`` is the quality of the last completed exploration (0.0 before the first
    one ends) -- the value the robot reports; ``phase_end_tick`` is the tick at which the
    current phase ends; ``listen_start_tick`` is the first send tick that counts for the
    current dissemination (``None`` while exploring).
    """

    robot_id: int
    rule: str
    tick: int
    opinion: int
    quality: float
    phase: int
    byzantine: bool
    byzantine_style: int
    phase_start_tick: int
    phase_end_tick: int
    listen_start_tick: Optional[int]
    awaiting_decision: bool = False

    @property
    def public(self) -> tuple:
        """The fields the node publishes: (opinion, quality, phase, byzantine)."""
        return (self.opinion, self.quality, self.phase, self.byzantine)


@runtime_checkable
class DecisionBackend(Protocol):
    """What :class:`~epuck_agent.behaviour.Agent` needs from a decision backend.

    Call order within one step at tick ``k``: ``on_step`` (with the state before any
    phase change at ``k``), then, if exploration ends at ``k``, ``on_dissemination_start``,
    or, if dissemination ends at ``k``, ``decide``; finally ``wants_every_tick`` and
    ``wake_on_radio`` (with the state after the step) to schedule the next step.
    Returned packets are appended to the step's outbox in that order.

    ``decide`` answers 0/1 (adopt), ``None`` (keep the opinion) or :data:`PENDING`: the
    decision is under way (a rule transaction not mined yet); the agent stays in
    dissemination, stops broadcasting and calls ``decide`` again at its next step
    (``AgentState.awaiting_decision`` is then True).

    Optional extra: ``uses_opinion_beacons`` (default True): False stops the agent's radio
    opinion beacons (a chain backend votes on chain instead).

    Optional extra: ``idle_steps_are_no_ops`` (default True): the backend's ``on_step``
    changes nothing when the agent itself has nothing to do, so the agent asks to be woken
    by its front sensors only (what its obstacle avoidance reads); False keeps all eight.

    Optional extra: ``next_wake_tick(agent_state) -> int | None``, the next tick the
    backend needs a step at (cheaper than ``wants_every_tick`` for e.g. a vote every 5
    ticks); the agent uses it when present.

    Optional extra: ``radio_filter(agent_state) -> (from_tick, kinds)``: the only packets
    ``on_step`` can use in this state -- stamped at or after ``from_tick``, of ``kinds``
    (empty: any); the agent asks the arena to hand over only those.

    Optional extra: ``on_exploration_start(agent_state, tick) -> packets``, called when a
    decision ends dissemination (after ``decide``), with the state of the new exploration.
    """

    def on_dissemination_start(self, agent_state: AgentState, tick: int) -> List[OutPacket]: ...

    def on_step(self, obs, agent_state: AgentState) -> List[OutPacket]: ...

    def decide(self, agent_state: AgentState, tick: int, rng: random.Random) -> Optional[int]: ...

    def wants_every_tick(self, agent_state: AgentState) -> bool: ...

    def wake_on_radio(self, agent_state: AgentState) -> bool: ...


@dataclass(frozen=True)
class HeardOpinion:
    sender: int
    opinion: int
    quality: float
    stamp_tick: int


class ClassicalBackend:
    """Valentini's DMMD / DMVD / DC over the radio opinions (see module docstring)."""

    #: the rules this backend applies, and the radio packets it reads (a subclass for another task
    #: changes the three: epuck_agent.estimation.EstimateBackend)
    rules: Tuple[str, ...] = RULES
    packet_kind: int = KIND_OPINION

    def __init__(self, rule: str, heard_window: int = 2, heard_keep: str = "latest",
                 dmmd_overflow: str = "window"):
        if rule not in self.rules:
            raise ValueError(f"unknown rule {rule!r}; expected one of {self.rules}")
        if isinstance(heard_window, bool) or not isinstance(heard_window, int) or heard_window < 0:
            raise ValueError(f"heard_window must be an int >= 0, got {heard_window!r}")
        if heard_keep not in HEARD_KEEP:
            raise ValueError(f"heard_keep must be one of {HEARD_KEEP}, got {heard_keep!r}")
        if dmmd_overflow not in DMMD_OVERFLOW:
            raise ValueError(f"dmmd_overflow must be one of {DMMD_OVERFLOW}, got {dmmd_overflow!r}")
        self.rule = rule
        self.heard_window = heard_window
        self._keep_first = heard_keep == "first"
        self._dmmd_keeps_on_overflow = dmmd_overflow == "keep"
        self.malformed = 0
        self.last_heard: List[HeardOpinion] = []
        # distinct senders in the last decision's window before heard_window trims them: the
        # thesis code's receivedOpinions.size(), an observable for the calibration against ARGoS
        self.senders_heard = 0
        # sender -> ((stamp, seq), HeardOpinion): the packet that counts (heard_keep)
        self._by_sender: Dict[int, tuple] = {}
        self._seq = 0

    @classmethod
    def from_config(cls, config: AgentConfig) -> "ClassicalBackend":
        return cls(config.rule, config.heard_window, config.heard_keep, config.dmmd_overflow)

    # ------------------------------------------------------------------ protocol
    @staticmethod
    def _earliest(agent_state: AgentState) -> int:
        if agent_state.phase == DISSEMINATION:
            return agent_state.listen_start_tick
        return agent_state.phase_end_tick  # only packets sent from the next dissemination on can ever count

    def radio_filter(self, agent_state: AgentState) -> Tuple[int, Tuple[int, ...]]:
        """Opinions stamped from the earliest tick that can count: nothing else is read."""
        return self._earliest(agent_state), (self.packet_kind,)

    def on_step(self, obs, agent_state: AgentState) -> List[OutPacket]:
        earliest = self._earliest(agent_state)
        for pkt in obs.radio:
            # what radio_filter lets through, checked here too (the filter is a saving, not a rule)
            if pkt.kind != self.packet_kind or pkt.sender == agent_state.robot_id or pkt.stamp_tick < earliest:
                continue
            try:
                heard = self._heard_from(pkt)
            except MalformedPacket:  # counted among the packets that could have counted
                self.malformed += 1
                continue
            self._seq += 1
            key = (pkt.stamp_tick, self._seq)
            old = self._by_sender.get(pkt.sender)
            # by send stamp, not arrival, so late hand-overs change nothing (a sender sends once a tick)
            if old is None or (key < old[0] if self._keep_first else key > old[0]):
                self._by_sender[pkt.sender] = (key, heard)
        return []

    @staticmethod
    def _heard_from(pkt) -> HeardOpinion:
        """What one packet of :attr:`packet_kind` says (raises MalformedPacket)."""
        msg = decode_opinion(pkt.payload)
        return HeardOpinion(pkt.sender, msg.opinion, msg.quality, pkt.stamp_tick)

    def on_dissemination_start(self, agent_state: AgentState, tick: int) -> List[OutPacket]:
        start = agent_state.listen_start_tick
        self._by_sender = {s: v for s, v in self._by_sender.items() if v[1].stamp_tick >= start}
        return []

    def _in_window(self, agent_state: AgentState, tick: int) -> List[HeardOpinion]:
        """Every sender's counted packet sent in the listening window, sorted by sender."""
        lo = agent_state.listen_start_tick
        if lo is None:
            return []
        return [v[1] for _s, v in sorted(self._by_sender.items()) if lo <= v[1].stamp_tick <= tick]

    def _windowed(self, cands: List[HeardOpinion], rng: random.Random) -> List[HeardOpinion]:
        n = self.heard_window
        if n and len(cands) > n:
            cands = list(cands)
            rng.shuffle(cands)
            cands.sort(key=lambda h: -h.stamp_tick)
            cands = sorted(cands[:n], key=lambda h: h.sender)
        return cands

    def heard(self, agent_state: AgentState, tick: int, rng: random.Random) -> List[HeardOpinion]:
        """The opinions that count for a decision at ``tick``, sorted by sender."""
        return self._windowed(self._in_window(agent_state, tick), rng)

    def decide(self, agent_state: AgentState, tick: int, rng: random.Random) -> Optional[int]:
        everyone = self._in_window(agent_state, tick)
        heard = self._windowed(everyone, rng)
        self.last_heard = heard
        self.senders_heard = len(everyone)
        self._by_sender.clear()
        if not heard:
            return None
        if self.rule == "dmmd":
            if self._dmmd_keeps_on_overflow and self.heard_window and len(everyone) > self.heard_window:
                return None
            return rules.dmmd(agent_state.opinion, [h.opinion for h in heard])
        if self.rule == "dmvd":
            return rules.dmvd(agent_state.opinion, [h.opinion for h in heard], rng)
        return rules.dc(agent_state.opinion, agent_state.quality,
                        [(h.opinion, h.quality) for h in heard], rng)

    def wants_every_tick(self, agent_state: AgentState) -> bool:
        return False

    def wake_on_radio(self, agent_state: AgentState) -> bool:
        return False


__all__ = [
    "EXPLORATION", "DISSEMINATION", "PENDING", "AgentState", "DecisionBackend", "HeardOpinion",
    "ClassicalBackend",
]

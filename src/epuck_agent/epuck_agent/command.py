"""What the agent returns each time it is stepped."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Tuple


@dataclass(frozen=True)
class OutPacket:
    """A radio packet to broadcast to the neighbours in range.

    ``kind`` is one of the ``KIND_*`` constants of :mod:`epuck_agent.messages`.
    """

    kind: int
    payload: bytes


@dataclass(frozen=True)
class Command:
    """The agent's reply to one observation.

    - ``left``/``right``: wheel speeds in m/s, held by the arena until the next step.
    - ``outbox``: packets sent at this tick (in this order).
    - ``sleep_until_tick``: the agent need not be stepped before this tick (always > the
      observed tick) unless one of the wake conditions below holds.
    - ``wake_on_radio``: step the agent at any tick at which a packet is delivered to it;
      when False the arena buffers the packets and hands them over at the next step.
    - ``wake_on_proximity``: step the agent at any tick at which ``max(proximity)`` is
      ``>=`` this value; 0 disables.
    - ``wake_proximity_sensors``: the sensor indices (0..7) whose readings count for
      ``wake_on_proximity``; empty = all eight.
    - ``wake_when_clear``: the proximity condition reversed -- step the agent at the first
      tick at which none of those readings is ``>= wake_on_proximity``.
    - ``repeat``: packets the arena sends for the agent, as if it had, at ticks
      ``repeat_from_tick``, ``+ repeat_period_ticks``, ... before ``repeat_until_tick``, while
      it sleeps (the schedule ends at its next step, whose command says what goes on).
    - ``resume_before_tick`` (with ``wake_when_clear``; 0 = off): what the agent would answer
      at a clear before this tick, given in advance -- the arena does not step it then but
      switches its wheels to ``resume_left``/``resume_right`` and keeps it asleep, woken as by
      ``wake_on_proximity`` (no longer reversed), at ``sleep_until_tick`` or at this tick;
      its next observation has ``resumed`` set.
    - ``radio_from_tick`` / ``radio_kinds``: hand over at the next step only the packets
      stamped at or after that tick (0 = all) and of those kinds (empty = all); the agent
      would drop the others unread (its backend's ``radio_filter``).
    """

    left: float
    right: float
    outbox: List[OutPacket] = field(default_factory=list)
    sleep_until_tick: int = 0
    wake_on_radio: bool = False
    wake_on_proximity: float = 0.0
    wake_proximity_sensors: Tuple[int, ...] = ()
    wake_when_clear: bool = False
    repeat: Tuple[OutPacket, ...] = ()
    repeat_from_tick: int = 0
    repeat_period_ticks: int = 0
    repeat_until_tick: int = 0
    resume_before_tick: int = 0
    resume_left: float = 0.0
    resume_right: float = 0.0
    radio_from_tick: int = 0
    radio_kinds: Tuple[int, ...] = ()


__all__ = ["OutPacket", "Command"]

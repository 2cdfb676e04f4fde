"""Plain observation types.

The agent only reads attributes (duck typing), so the node may pass its own message
objects; these dataclasses are what tests and pure-Python worlds use.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Sequence


@dataclass(frozen=True)
class RadioPacket:
    """A packet delivered to the robot: who sent it, what it is, and at which tick it was sent."""

    sender: int
    kind: int
    payload: bytes
    stamp_tick: int


@dataclass(frozen=True)
class Observation:
    """Everything the robot senses when it is stepped at ``tick``.

    ``ground_white_ticks``/``ground_black_ticks`` count the ticks spent on each colour
    since the previous step of this agent, including ``tick`` itself.  ``radio`` holds
    every packet delivered since the previous step, in a deterministic order.  ``resumed``:
    the arena resumed the agent from a turn (its command's ``resume_*``) since its previous step.
    """

    tick: int
    robot_id: int
    ground: int
    ground_white_ticks: int
    ground_black_ticks: int
    proximity: Sequence[float] = (0.0,) * 8
    radio: List[RadioPacket] = field(default_factory=list)
    resumed: bool = False


__all__ = ["RadioPacket", "Observation"]

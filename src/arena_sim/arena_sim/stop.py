"""When a run ends: the arena's stop condition (ARGoS's IsExperimentFinished).

A run ends when the robots the stop rule counts show one opinion (consensus) or when the
simulated time limit is reached. Pure logic, tested without ROS.

Stop rules (``arena.stop_rule``):

* ``honest`` (the default): every live non-Byzantine robot agrees — Strobel et al.'s
  sub-swarm consensus; the Byzantine robots never change their minds, so counting them
  would make a run with one always-black robot and an all-white swarm never end.
* ``all``: every live robot agrees, Byzantine ones included (the thesis's ARGoS code).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Mapping, Optional

from .colours import BLACK, WHITE
from .errors import ArenaConfigError

STOP_RULES = ("honest", "all")


@dataclass(frozen=True)
class StopVerdict:
    tick: int
    consensus: bool
    opinion: int  # the shared opinion when consensus, else the majority shown (ties: white)
    reason: str  # 'consensus' | 'max_time'
    white: int  # live robots the stop rule counts (non-Byzantine for "honest") showing white
    black: int


@dataclass(frozen=True)
class StopCondition:
    stop_on_consensus: bool = True
    max_ticks: int = 0  # 0 = no limit
    rule: str = "honest"  # one of STOP_RULES

    def __post_init__(self) -> None:
        if self.rule not in STOP_RULES:
            raise ArenaConfigError("stop_rule", self.rule, f"expected one of {', '.join(STOP_RULES)}")

    def check(
        self,
        tick: int,
        opinions: Mapping[int, int],
        byzantine: Mapping[int, bool],
        alive: Iterable[int],
    ) -> Optional[StopVerdict]:
        counted = [opinions[r] for r in sorted(alive)
                   if r in opinions and (self.rule == "all" or not byzantine.get(r, False))]
        white = sum(1 for o in counted if o == WHITE)
        black = len(counted) - white
        if self.stop_on_consensus and counted and (white == 0 or black == 0):
            return StopVerdict(tick, True, WHITE if black == 0 else BLACK, "consensus", white, black)
        if self.max_ticks and tick >= self.max_ticks:
            return StopVerdict(tick, False, BLACK if black > white else WHITE, "max_time", white, black)
        return None

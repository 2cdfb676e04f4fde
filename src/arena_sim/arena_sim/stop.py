"""When a run ends: the arena's stop condition (ARGoS's IsExperimentFinished).

A run ends when every live non-Byzantine robot shows one opinion (consensus) or when the
simulated time limit is reached. Pure logic, tested without ROS.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Mapping, Optional

WHITE, BLACK = 0, 1


@dataclass(frozen=True)
class StopVerdict:
    tick: int
    consensus: bool
    opinion: int  # the shared opinion when consensus, else the majority shown (ties: white)
    reason: str  # 'consensus' | 'max_time'
    white: int  # live non-Byzantine robots showing white
    black: int


@dataclass(frozen=True)
class StopCondition:
    stop_on_consensus: bool = True
    max_ticks: int = 0  # 0 = no limit

    def check(
        self,
        tick: int,
        opinions: Mapping[int, int],
        byzantine: Mapping[int, bool],
        alive: Iterable[int],
    ) -> Optional[StopVerdict]:
        honest = [opinions[r] for r in sorted(alive) if r in opinions and not byzantine.get(r, False)]
        white = sum(1 for o in honest if o == WHITE)
        black = len(honest) - white
        if self.stop_on_consensus and honest and (white == 0 or black == 0):
            return StopVerdict(tick, True, WHITE if black == 0 else BLACK, "consensus", white, black)
        if self.max_ticks and tick >= self.max_ticks:
            return StopVerdict(tick, False, BLACK if black > white else WHITE, "max_time", white, black)
        return None

"""Exploration quality estimator (thesis 2.3.5, equation 2.1: p_i = t_i / t).

The quality of opinion i is the share of exploration ticks the robot spent on colour i.
The arena reports, at each step, how many ticks the robot spent on white and on black
since its previous step (including the current tick), so the estimate is exact however
rarely the agent is stepped.  Strobel's controller starts its tick counter at 1, which
biases the estimate low; this one does not.
"""
from __future__ import annotations


def estimate_quality(opinion: int, white_ticks: int, black_ticks: int) -> float:
    """Share of the sampled ticks on the colour of ``opinion``; 0.0 with no samples."""
    if opinion not in (0, 1) or isinstance(opinion, bool):
        raise ValueError(f"opinion must be 0 or 1, got {opinion!r}")
    if white_ticks < 0 or black_ticks < 0:
        raise ValueError(f"tick counts must be >= 0, got {white_ticks}, {black_ticks}")
    total = white_ticks + black_ticks
    if total == 0:
        return 0.0
    return (black_ticks if opinion == 1 else white_ticks) / total


class QualityEstimator:
    """Accumulates ground-colour ticks over one exploration period."""

    __slots__ = ("white_ticks", "black_ticks")

    def __init__(self) -> None:
        self.white_ticks = 0
        self.black_ticks = 0

    def reset(self) -> None:
        self.white_ticks = 0
        self.black_ticks = 0

    def add(self, white_ticks: int, black_ticks: int) -> None:
        if white_ticks < 0 or black_ticks < 0:
            raise ValueError(f"tick counts must be >= 0, got {white_ticks}, {black_ticks}")
        self.white_ticks += int(white_ticks)
        self.black_ticks += int(black_ticks)

    @property
    def total_ticks(self) -> int:
        return self.white_ticks + self.black_ticks

    def quality(self, opinion: int) -> float:
        return estimate_quality(opinion, self.white_ticks, self.black_ticks)


__all__ = ["estimate_quality", "QualityEstimator"]

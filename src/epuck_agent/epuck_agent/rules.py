"""The three classical decision rules of Valentini et al. (2016) (thesis 2.3.5.1-2.3.5.3).

Pure functions.  Opinions are 0 (white) / 1 (black); ``heard`` is the already-selected
set of neighbour opinions (see :mod:`epuck_agent.decision` for which ones count), one
entry per sender.  Random choices take an explicit ``random.Random`` and draw nothing
when nothing was heard.

- :func:`dmmd` -- majority of ``heard`` plus the robot's own opinion; a tie keeps the
  own opinion (Strobel's ``FindMaxOpinionReceived``: "if there is a tie the robot keeps
  its own opinion").  With nothing heard the own opinion is the whole majority.
- :func:`dmvd` -- adopt the opinion of one neighbour drawn uniformly from ``heard``
  (``heard[rng.randrange(len(heard))]``); nothing heard keeps the own opinion.
- :func:`dc` -- draw one neighbour uniformly from ``heard_with_quality``; adopt its
  opinion iff its quality is *strictly* greater than the own quality (equal quality
  keeps the own opinion, as in Strobel's ``DirectComparison``).  Nothing heard keeps own.
"""
from __future__ import annotations

import random
from typing import Sequence, Tuple


def _check_opinion(value, what: str) -> None:
    if isinstance(value, bool) or value not in (0, 1):
        raise ValueError(f"{what} must be 0 or 1, got {value!r}")


def dmmd(own: int, heard: Sequence[int]) -> int:
    """Majority of ``heard`` + ``own``; tie keeps ``own``."""
    _check_opinion(own, "own opinion")
    black = 1 if own == 1 else 0
    for h in heard:
        _check_opinion(h, "heard opinion")
        black += h
    white = len(heard) + 1 - black
    if black > white:
        return 1
    if white > black:
        return 0
    return own


def dmvd(own: int, heard: Sequence[int], rng: random.Random) -> int:
    """A uniformly random one of ``heard``; ``own`` if nothing was heard."""
    _check_opinion(own, "own opinion")
    for h in heard:
        _check_opinion(h, "heard opinion")
    if not heard:
        return own
    return heard[rng.randrange(len(heard))]


def dc(own: int, own_quality: float, heard_with_quality: Sequence[Tuple[int, float]],
       rng: random.Random) -> int:
    """Compare with one uniformly random heard (opinion, quality); adopt it iff its quality
    is strictly higher than ``own_quality``."""
    _check_opinion(own, "own opinion")
    for h, _q in heard_with_quality:
        _check_opinion(h, "heard opinion")
    if not heard_with_quality:
        return own
    opinion, quality = heard_with_quality[rng.randrange(len(heard_with_quality))]
    return opinion if quality > own_quality else own


__all__ = ["dmmd", "dmvd", "dc"]

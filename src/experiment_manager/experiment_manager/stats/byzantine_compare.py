"""Each blockchain approach against the classical swarm in the same Byzantine setting.

Strobel et al. (2018) report that the blockchain swarm keeps deciding correctly where the
classical one fails from about 4 Byzantine robots of 20. Whether a sweep reproduces that is
a comparison of two exit probabilities per setting (rule, Byzantine style, number of
Byzantine robots, difficulty, swarm size), with the runs behind each: this module pairs every
blockchain setting with the classical one and tests the difference with Fisher's exact test
(two-sided, ``scipy.stats.fisher_exact``), the test that stays valid for the 5-10 runs a cell
of such a sweep holds. ``p`` is per setting, not corrected for the many settings compared.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from typing import Dict, List, Sequence, Tuple

from scipy.stats import fisher_exact

from experiment_manager.stats.summary import SettingSummary

__all__ = ["VersusClassical", "versus_classical", "versus_table", "write_versus_csv", "VERSUS_CSV_COLUMNS",
           "SIGNIFICANCE"]

#: the level at which the table marks a difference
SIGNIFICANCE = 0.05

VERSUS_CSV_COLUMNS = ("approach", "rule", "byzantine_style", "robots", "difficulty", "byzantine",
                      "classical_correct", "classical_runs", "correct", "runs", "exit_difference", "p_fisher")


@dataclass(frozen=True)
class VersusClassical:
    approach: str
    rule: str
    byzantine_style: int
    robots: int
    difficulty: float
    byzantine: int
    classical_correct: int
    classical_runs: int
    correct: int
    runs: int
    p_fisher: float

    @property
    def exit_difference(self) -> float:
        """The approach's exit probability minus the classical swarm's."""
        return self.correct / self.runs - self.classical_correct / self.classical_runs

    @property
    def verdict(self) -> str:
        if self.p_fisher >= SIGNIFICANCE:
            return "no difference shown"
        return "better" if self.exit_difference > 0 else "worse"


def versus_classical(summaries: Sequence[SettingSummary]) -> List[VersusClassical]:
    """One comparison per blockchain setting with Byzantine robots that has a classical twin.

    The settings with 0 Byzantine robots have no style; they are compared once, under style 0."""
    classical: Dict[Tuple, SettingSummary] = {}
    for s in summaries:
        if s.approach == "classical" and s.runs:
            classical[(s.rule, s.byzantine_style if s.byzantine else 0, s.robots, s.difficulty, s.byzantine)] = s
    out = []
    for s in summaries:
        if s.approach == "classical" or not s.runs:
            continue
        style = s.byzantine_style if s.byzantine else 0
        twin = classical.get((s.rule, style, s.robots, s.difficulty, s.byzantine))
        if twin is None:
            continue
        table = [[s.successes, s.runs - s.successes], [twin.successes, twin.runs - twin.successes]]
        _, p = fisher_exact(table, alternative="two-sided")
        out.append(VersusClassical(s.approach, s.rule, style, s.robots, s.difficulty, s.byzantine,
                                   twin.successes, twin.runs, s.successes, s.runs, float(min(1.0, p))))
    return sorted(out, key=lambda v: (v.robots, v.difficulty, v.byzantine_style, v.rule, v.approach, v.byzantine))


def versus_table(comparisons: Sequence[VersusClassical]) -> Tuple[List[str], List[List[str]]]:
    headers = ["approach", "rule", "style", "robots", "difficulty", "byzantine", "classical", "approach correct",
               "Δ exit", "p (Fisher)", "verdict"]
    rows = [[v.approach, v.rule, str(v.byzantine_style) if v.byzantine else "-", str(v.robots),
             f"{v.difficulty:g}", str(v.byzantine), f"{v.classical_correct}/{v.classical_runs}",
             f"{v.correct}/{v.runs}", f"{v.exit_difference:+.2f}", f"{v.p_fisher:.3f}", v.verdict]
            for v in comparisons]
    return headers, rows


def write_versus_csv(comparisons: Sequence[VersusClassical], path: str) -> str:
    with open(path, "w", encoding="utf-8", newline="") as fh:
        out = csv.writer(fh)
        out.writerow(VERSUS_CSV_COLUMNS)
        for v in comparisons:
            out.writerow([v.approach, v.rule, v.byzantine_style, v.robots, f"{v.difficulty:g}", v.byzantine,
                          v.classical_correct, v.classical_runs, v.correct, v.runs,
                          f"{v.exit_difference:.4f}", f"{v.p_fisher:.4f}"])
    return path

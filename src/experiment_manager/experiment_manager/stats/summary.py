"""Metrics of a sweep (thesis section 2.3.6, Strobel et al.'s evaluation).

* Exit probability E_N = correct-consensus runs / runs, with a Wilson score interval.
* Consensus time: median and inter-quartile range of the times of the *correct* runs (the
  thesis defines the mean; Strobel et al. report the median, robust to the long tail; both
  are kept).

Rows are the result dicts of :mod:`experiment_manager.results.store` (or imported thesis rows);
values may be typed or strings as read from a CSV.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from experiment_manager.spec.keys import APPROACHES, RULES

__all__ = [
    "wilson_interval",
    "median_iqr",
    "SettingSummary",
    "setting_key",
    "summarize",
    "format_summary_table",
    "SETTING_FIELDS",
    "SUMMARY_HEADERS",
    "summary_cells",
    "format_summary_markdown",
    "format_aligned_table",
    "format_markdown_table",
]

#: Fields that identify a setting; a summary groups rows by these.
SETTING_FIELDS: Tuple[str, ...] = ("approach", "rule", "difficulty", "byzantine",
                                   "byzantine_style", "robots")


def _z(confidence: float) -> float:
    try:
        from scipy.stats import norm

        return float(norm.ppf(0.5 + confidence / 2.0))
    except ImportError:  # pragma: no cover - scipy is a dependency, keep a fallback anyway
        from statistics import NormalDist

        return NormalDist().inv_cdf(0.5 + confidence / 2.0)


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> Tuple[float, float]:
    """Wilson score interval for a binomial proportion.

    ``n == 0`` gives the uninformative ``(0.0, 1.0)``. Closed form:
    (p + z²/2n ± z·sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n).
    """
    if n < 0 or successes < 0 or successes > n:
        raise ValueError(f"need 0 <= successes <= n, got successes={successes}, n={n}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    if n == 0:
        return (0.0, 1.0)
    z = _z(confidence)
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2.0 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n)) / denom
    lo, hi = centre - half, centre + half
    # exact bounds at the edges (avoid -1e-17 style rounding)
    if successes == 0:
        lo = 0.0
    if successes == n:
        hi = 1.0
    return (max(0.0, lo), min(1.0, hi))


def median_iqr(values: Iterable[float]) -> Tuple[Optional[float], Optional[float],
                                                Optional[float]]:
    """(median, first quartile, third quartile); quartiles by linear interpolation (R type 7).

    Empty input gives ``(None, None, None)``.
    """
    arr = np.asarray([float(v) for v in values], dtype=float)
    if arr.size == 0:
        return (None, None, None)
    q1, med, q3 = np.percentile(arr, [25.0, 50.0, 75.0])
    return (float(med), float(q1), float(q3))


@dataclass(frozen=True)
class SettingSummary:
    approach: str
    rule: str
    difficulty: float
    byzantine: int
    byzantine_style: int
    robots: int
    runs: int
    successes: int
    consensus_runs: int
    exit_probability: float
    ci_low: float
    ci_high: float
    median_time_s: Optional[float]
    q1_time_s: Optional[float]
    q3_time_s: Optional[float]
    mean_time_s: Optional[float]
    times_s: Tuple[float, ...] = field(default=(), repr=False)

    @property
    def key(self) -> Tuple[Any, ...]:
        return (self.approach, self.rule, self.difficulty, self.byzantine,
                self.byzantine_style, self.robots)

    @property
    def iqr_s(self) -> Optional[float]:
        if self.q1_time_s is None or self.q3_time_s is None:
            return None
        return self.q3_time_s - self.q1_time_s

    def label(self) -> str:
        text = f"{self.approach} {self.rule} d={self.difficulty:g} n={self.robots}"
        if self.byzantine:
            text += f" byz={self.byzantine} s{self.byzantine_style}"
        return text


def truthy(value: Any) -> bool:
    if value is None:
        return False
    if isinstance(value, str):
        return value.strip().lower() in ("1", "true", "yes")
    return bool(value)


def _num(value: Any) -> Optional[float]:
    if value is None or (isinstance(value, str) and not value.strip()):
        return None
    f = float(value)
    return None if math.isnan(f) else f


def setting_key(row: Mapping[str, Any]) -> Tuple[Any, ...]:
    """(approach, rule, difficulty, byzantine, byzantine_style, robots) of a row.

    The style is normalised to 0 when there are no Byzantine robots (it is then meaningless),
    so runs without Byzantines group together whatever style the sweep named. Difficulty is
    rounded to 6 decimals so CSV round trips group identically.
    """
    byz = int(float(row.get("byzantine") or 0))
    style = int(float(row.get("byzantine_style") or 0)) if byz else 0
    return (str(row["approach"]), str(row["rule"]), round(float(row["difficulty"]), 6), byz,
            style, int(float(row.get("robots") or 0)))


def _order(key: Tuple[Any, ...]) -> Tuple[Any, ...]:
    approach, rule = key[0], key[1]
    a = APPROACHES.index(approach) if approach in APPROACHES else len(APPROACHES)
    r = RULES.index(rule) if rule in RULES else len(RULES)
    return (key[5], a, approach, r, rule, key[3], key[4], key[2])


def summarize(rows: Iterable[Mapping[str, Any]], confidence: float = 0.95) -> List[SettingSummary]:
    """One :class:`SettingSummary` per setting, ordered by robots, approach, rule, Byzantines,
    style, difficulty (approach and rule in their canonical order)."""
    groups: Dict[Tuple[Any, ...], List[Mapping[str, Any]]] = {}
    for row in rows:
        groups.setdefault(setting_key(row), []).append(row)
    out: List[SettingSummary] = []
    for key in sorted(groups, key=_order):
        members = groups[key]
        runs = len(members)
        correct = [r for r in members if truthy(r.get("correct"))]
        successes = len(correct)
        consensus_runs = sum(1 for r in members if truthy(r.get("consensus")))
        times = [t for t in (_num(r.get("consensus_time_s")) for r in correct) if t is not None]
        med, q1, q3 = median_iqr(times)
        lo, hi = wilson_interval(successes, runs, confidence)
        out.append(SettingSummary(
            approach=key[0], rule=key[1], difficulty=key[2], byzantine=key[3],
            byzantine_style=key[4], robots=key[5], runs=runs, successes=successes,
            consensus_runs=consensus_runs, exit_probability=successes / runs if runs else 0.0,
            ci_low=lo, ci_high=hi, median_time_s=med, q1_time_s=q1, q3_time_s=q3,
            mean_time_s=(float(np.mean(times)) if times else None), times_s=tuple(times)))
    return out


def _fmt_time(v: Optional[float]) -> str:
    return "-" if v is None else f"{v:.1f}"


def summary_cells(s: SettingSummary) -> List[str]:
    iqr = "-" if s.q1_time_s is None else f"{s.q1_time_s:.1f}-{s.q3_time_s:.1f}"
    return [s.approach, s.rule, str(s.robots), f"{s.difficulty:g}", str(s.byzantine),
            str(s.byzantine_style) if s.byzantine else "-", str(s.runs), str(s.successes),
            f"{s.exit_probability:.2f}", f"{s.ci_low:.2f}-{s.ci_high:.2f}",
            _fmt_time(s.median_time_s), iqr]


SUMMARY_HEADERS = ["approach", "rule", "robots", "difficulty", "byz", "style", "runs",
                   "correct", "exit_p", "95% CI", "median_t_s", "IQR_t_s"]


def format_aligned_table(headers: Sequence[str], rows: Sequence[Sequence[str]],
                         left: int = 2) -> str:
    """An aligned plain-text table: the first ``left`` columns left-aligned, the rest right."""
    table = [list(headers)] + [list(r) for r in rows]
    widths = [max(len(r[i]) for r in table) for i in range(len(headers))]
    lines = []
    for n, r in enumerate(table):
        cells = [c.ljust(widths[i]) if i < left else c.rjust(widths[i])
                 for i, c in enumerate(r)]
        lines.append("  ".join(cells).rstrip())
        if n == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines) + "\n"


def format_markdown_table(headers: Sequence[str], rows: Sequence[Sequence[str]],
                          left: int = 2) -> str:
    """The same table as GitHub Markdown (first ``left`` columns left-aligned)."""
    lines = ["| " + " | ".join(headers) + " |",
             "|" + "|".join("---" if i < left else "---:" for i in range(len(headers))) + "|"]
    for r in rows:
        lines.append("| " + " | ".join(r) + " |")
    return "\n".join(lines) + "\n"


def format_summary_table(summaries: Sequence[SettingSummary]) -> str:
    """An aligned plain-text table (one line per setting) for terminals and logs."""
    return format_aligned_table(SUMMARY_HEADERS, [summary_cells(s) for s in summaries])


def format_summary_markdown(summaries: Sequence[SettingSummary]) -> str:
    """The same table as GitHub Markdown."""
    return format_markdown_table(SUMMARY_HEADERS, [summary_cells(s) for s in summaries])

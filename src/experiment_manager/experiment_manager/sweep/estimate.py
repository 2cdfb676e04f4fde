"""``sweep --dry-run``: what a sweep would run and how long it would take (no ROS here).

A sweep resumes in its results directory, so before starting (or topping up) a grid a
researcher wants to know how many of its runs that directory already holds, which (approach,
rule) settings are short, and how long the rest would take. The wall time of a run is taken
from the runs already in the directory: the median ``wall_s`` of the runs with the same
approach, rule and swarm size, or, with fewer than :data:`MIN_TIMED_RUNS` of those, of the same
approach and swarm size (a 100-robot PoI run costs nothing like a 10-robot classical one);
the sum is divided by ``--jobs``. Those runs were timed under whatever load and ``--jobs``
they ran with, so the figure is as good as they are; a group without a timed run is
reported as unknown, never guessed.
"""
from __future__ import annotations

import statistics
from collections import defaultdict
from dataclasses import dataclass
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

__all__ = ["SettingPlan", "SweepEstimate", "estimate_sweep", "format_estimate", "MIN_TIMED_RUNS"]

#: fewer timed runs of a rule than this and its approach's runs of every rule time it
MIN_TIMED_RUNS = 3


@dataclass(frozen=True)
class SettingPlan:
    """One (approach, rule, robots) group of the grid."""
    approach: str
    rule: str
    robots: int
    runs: int
    done: int
    wall_per_run_s: Optional[float]  # median wall_s of the recorded runs timing this group
    measured_runs: int               # how many recorded runs that median comes from
    timed_by_rule: bool              # those runs share the rule (else: any rule of the approach)

    @property
    def to_do(self) -> int:
        return self.runs - self.done

    @property
    def slot_s(self) -> Optional[float]:
        """Seconds of one worker slot the remaining runs need (None: not measured)."""
        return None if self.wall_per_run_s is None else self.to_do * self.wall_per_run_s


@dataclass(frozen=True)
class SweepEstimate:
    settings: Tuple[SettingPlan, ...]
    jobs: int

    @property
    def runs(self) -> int:
        return sum(s.runs for s in self.settings)

    @property
    def done(self) -> int:
        return sum(s.done for s in self.settings)

    @property
    def to_do(self) -> int:
        return self.runs - self.done

    @property
    def unmeasured_runs(self) -> int:
        return sum(s.to_do for s in self.settings if s.wall_per_run_s is None)

    @property
    def wall_s(self) -> float:
        """Projected wall time of the measured part of what is left, over ``jobs`` workers."""
        return sum(s.slot_s or 0.0 for s in self.settings) / max(1, self.jobs)


def _wall(row: Mapping[str, Any]) -> Optional[float]:
    try:
        value = float(row.get("wall_s"))
    except (TypeError, ValueError):
        return None
    return value if value > 0 else None


def estimate_sweep(runs: Sequence[Any], recorded: Iterable[Mapping[str, Any]], jobs: int) -> SweepEstimate:
    """The plan of ``runs`` (``RunSpec``) given the rows already in the results directory."""
    rows = list(recorded)
    done_ids = {str(r.get("run_id")) for r in rows}
    by_rule: Dict[Tuple[str, str, int], List[float]] = defaultdict(list)
    by_approach: Dict[Tuple[str, int], List[float]] = defaultdict(list)
    for r in rows:
        w = _wall(r)
        try:
            approach, rule, robots = str(r.get("approach")), str(r.get("rule")), int(r.get("robots"))
        except (TypeError, ValueError):
            continue
        if w is not None:
            by_rule[(approach, rule, robots)].append(w)
            by_approach[(approach, robots)].append(w)
    groups: Dict[Tuple[str, str, int], List[int]] = {}
    for run in runs:
        g = groups.setdefault((run.approach, run.rule, run.robots), [0, 0])
        g[0] += 1
        g[1] += run.run_id in done_ids
    settings = []
    for (approach, rule, robots), (total, done) in groups.items():
        measured = by_rule.get((approach, rule, robots), [])
        timed_by_rule = len(measured) >= MIN_TIMED_RUNS
        if not timed_by_rule:
            measured = by_approach.get((approach, robots), [])
        settings.append(SettingPlan(approach, rule, robots, total, done,
                                    statistics.median(measured) if measured else None, len(measured),
                                    timed_by_rule))
    return SweepEstimate(tuple(settings), max(1, int(jobs)))


def _hours(seconds: float) -> str:
    return f"{seconds / 3600:.1f} h" if seconds >= 3600 else f"{seconds / 60:.0f} min"


def format_estimate(est: SweepEstimate, out_dir: str) -> str:
    lines = [f"sweep: dry run, nothing started: {est.runs} runs; {est.done} already in {out_dir} "
             f"(a run resumes past them), {est.to_do} to run", ""]
    header = (f"{'approach':9} {'rule':5} {'robots':>6} | {'runs':>5} {'done':>5} {'to do':>5} | "
              f"{'wall per run':>12} {'(runs timed)':>12} | {'worker time':>11}")
    lines += [header, "-" * len(header)]
    for s in est.settings:
        wall = "unknown" if s.wall_per_run_s is None else f"{s.wall_per_run_s:.1f} s"
        slot = "unknown" if s.slot_s is None else _hours(s.slot_s)
        if s.to_do == 0:
            slot = "-"
        timed = f"{s.measured_runs}" + ("" if s.timed_by_rule or not s.measured_runs else " any rule")
        lines.append(f"{s.approach:9} {s.rule:5} {s.robots:6d} | {s.runs:5d} {s.done:5d} {s.to_do:5d} | "
                     f"{wall:>12} {timed:>12} | {slot:>11}")
    lines.append("")
    total = f"projected wall time at --jobs {est.jobs}: {_hours(est.wall_s)}"
    if est.unmeasured_runs:
        total += (f" for the timed part, plus {est.unmeasured_runs} runs of approaches and swarm sizes "
                  f"with no run in {out_dir} to time them by (unknown)")
    lines.append(total + " (the median wall_s of the recorded runs of the same approach, rule and "
                 "robots; 'any rule': of the approach and robots; timed under the load they ran with)")
    return "\n".join(lines) + "\n"

"""Per-run calibration rows (CSV) and the table that sets the worlds side by side.

A row is one run: ``source`` (``argos`` or a label for our variant, e.g. ``ours``), ``run``,
``rule``, ``black_share``, ``robots``, ``duration_s`` and every :data:`.metrics.METRICS` value.
The table gives, per quantity, the median over runs of each source with the run count, the
ratio of each of ours to ARGoS, and a two-sided Mann-Whitney p of the per-run values.
"""
from __future__ import annotations

import csv
import math
import os
from typing import Dict, Iterable, List, Sequence

import numpy as np

from experiment_manager.calibration.metrics import METRICS, run_metrics
from experiment_manager.calibration.trace import Trace

__all__ = ["ROW_COLUMNS", "CalibrationError", "calibration_row", "format_table", "read_rows", "write_rows"]

ROW_COLUMNS = ("source", "run", "rule", "black_share", "robots", "duration_s") + tuple(METRICS)
REFERENCE = "argos"


class CalibrationError(ValueError):
    """A calibration CSV that cannot be read; the message names the file, line and column."""


def calibration_row(trace: Trace, source: str) -> Dict[str, object]:
    row: Dict[str, object] = {"source": source, "run": trace.name, "rule": trace.rule,
                              "black_share": round(trace.black_share, 6), "robots": len(trace.tracks),
                              "duration_s": round(trace.duration_s, 1)}
    row.update({k: round(v, 6) for k, v in run_metrics(trace).items()})
    return row


def write_rows(path: "os.PathLike[str] | str", rows: Iterable[Dict[str, object]]) -> None:
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=ROW_COLUMNS, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow(r)


def read_rows(path: "os.PathLike[str] | str") -> List[Dict[str, object]]:
    out = []
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in ROW_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise CalibrationError(f"{path}: not a calibration CSV, missing columns {', '.join(missing)}")
        for n, raw in enumerate(reader, 2):
            row: Dict[str, object] = {k: raw[k] for k in ("source", "run", "rule")}
            for k in ROW_COLUMNS[3:]:
                try:
                    row[k] = float(raw[k])
                except (TypeError, ValueError):
                    raise CalibrationError(f"{path}: line {n}: {k} is not a number: {raw[k]!r}") from None
            out.append(row)
    return out


def _median(values: Sequence[float]) -> float:
    v = [x for x in values if not math.isnan(x)]
    return float(np.median(v)) if v else float("nan")


def _mann_whitney(a: Sequence[float], b: Sequence[float]) -> float:
    a = [x for x in a if not math.isnan(x)]
    b = [x for x in b if not math.isnan(x)]
    if len(a) < 2 or len(b) < 2:
        return float("nan")
    from scipy.stats import mannwhitneyu

    return float(mannwhitneyu(a, b, alternative="two-sided").pvalue)


def format_table(rows: Sequence[Dict[str, object]]) -> str:
    """The Markdown table: one line per quantity, ARGoS first, then each of our sources in the
    order their rows come."""
    sources = [REFERENCE] + [s for s in dict.fromkeys(str(r["source"]) for r in rows) if s != REFERENCE]
    by_source = {s: [r for r in rows if r["source"] == s] for s in sources}
    if not by_source[REFERENCE]:
        raise CalibrationError("no ARGoS rows (source 'argos') to compare against")
    ours = [s for s in sources if s != REFERENCE]
    head = ["quantity", f"ARGoS ({len(by_source[REFERENCE])} runs)"]
    for s in ours:
        head += [f"{s} ({len(by_source[s])} runs)", "ratio", "MW p"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key, (unit, what) in METRICS.items():
        ref = [float(r[key]) for r in by_source[REFERENCE]]
        ref_m = _median(ref)
        cells = [f"{what}" + (f" ({unit})" if unit else ""), _fmt(ref_m)]
        for s in ours:
            vals = [float(r[key]) for r in by_source[s]]
            m = _median(vals)
            ratio = m / ref_m if ref_m and not math.isnan(ref_m) and not math.isnan(m) else float("nan")
            p = _mann_whitney(vals, ref)
            cells += [_fmt(m), "-" if math.isnan(ratio) else f"{ratio:.2f}", "-" if math.isnan(p) else f"{p:.2g}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _fmt(v: float) -> str:
    if math.isnan(v):
        return "-"
    return f"{v:.3g}" if abs(v) < 100 else f"{v:.0f}"

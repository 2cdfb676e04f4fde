"""Compatibility with the thesis tool's CSV export (PoI-Research prototype).

Its columns::

    secondsTaken, numberOfWhites, numberOfBlacks, numberOfRobots, isClassical,
    consensusAlgorithm, percentageOfBlackTiles, decisionRule, byzantineSwarmStyle,
    numberOfByzantineRobots, id

Reading rules (from the data's own README and the thesis):

* ``decisionRule``: 1 = DMVD, 2 = DC, 3 = DMMD.
* ``isClassical`` = 1 means the classical approach whatever ``consensusAlgorithm`` says (the
  label is left over from the tool's defaults and meaningless then).
* A run succeeded when every robot holds the majority colour: ``numberOfWhites ==
  numberOfRobots`` when white is the majority (black share < 50 %), ``numberOfBlacks ==
  numberOfRobots`` otherwise. The thesis tool ran until consensus (no time cap), so
  ``secondsTaken`` is the consensus time.
* Rows with ``numberOfRobots = 0`` are a logging glitch: they are excluded and counted
  (a warning names how many and where).
* Exit probability = successful runs / runs (the thesis's R script summed white robots,
  which is wrong); :func:`experiment_manager.stats.summary.summarize` does it right on the imported
  rows.
* ``numberOfRobots`` counts the robots whose colours are tallied. The thesis data has no
  Byzantine robots; on export we write the honest robots there (so the success rule above
  still holds with Byzantines) and the import adds ``numberOfByzantineRobots`` back to get
  the swarm size. Difficulty = black% / white%, rounded to 2 decimals for integer
  percentages (the thesis's 34..48 % are its difficulties 0.52..0.92).
"""
from __future__ import annotations

import csv
import math
import os
import warnings
from dataclasses import dataclass, field
from typing import Any, Dict, Iterable, List, Mapping, Optional

from experiment_manager.results.store import RESULT_COLUMNS
from experiment_manager.stats.summary import setting_key

__all__ = [
    "THESIS_COLUMNS",
    "RULE_CODES",
    "RULE_TO_CODE",
    "ThesisFormatError",
    "ThesisImport",
    "import_thesis_csv",
    "export_thesis_csv",
    "thesis_row_to_result",
    "result_to_thesis_row",
    "difficulty_from_percentage",
    "percentage_from_difficulty",
]

THESIS_COLUMNS = ("secondsTaken", "numberOfWhites", "numberOfBlacks", "numberOfRobots",
                  "isClassical", "consensusAlgorithm", "percentageOfBlackTiles", "decisionRule",
                  "byzantineSwarmStyle", "numberOfByzantineRobots", "id")
RULE_CODES = {1: "dmvd", 2: "dc", 3: "dmmd"}
RULE_TO_CODE = {v: k for k, v in RULE_CODES.items()}


class ThesisFormatError(ValueError):
    """The file is not in the thesis tool's format (message names file, line and column)."""


@dataclass
class ThesisImport:
    path: str
    rows: List[Dict[str, Any]]
    #: 1-based file line numbers (header = line 1) of the excluded numberOfRobots = 0 rows
    excluded_lines: List[int] = field(default_factory=list)

    @property
    def excluded(self) -> int:
        return len(self.excluded_lines)

    @property
    def warning(self) -> Optional[str]:
        if not self.excluded_lines:
            return None
        return (f"{self.path}: excluded {self.excluded} row(s) with numberOfRobots = 0 "
                f"(lines {', '.join(map(str, self.excluded_lines))})")


def difficulty_from_percentage(pct: float) -> float:
    """black% / white%; 2 decimals for an integer percentage (the thesis's convention)."""
    if not 0.0 < pct < 100.0:
        raise ValueError(f"percentageOfBlackTiles must be in (0, 100), got {pct}")
    ratio = pct / (100.0 - pct)
    return round(ratio, 2) if float(pct).is_integer() else round(ratio, 6)


def percentage_from_difficulty(difficulty: float) -> "int | float":
    """The black percentage for a difficulty: an integer when that maps back to the same
    difficulty at 2 decimals (thesis style), else the exact value (6 significant decimals)."""
    exact = 100.0 * difficulty / (1.0 + difficulty)
    whole = int(round(exact))
    if 0 < whole < 100 and math.isclose(difficulty_from_percentage(whole), difficulty,
                                        abs_tol=1e-9):
        return whole
    return round(exact, 6)


def _int(raw: Mapping[str, str], col: str, line: int, path: str) -> int:
    text = (raw.get(col) or "").strip()
    try:
        f = float(text)
        if not f.is_integer():
            raise ValueError
        return int(f)
    except ValueError:
        raise ThesisFormatError(f"{path}:{line}: column {col}: expected an integer, got "
                                f"{text!r}") from None


def _float(raw: Mapping[str, str], col: str, line: int, path: str) -> float:
    text = (raw.get(col) or "").strip()
    try:
        return float(text)
    except ValueError:
        raise ThesisFormatError(f"{path}:{line}: column {col}: expected a number, got "
                                f"{text!r}") from None


def thesis_row_to_result(raw: Mapping[str, str], line: int = 0, occurrence: int = 0,
                         path: str = "<thesis>") -> Dict[str, Any]:
    """One thesis CSV record (strings) as a result row over RESULT_COLUMNS."""
    seconds = _float(raw, "secondsTaken", line, path)
    whites = _int(raw, "numberOfWhites", line, path)
    blacks = _int(raw, "numberOfBlacks", line, path)
    counted = _int(raw, "numberOfRobots", line, path)
    classical = _int(raw, "isClassical", line, path)
    pct = _float(raw, "percentageOfBlackTiles", line, path)
    code = _int(raw, "decisionRule", line, path)
    style = _int(raw, "byzantineSwarmStyle", line, path)
    byz = _int(raw, "numberOfByzantineRobots", line, path)
    setting_id = (raw.get("id") or "").strip()
    if code not in RULE_CODES:
        raise ThesisFormatError(f"{path}:{line}: column decisionRule: expected 1 (DMVD), "
                                f"2 (DC) or 3 (DMMD), got {raw.get('decisionRule')!r}")
    if classical not in (0, 1):
        raise ThesisFormatError(f"{path}:{line}: column isClassical: expected 0 or 1, got "
                                f"{raw.get('isClassical')!r}")
    if classical:
        approach = "classical"
    else:
        approach = (raw.get("consensusAlgorithm") or "").strip().lower()
        if not approach:
            raise ThesisFormatError(f"{path}:{line}: column consensusAlgorithm is empty for a "
                                    f"non-classical run")
    try:
        difficulty = difficulty_from_percentage(pct)
    except ValueError as exc:
        raise ThesisFormatError(f"{path}:{line}: column percentageOfBlackTiles: {exc}") from None
    majority = "white" if pct < 50.0 else ("black" if pct > 50.0 else None)
    if whites == counted:
        opinion: Optional[str] = "white"
    elif blacks == counted:
        opinion = "black"
    else:
        opinion = None
    consensus = opinion is not None
    correct = consensus and opinion == majority
    row: Dict[str, Any] = {name: None for name in RESULT_COLUMNS}
    row.update(
        run_id=f"thesis-{setting_id or 'x'}-{occurrence:02d}",
        approach=approach, rule=RULE_CODES[code], robots=counted + byz,
        black_share=pct / 100.0, difficulty=difficulty, byzantine=byz, byzantine_style=style,
        repetition=occurrence, consensus=int(consensus), consensus_opinion=opinion,
        correct=int(correct), consensus_time_s=seconds if consensus else None,
        end_reason="consensus" if consensus else "stopped", sim_time_s=seconds,
        final_white=whites, final_black=blacks)
    return row


def import_thesis_csv(path: "os.PathLike[str] | str", warn: bool = True) -> ThesisImport:
    """Read a thesis-format CSV into result rows (rows with numberOfRobots = 0 excluded)."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"thesis CSV not found: {path}")
    with open(path, "r", encoding="utf-8-sig", newline="") as fh:
        reader = csv.DictReader(fh)
        header = [h.strip() for h in (reader.fieldnames or [])]
        missing = [c for c in THESIS_COLUMNS if c not in header]
        if missing:
            raise ThesisFormatError(f"{path}: not a thesis-format CSV, missing column(s): "
                                    f"{', '.join(missing)}")
        reader.fieldnames = header
        rows: List[Dict[str, Any]] = []
        excluded: List[int] = []
        seen: Dict[str, int] = {}
        for raw in reader:
            line = reader.line_num
            if all(not (v or "").strip() for v in raw.values() if isinstance(v, str)):
                continue
            if _int(raw, "numberOfRobots", line, path) == 0:
                excluded.append(line)
                continue
            sid = (raw.get("id") or "").strip()
            occurrence = seen.get(sid, 0)
            seen[sid] = occurrence + 1
            rows.append(thesis_row_to_result(raw, line, occurrence, path))
    result = ThesisImport(path=path, rows=rows, excluded_lines=excluded)
    if warn and result.warning:
        warnings.warn(result.warning, stacklevel=2)
    return result


def _num(value: Any) -> Optional[float]:
    if value is None or (isinstance(value, str) and not value.strip()):
        return None
    return float(value)


def _truthy(value: Any) -> bool:
    if isinstance(value, str):
        return value.strip().lower() in ("1", "true", "yes")
    return bool(value)


def _fmt_number(value: float, integer: bool) -> str:
    if integer:
        return str(int(round(value)))
    return str(int(value)) if float(value).is_integer() else repr(float(value))


def result_to_thesis_row(row: Mapping[str, Any], setting_id: int,
                         integer_seconds: bool = True,
                         classical_label: str = "pow") -> Dict[str, str]:
    """One of our result rows as a thesis-format record (strings)."""
    robots = int(float(row["robots"]))
    byz = int(float(row.get("byzantine") or 0))
    honest = robots - byz
    white = row.get("final_white")
    black = row.get("final_black")
    if white in (None, "") or black in (None, ""):  # derive the tallies from the outcome
        opinion = row.get("consensus_opinion") if _truthy(row.get("consensus")) else None
        white = honest if opinion == "white" else 0
        black = honest if opinion == "black" else 0
    seconds = _num(row.get("consensus_time_s"))
    if seconds is None:
        seconds = _num(row.get("sim_time_s"))
    if seconds is None:
        seconds = _num(row.get("max_time")) or 0.0
    approach = str(row["approach"])
    classical = approach == "classical"
    difficulty = float(row["difficulty"])
    return {
        "secondsTaken": _fmt_number(seconds, integer_seconds),
        "numberOfWhites": str(int(float(white))),
        "numberOfBlacks": str(int(float(black))),
        "numberOfRobots": str(honest),
        "isClassical": "1" if classical else "0",
        "consensusAlgorithm": classical_label if classical else approach,
        "percentageOfBlackTiles": str(percentage_from_difficulty(difficulty)),
        "decisionRule": str(RULE_TO_CODE[str(row["rule"])]),
        "byzantineSwarmStyle": str(int(float(row.get("byzantine_style") or 0)) if byz else 0),
        "numberOfByzantineRobots": str(byz),
        "id": str(setting_id),
    }


def export_thesis_csv(rows: Iterable[Mapping[str, Any]], path: "os.PathLike[str] | str",
                      integer_seconds: bool = True, classical_label: str = "pow") -> int:
    """Write rows in the thesis tool's format; ``id`` numbers settings in order of first
    appearance. ``secondsTaken`` is the consensus time, else the end time (the thesis had no
    time cap, so a run without consensus exports with neither colour tallying every robot).
    Returns the number of rows written."""
    path = os.fspath(path)
    ids: Dict[Any, int] = {}
    records = []
    for row in rows:
        key = setting_key(row)
        sid = ids.setdefault(key, len(ids))
        records.append(result_to_thesis_row(row, sid, integer_seconds, classical_label))
    parent = os.path.dirname(path)
    if parent:
        os.makedirs(parent, exist_ok=True)
    with open(path, "w", encoding="utf-8", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(THESIS_COLUMNS), lineterminator="\n")
        writer.writeheader()
        writer.writerows(records)
    return len(records)

"""What ``/api/state`` takes from DIR's status and live files: checked, bounded, rebuilt.

Those files are written by the sweep, but DIR is a folder anyone with access can write to: an
entry of an unexpected shape must not make ``/api/state`` fail for every viewer, nor stop the
page, and a status naming 100 000 running runs must not become a 170 MB reply every second.
:func:`clean_status` and :func:`clean_live` rebuild each document from the fields the page uses,
with their types checked, and drop (and count) what does not fit. No web framework here.
"""
from __future__ import annotations

import math
import re
from typing import Any, Dict, List, Optional, Tuple

from experiment_manager.spec.keys import RUN_ID
from experiment_manager.spec.limits import MAX_RUNS
from experiment_manager.sweep.status import RUN_STATES

MAX_QUEUE_ROWS = 300  # runs listed in a reply; the rest are counted (runs_hidden)
MAX_LIVE_RUNS = 8  # live views read and sent in a reply; the rest are counted (live_hidden)
MAX_TILES_PER_SIDE = 200
MAX_ROBOTS = 1000
MAX_SAMPLES = 2000
MAX_REASONS = 16
MAX_TEXT = 500
_SHORT = 64


class BadEntry(ValueError):
    """One field of a status or live document that does not have the expected shape."""


def _number(value: Any, optional: bool = False) -> Optional[float]:
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise BadEntry(f"expected a finite number, got {type(value).__name__}")
    return value


def _count(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < 2 ** 63:
        raise BadEntry(f"expected a count, got {type(value).__name__}")
    return value


def _text(value: Any, limit: int = _SHORT, optional: bool = False) -> Optional[str]:
    if value is None and optional:
        return None
    if not isinstance(value, str):
        raise BadEntry(f"expected text, got {type(value).__name__}")
    return value[:limit]


def _bool(value: Any) -> bool:
    if not isinstance(value, bool):
        raise BadEntry(f"expected true or false, got {type(value).__name__}")
    return value


def _list(value: Any, limit: int) -> list:
    if not isinstance(value, list) or len(value) > limit:
        raise BadEntry(f"expected a list of at most {limit} entries")
    return value


def _run_id(value: Any) -> str:
    if not isinstance(value, str) or not RUN_ID.match(value):
        raise BadEntry("run_id: not a run id")
    return value


# --------------------------------------------------------------------------------------------
# DIR/sweep-status.json
# --------------------------------------------------------------------------------------------
def _clean_run(run: Any) -> Dict[str, Any]:
    if not isinstance(run, dict):
        raise BadEntry("a run entry is not an object")
    state = run.get("state")
    if state not in RUN_STATES:
        raise BadEntry("state: not a run state")
    return {"run_id": _run_id(run.get("run_id")), "state": state,
            "max_time": _number(run.get("max_time")), "sim_time_s": _number(run.get("sim_time_s"), optional=True),
            "summary": _text(run.get("summary", ""), MAX_TEXT), "approach": _text(run.get("approach")),
            "rule": _text(run.get("rule")), "difficulty": _number(run.get("difficulty")),
            "byzantine": _count(run.get("byzantine")),
            "started_at": _number(run.get("started_at"), optional=True),
            "ended_at": _number(run.get("ended_at"), optional=True)}


def _shown(runs: List[Dict[str, Any]]) -> List[Dict[str, Any]]:
    """At most MAX_QUEUE_ROWS runs in sweep order: running first, then the next pending ones,
    then the latest to end."""
    if len(runs) <= MAX_QUEUE_ROWS:
        return runs
    picked = [i for i, r in enumerate(runs) if r["state"] == "running"][:MAX_QUEUE_ROWS]
    room = MAX_QUEUE_ROWS - len(picked)
    pending = [i for i, r in enumerate(runs) if r["state"] == "pending"][:room // 2 or room]
    room -= len(pending)
    ended = sorted((i for i, r in enumerate(runs) if r["state"] not in ("running", "pending")),
                   key=lambda i: runs[i]["ended_at"] or 0.0)[-room:] if room else []
    return [runs[i] for i in sorted(set(picked) | set(pending) | set(ended))]


def clean_status(doc: Dict[str, Any]) -> Tuple[Dict[str, Any], List[Dict[str, Any]], int]:
    """``(status for the page, every valid run, entries skipped)``; BadEntry when the document
    itself (not one run of it) is unusable."""
    runs: List[Dict[str, Any]] = []
    entries = doc.get("runs", [])
    skipped = max(0, len(entries) - MAX_RUNS)  # more than any sweep may hold
    for run in entries[:MAX_RUNS]:
        try:
            runs.append(_clean_run(run))
        except BadEntry:
            skipped += 1
    counts = {s: 0 for s in RUN_STATES}
    for run in runs:
        counts[run["state"]] += 1
    shown = _shown(runs)
    status = {"state": _text(doc.get("state")), "paused": _bool(doc.get("paused", False)),
              "alive": bool(doc.get("alive")), "started_at": _number(doc.get("started_at"), optional=True),
              "updated_at": _number(doc.get("updated_at"), optional=True),
              "eta_s": _number(doc.get("eta_s"), optional=True), "total": len(runs), "counts": counts,
              "runs": shown, "runs_hidden": len(runs) - len(shown), "skipped": skipped}
    return status, runs, skipped


# --------------------------------------------------------------------------------------------
# DIR/live/<run_id>.json
# --------------------------------------------------------------------------------------------
_OPINIONS = ("white", "black")


def _robot(r: Any) -> Dict[str, Any]:
    if not isinstance(r, dict):
        raise BadEntry("robot: not an object")
    opinion = r.get("opinion")
    if opinion is not None and opinion not in _OPINIONS:
        raise BadEntry("robot.opinion: not an opinion")
    return {"id": _count(r.get("id")), "x": _number(r.get("x"), True), "y": _number(r.get("y"), True),
            "theta": _number(r.get("theta"), True), "opinion": opinion, "byzantine": _bool(r.get("byzantine", False)),
            "quality": _number(r.get("quality"), True)}


def _chain_row(c: Any) -> Dict[str, Any]:
    if not isinstance(c, dict):
        raise BadEntry("chain: not an object")
    reasons = c.get("reasons", {})
    if not isinstance(reasons, dict) or len(reasons) > MAX_REASONS:
        raise BadEntry("chain.reasons: not a small mapping")
    head = _text(c.get("head", ""), 64)
    if not re.fullmatch(r"[0-9a-f]*", head):
        raise BadEntry("chain.head: not hex")
    out = {"robot_id": _count(c.get("robot_id")), "engine": _text(c.get("engine")), "head": head,
           "reasons": {_text(k): _count(v) for k, v in reasons.items()}}
    for key in ("height", "forks", "reorgs", "rejected", "equivocations", "sealed", "tick"):
        out[key] = _count(c.get(key, 0))
    return out


def _end(e: Any) -> Optional[Dict[str, Any]]:
    if e is None:
        return None
    if not isinstance(e, dict):
        raise BadEntry("end: not an object")
    opinion = e.get("opinion")
    if opinion is not None and opinion not in _OPINIONS:
        raise BadEntry("end.opinion: not an opinion")
    return {"tick": _count(e.get("tick")), "time_s": _number(e.get("time_s")),
            "consensus": _bool(e.get("consensus")), "opinion": opinion, "reason": _text(e.get("reason", ""))}


def clean_live(doc: Any) -> Dict[str, Any]:
    """The live view of one run as the page draws it; BadEntry for any field out of shape."""
    if not isinstance(doc, dict):
        raise BadEntry("live: not an object")
    tiles = _list(doc.get("tiles"), MAX_TILES_PER_SIDE)
    for row in tiles:
        if not isinstance(row, list) or len(row) > MAX_TILES_PER_SIDE or not all(v in (0, 1) for v in row):
            raise BadEntry("tiles: not rows of 0 and 1")
    samples = _list(doc.get("samples"), MAX_SAMPLES)
    for s in samples:
        if not isinstance(s, list) or len(s) != 4:
            raise BadEntry("samples: not [time, white, black, byzantine]")
        for v in s:
            _number(v)
    counts = doc.get("counts")
    if not isinstance(counts, dict):
        raise BadEntry("counts: not an object")
    size = _number(doc.get("arena_size_m"))
    if size <= 0:
        raise BadEntry("arena_size_m: not > 0")
    return {"run_id": _run_id(doc.get("run_id")), "tick": _count(doc.get("tick")),
            "time_s": _number(doc.get("time_s")), "max_time_s": _number(doc.get("max_time_s")),
            "arena_size_m": size, "tiles": [list(r) for r in tiles],
            "robots": [_robot(r) for r in _list(doc.get("robots"), MAX_ROBOTS)],
            "counts": {k: _count(counts.get(k, 0)) for k in ("white", "black", "byzantine")},
            "samples": [list(s) for s in samples], "with_chain": _bool(doc.get("with_chain", False)),
            "chain": [_chain_row(c) for c in _list(doc.get("chain", []), MAX_ROBOTS)],
            "end": _end(doc.get("end")), "ignored": _count(doc.get("ignored", 0))}

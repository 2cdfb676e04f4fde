"""Sweep progress: a tqdm bar with ETA on a terminal, one plain line per run otherwise.

Usage by the sweep runner::

    with Progress(total=len(runs), done_already=len(skipped)) as progress:
        for row in results_as_they_finish():
            progress.advance(row)

The ETA uses the pace of the runs finished in this session only (runs skipped on resume do
not make it look faster). On a non-TTY stream (CI logs, ``| tee``) every finished run prints
one line: ``[  12/720] poi-dmmd-d0.52-b0s5-r03-ab12cd correct t=523.0s wall=3.2s x163
| elapsed 0:00:40 eta 0:38:10``.
"""
from __future__ import annotations

import sys
import time
from typing import Any, Callable, Mapping, Optional, TextIO

__all__ = ["Progress", "format_duration", "describe_row"]


def format_duration(seconds: Optional[float]) -> str:
    if seconds is None or seconds != seconds or seconds < 0:
        return "?"
    seconds = int(round(seconds))
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}"


def _is_true(v: Any) -> bool:
    if isinstance(v, str):
        return v.strip().lower() in ("1", "true", "yes")
    return bool(v)


def describe_row(row: Optional[Mapping[str, Any]]) -> str:
    """A short human description of a finished run's row."""
    if not row:
        return ""
    parts = [str(row.get("run_id", "?"))]
    if row.get("error"):
        parts.append(f"ERROR {row['error']}")
    elif _is_true(row.get("correct")):
        parts.append("correct")
    elif _is_true(row.get("consensus")):
        parts.append(f"wrong({row.get('consensus_opinion') or '?'})")
    else:
        parts.append(str(row.get("end_reason") or "no-consensus"))
    t = row.get("consensus_time_s")
    if t is None or t == "":
        t = row.get("sim_time_s")
    if t not in (None, ""):
        parts.append(f"t={float(t):.1f}s")
    if row.get("wall_s") not in (None, ""):
        parts.append(f"wall={float(row['wall_s']):.1f}s")
    if row.get("realtime_factor") not in (None, ""):
        parts.append(f"x{float(row['realtime_factor']):.0f}")
    return " ".join(parts)


class Progress:
    """Progress of a sweep of ``total`` runs of which ``done_already`` were done before."""

    def __init__(self, total: int, done_already: int = 0, stream: Optional[TextIO] = None,
                 desc: str = "sweep", bar: Optional[bool] = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if total < 0 or done_already < 0 or done_already > total:
            raise ValueError(f"need 0 <= done_already <= total, got {done_already}/{total}")
        self.total = int(total)
        self.done_already = int(done_already)
        self.done = int(done_already)
        self.stream = stream if stream is not None else sys.stderr
        self.desc = desc
        self._clock = clock
        self._start = clock()
        self.failed = 0
        self._closed = False
        if bar is None:
            isatty = getattr(self.stream, "isatty", None)
            bar = bool(isatty and isatty())
        self._bar = None
        if bar:
            try:
                from tqdm import tqdm

                self._bar = tqdm(total=self.total, initial=self.done_already, desc=desc,
                                 unit="run", file=self.stream, dynamic_ncols=True,
                                 smoothing=0.1)
            except ImportError:  # pragma: no cover
                self._bar = None
        if self._bar is None and self.done_already:
            self._print(f"{desc}: {self.done_already}/{self.total} runs already done, "
                        f"{self.total - self.done_already} to go")

    # -- numbers -----------------------------------------------------------------------------
    @property
    def elapsed(self) -> float:
        return self._clock() - self._start

    @property
    def remaining(self) -> int:
        return self.total - self.done

    def eta(self) -> Optional[float]:
        """Seconds left at this session's pace (None before the first run finishes)."""
        finished = self.done - self.done_already
        if finished <= 0:
            return None if self.remaining else 0.0
        return self.elapsed / finished * self.remaining

    # -- output ------------------------------------------------------------------------------
    def _print(self, text: str) -> None:
        if self._bar is not None:
            self._bar.write(text, file=self.stream)
        else:
            self.stream.write(text + "\n")
            self.stream.flush()

    def write(self, text: str) -> None:
        """Print a log line without breaking the bar."""
        self._print(text)

    def advance(self, row: Optional[Mapping[str, Any]] = None, n: int = 1) -> None:
        """Count ``n`` finished runs; ``row`` (the last one's result) is described."""
        self.done = min(self.total, self.done + n)
        if row is not None and row.get("error"):
            self.failed += 1
        if self._bar is not None:
            self._bar.update(n)
            if row is not None:
                self._bar.set_postfix_str(describe_row(row)[:80], refresh=True)
            return
        width = len(str(self.total))
        line = (f"[{self.done:>{width}}/{self.total}] {describe_row(row)}"
                f" | elapsed {format_duration(self.elapsed)} eta {format_duration(self.eta())}")
        self._print(line.replace("]  |", "] |"))

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        else:
            fails = f", {self.failed} failed" if self.failed else ""
            self._print(f"{self.desc}: {self.done}/{self.total} runs done in "
                        f"{format_duration(self.elapsed)}{fails}")

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

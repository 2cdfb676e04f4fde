"""The sweep's machine-readable state for the dashboard, and the dashboard's requests to the sweep.

The sweep process writes ``DIR/sweep-status.json`` (:class:`SweepStatus`) as runs start, report
progress and finish; any number of dashboards read it (:func:`read_status`). A sweep started with
``--control FILE`` reads that file (:class:`SweepControl`) between runs: ``paused`` stops it from
starting queued runs (running ones finish), ``cancelled`` run ids are dropped from its queue. The
dashboard writes the control file (:class:`ControlWriter`). No web framework and no ROS here.
"""
from __future__ import annotations

import os
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable, Dict, FrozenSet, Iterable, Mapping, Optional, Sequence, Tuple

from experiment_manager.sweep.feed_files import FeedFileError, read_json, write_json_atomic
from experiment_manager.sweep.progress import describe_row

STATUS_NAME = "sweep-status.json"
STATUS_VERSION = 1
RUN_STATES = ("pending", "running", "done", "failed", "cancelled")
MAX_CANCELLED = 100_000  # a control file naming more run ids than any sweep has is not ours


class ControlFileError(FeedFileError):
    """The control file is not a mapping of ``paused`` (bool) and ``cancelled`` (run ids)."""


def status_path(out_dir: "os.PathLike[str] | str") -> Path:
    return Path(out_dir) / STATUS_NAME


class SweepStatus:
    """What the sweep is doing, mirrored to ``DIR/sweep-status.json`` on every change."""

    def __init__(self, out_dir: "os.PathLike[str] | str", runs: Sequence[Any], done_ids: Iterable[str],
                 clock: Callable[[], float] = time.time) -> None:
        self.path = status_path(out_dir)
        self._clock = clock
        done = set(done_ids)
        self.runs: Dict[str, Dict[str, Any]] = {}
        for run in runs:
            self.runs[run.run_id] = {
                "run_id": run.run_id, "state": "done" if run.run_id in done else "pending",
                "max_time": float(run.max_time), "sim_time_s": None, "summary": "",
                "approach": run.approach, "rule": run.rule, "difficulty": float(run.difficulty),
                "byzantine": int(run.byzantine), "started_at": None, "ended_at": None}
        self.state = "running"
        self.paused = False
        self.started_at = clock()
        self.eta_s: Optional[float] = None
        self.write()

    # -- what the sweep loop reports ---------------------------------------------------------
    def started(self, run_id: str) -> None:
        self._set(run_id, state="running", sim_time_s=0.0, started_at=self._clock())

    def running(self, run_id: str, sim_time_s: float) -> None:
        run = self.runs.get(run_id)
        if run is not None and run["state"] == "running":
            run["sim_time_s"] = float(sim_time_s)
            self.write()

    def finished(self, run_id: str, summary: str) -> None:
        self._set(run_id, state="done", summary=summary, ended_at=self._clock())

    def failed(self, run_id: str, message: str) -> None:
        self._set(run_id, state="failed", summary=message[:500], ended_at=self._clock())

    def cancelled(self, run_id: str) -> None:
        self._set(run_id, state="cancelled", ended_at=self._clock())

    def set_paused(self, paused: bool) -> None:
        if paused != self.paused:
            self.paused = paused
            self.write()

    def set_eta(self, eta_s: Optional[float]) -> None:
        self.eta_s = eta_s

    def finish(self, state: str = "finished") -> None:
        self.state = state
        self.eta_s = 0.0 if state == "finished" else None
        self.write()

    def _set(self, run_id: str, **fields: Any) -> None:
        run = self.runs.get(run_id)
        if run is None:
            return
        run.update(fields)
        self.write()

    # -- the file ------------------------------------------------------------------------------
    def counts(self) -> Dict[str, int]:
        out = {s: 0 for s in RUN_STATES}
        for run in self.runs.values():
            out[run["state"]] += 1
        return out

    def to_dict(self) -> Dict[str, Any]:
        return {"version": STATUS_VERSION, "pid": os.getpid(), "state": self.state, "paused": self.paused,
                "started_at": self.started_at, "updated_at": self._clock(), "total": len(self.runs),
                "counts": self.counts(), "eta_s": self.eta_s, "runs": list(self.runs.values())}

    def write(self) -> None:
        write_json_atomic(self.path, self.to_dict())


class ProgressWithStatus:
    """The sweep's :class:`~experiment_manager.sweep.progress.Progress` that also keeps a SweepStatus.

    The sweep loop calls it exactly as it calls Progress; every other attribute is Progress's.
    """

    def __init__(self, progress: Any, status: SweepStatus) -> None:
        self._progress = progress
        self._status = status

    def __getattr__(self, name: str) -> Any:
        return getattr(self._progress, name)

    def started(self, run_id: str, max_time_s: float) -> None:
        self._progress.started(run_id, max_time_s)
        self._status.started(run_id)

    def running(self, run_id: str, sim_time_s: float) -> None:
        self._progress.running(run_id, sim_time_s)
        self._status.running(run_id, sim_time_s)

    def run_failed(self, run_id: str, message: str) -> None:
        self._progress.run_failed(run_id, message)
        self._status.set_eta(self._progress.eta())
        self._status.failed(run_id, message)

    def run_cancelled(self, run_id: str, message: str) -> None:
        self._progress.run_cancelled(run_id, message)
        self._status.cancelled(run_id)

    def advance(self, row: Optional[Mapping[str, Any]] = None, n: int = 1) -> None:
        self._progress.advance(row, n)
        self._status.set_eta(self._progress.eta())
        if row is not None:
            self._status.finished(str(row.get("run_id")), describe_row(row))


def read_status(out_dir: "os.PathLike[str] | str") -> Optional[Dict[str, Any]]:
    """The last status the sweep wrote into ``out_dir`` (None before any sweep ran there).

    ``alive`` is added: whether the process that wrote it still runs (a killed sweep leaves
    ``state: running`` behind).
    """
    data = read_json(status_path(out_dir))
    if data is None:
        return None
    if not isinstance(data, dict) or data.get("version") != STATUS_VERSION or not isinstance(data.get("runs"), list):
        raise FeedFileError(f"{status_path(out_dir)}: not a sweep status of version {STATUS_VERSION}")
    data["alive"] = data.get("state") == "running" and _pid_alive(data.get("pid"))
    return data


def _pid_alive(pid: Any) -> bool:
    if not isinstance(pid, int) or isinstance(pid, bool) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # a finished child we started is a zombie until reaped: not alive
        with open(f"/proc/{pid}/stat", "r") as fh:
            return fh.read().rsplit(")", 1)[-1].split()[0] != "Z"
    except OSError:
        return True


# --------------------------------------------------------------------------------------------
# Control: dashboard -> sweep
# --------------------------------------------------------------------------------------------
def parse_control(data: Any, source: str) -> Tuple[bool, FrozenSet[str]]:
    """``(paused, cancelled run ids)`` of a control document; ControlFileError naming the key."""
    if data is None:
        return False, frozenset()
    if not isinstance(data, dict):
        raise ControlFileError(f"{source}: expected a JSON object with 'paused' and 'cancelled'")
    unknown = sorted(set(data) - {"paused", "cancelled"})
    if unknown:
        raise ControlFileError(f"{source}: unknown key {unknown[0]!r} (valid: paused, cancelled)")
    paused = data.get("paused", False)
    if not isinstance(paused, bool):
        raise ControlFileError(f"{source}: paused: expected true or false, got {paused!r}")
    cancelled = data.get("cancelled", [])
    if not isinstance(cancelled, list) or len(cancelled) > MAX_CANCELLED \
            or not all(isinstance(x, str) for x in cancelled):
        raise ControlFileError(f"{source}: cancelled: expected a list of run ids")
    return paused, frozenset(cancelled)


class SweepControl:
    """The sweep's view of its control file: the last valid content (a bad file changes nothing)."""

    def __init__(self, path: "os.PathLike[str] | str", warn: Callable[[str], None] = None) -> None:
        self.path = Path(path)
        self.paused = False
        self.cancelled: FrozenSet[str] = frozenset()
        self._warn = warn or (lambda text: print(text, file=sys.stderr))
        self._last_error: Optional[str] = None

    def poll(self) -> Tuple[bool, FrozenSet[str]]:
        try:
            self.paused, self.cancelled = parse_control(read_json(self.path), str(self.path))
            self._last_error = None
        except FeedFileError as exc:
            if str(exc) != self._last_error:  # say it once, not every half second
                self._warn(f"sweep: ignoring the control file: {exc}")
            self._last_error = str(exc)
        return self.paused, self.cancelled


class ControlWriter:
    """The dashboard's side: pause, resume, cancel a queued run (read-modify-write under a lock)."""

    def __init__(self, path: "os.PathLike[str] | str") -> None:
        self.path = Path(path)
        self._lock = threading.Lock()

    def reset(self) -> None:
        with self._lock:
            write_json_atomic(self.path, {"paused": False, "cancelled": []})

    def _update(self, change: Callable[[bool, FrozenSet[str]], Tuple[bool, FrozenSet[str]]]) -> None:
        with self._lock:
            try:
                paused, cancelled = parse_control(read_json(self.path), str(self.path))
            except FeedFileError:
                paused, cancelled = False, frozenset()
            paused, cancelled = change(paused, cancelled)
            write_json_atomic(self.path, {"paused": paused, "cancelled": sorted(cancelled)})

    def set_paused(self, paused: bool) -> None:
        self._update(lambda _, cancelled: (paused, cancelled))

    def cancel(self, run_id: str) -> None:
        self._update(lambda paused, cancelled: (paused, cancelled | {run_id}))

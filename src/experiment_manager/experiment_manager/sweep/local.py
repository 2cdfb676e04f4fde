"""``sweep --executor local`` (the default): ``--jobs`` worker processes on this machine.

Every run executes in a worker process of its own ROS domain, so parallel runs (``--jobs``)
cannot hear each other and a crashed run cannot take the sweep down. The loop itself
(resume, status, control, failures, summary) is :func:`experiment_manager.sweep.loop.run_sweep`.
"""
from __future__ import annotations

import multiprocessing
import os
import queue as queue_module
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any, ContextManager, Dict, List, Optional, Sequence

from experiment_manager.run.secret import load_or_create_secret
from experiment_manager.sweep.loop import POLL_S, run_sweep
from experiment_manager.sweep.observers import RunObserver
from experiment_manager.sweep.worker import execute_run, init_worker


class LocalExecutor:
    """A process pool of ``jobs`` workers (fewer if fewer runs are left), each in a leased ROS domain."""

    def __init__(self, out_dir: Path, jobs: int, verbose: bool = False, observers: Sequence[RunObserver] = (),
                 control: Optional[str] = None) -> None:
        self.out_dir = out_dir
        self.jobs = jobs
        self.verbose = verbose
        self.observers = tuple(observers)
        self.control = control
        self._ctx = multiprocessing.get_context("spawn")
        self._sim_times = self._ctx.Queue()  # (run_id, simulated seconds) from the workers
        self._pool: Optional[ProcessPoolExecutor] = None

    def prepare(self, todo: Sequence[Any]) -> None:
        self.jobs = max(1, min(self.jobs, len(todo) or 1))

    def running(self) -> ContextManager[Any]:
        base = int(os.environ.get("ROS_DOMAIN_ID", "0"))
        self._pool = ProcessPoolExecutor(max_workers=self.jobs, mp_context=self._ctx, initializer=init_worker,
                                         initargs=(base, self._sim_times))
        return self._pool

    def capacity(self) -> int:
        return self.jobs

    def submit(self, run: Any, progress: Any) -> Any:
        fut = self._pool.submit(execute_run, run, str(self.out_dir), None, self.verbose, self.observers,
                                self.control)
        progress.started(run.run_id, run.max_time)
        return fut

    def wait(self, pending: Dict[Any, Any], progress: Any) -> List[Any]:
        if not pending:  # paused with nothing running
            time.sleep(POLL_S)
            return []
        finished, _ = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
        self._show_sim_times(progress)
        return list(finished)

    def collect(self, future: Any, run: Any) -> Dict[str, Any]:
        return future.result()

    def ended(self, run: Any, row: Optional[Dict[str, Any]]) -> None:
        pass

    def failure_text(self, run: Any, exc: BaseException, out_dir: Path) -> str:
        return f"sweep: run {run.run_id} failed: {exc} (logs: {out_dir / 'logs' / run.run_id})"

    def settle(self, progress: Any) -> None:
        pass

    def summary_lines(self) -> List[str]:
        return []

    def _show_sim_times(self, progress: Any) -> None:
        """Hand every (run_id, simulated seconds) the workers reported since last time to the bars."""
        while True:
            try:
                run_id, sim_time_s = self._sim_times.get_nowait()
            except queue_module.Empty:
                return
            progress.running(run_id, sim_time_s)


def run_local(spec, runs, verbose: bool = False, observers: Sequence[RunObserver] = (),
              control: Optional[str] = None) -> int:
    """The sweep of ``runs`` into ``spec.out`` with ``spec.jobs`` local worker processes, each run
    watched by ``observers`` (:mod:`experiment_manager.sweep.observers`)."""
    out_dir = Path(spec.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    load_or_create_secret(out_dir)  # created once here, before any worker reads it
    executor = LocalExecutor(out_dir, spec.jobs, verbose=verbose, observers=observers, control=control)
    return run_sweep(out_dir, runs, executor, control)

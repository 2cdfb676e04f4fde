"""``ros2 run experiment_manager sweep``: one run or a grid of runs, resumable.

Every run executes in a worker process of its own ROS domain, so parallel runs (``--jobs``)
cannot hear each other and a crashed run cannot take the sweep down. Rows are appended and
flushed to DIR/results.csv and DIR/results.sqlite as each run ends; re-running the same
command skips the runs already in DIR.

The terminal shows progress only: each run's node logs go to DIR/logs/<run_id>/ (``--verbose``
shows them on the terminal as well).
"""
from __future__ import annotations

import argparse
import multiprocessing
import os
import queue as queue_module
import shutil
import sys
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Optional

from experiment_manager.cli_flags import add_bool_flag, parse_args_with_bool_flags
from experiment_manager.sweep_config import (
    SweepConfigError,
    add_sweep_arguments,
    expand_grid,
    load_sweep,
    overrides_from_args,
)

POLL_S = 0.5  # how often the sweep refreshes the running runs' bars
_worker_domain: Optional[int] = None
_worker_lease = None  # the worker's DomainLease, held (its lock file locked) for the worker's life
_worker_progress = None  # queue of (run_id, simulated seconds) to the sweep process


def _init_worker(domain_base: int, progress_queue=None) -> None:
    global _worker_domain, _worker_lease, _worker_progress
    # A killed sweep must leave no worker behind: an orphan would finish its run in its ROS
    # domain and keep the domain's lease while it does.
    from experiment_manager.domain_lease import DomainLease
    from experiment_manager.runner import _die_with_parent

    _die_with_parent()
    # Leased, not counted: a second sweep on this host (or a dask worker) must not get the
    # same domain, or its arena's /clock reaches this run's robots.
    _worker_lease = DomainLease(domain_base)
    _worker_domain = _worker_lease.acquire()
    _worker_progress = progress_queue


def _progress_reporter(run_id: str):
    if _worker_progress is None:
        return None
    return lambda sim_time_s: _worker_progress.put((run_id, sim_time_s))


class _CancelWatch:
    """``should_stop`` of a run: whether the control file lists it as cancelled (read at most
    every POLL_S, so a running run can be stopped from the dashboard or ``sweep --cancel``)."""

    def __init__(self, control: Optional[str], run_id: str) -> None:
        from experiment_manager.dashboard.status import SweepControl

        self._control = SweepControl(control, warn=lambda _text: None) if control else None
        self._run_id = run_id
        self._next = 0.0

    def __call__(self) -> bool:
        if self._control is None or time.monotonic() < self._next:
            return False
        self._next = time.monotonic() + POLL_S
        return self._run_id in self._control.poll()[1]


def execute_run(run, out_dir: str, domain_id: Optional[int] = None, verbose: bool = False,
                foxglove_port: Optional[int] = None, control: Optional[str] = None) -> dict:
    """Run one RunSpec and return its result row (runs in a worker process).

    The nodes' output goes to DIR/logs/<run_id>/; ``verbose`` also echoes it to the terminal.
    The run is stopped past ``run.max_wall_s`` (RunTimedOut) or once ``control`` lists it as
    cancelled (RunCancelled).
    """
    from experiment_manager.run_logs import run_log_dir
    from experiment_manager.run_plan import plan_run
    from experiment_manager.runner import RunFailed, RunTimedOut, run_composed, run_isolated

    domain = _worker_domain if domain_id is None else domain_id
    run_dir = Path(out_dir) / "runs" / run.run_id
    if run_dir.exists():
        shutil.rmtree(run_dir)  # a half-finished earlier attempt: start clean, deterministically
    run_dir.mkdir(parents=True)
    log_dir = run_log_dir(Path(out_dir), run.run_id)
    if log_dir.exists():
        shutil.rmtree(log_dir)  # logs of an earlier sweep's attempt (both attempts of this one stay)
    log_dir.mkdir(parents=True)
    on_progress = _progress_reporter(run.run_id)
    from experiment_manager.secret import load_or_create_secret

    # every key of the run is derived from DIR/secret.key (0600), never from the seed
    plan = plan_run(run, state_dir=str(run_dir), secret=load_or_create_secret(out_dir))
    recorder = None
    extra = None
    if run.record:
        from experiment_manager.recorder import make_recorder_factory

        recorder, extra = make_recorder_factory(run, plan, Path(out_dir) / "bags" / run.run_id)
    if foxglove_port is not None:  # --foxglove: this worker serves its runs, one after the other
        from experiment_manager.foxglove_bridge import sweep_extra_nodes

        extra = sweep_extra_nodes(run, plan, foxglove_port, extra)
    from experiment_manager.dashboard.live_feed import LiveFeed

    live = LiveFeed(run, plan, out_dir, extra)  # DIR/live/<run_id>.json, for the dashboard
    extra = live.extra_nodes
    limits = {"wall_limit_s": getattr(run, "max_wall_s", None), "should_stop": _CancelWatch(control, run.run_id)}
    for attempt in (1, 2):
        try:
            if run.isolation == "process":
                outcome = run_isolated(plan, domain, run_dir, log_dir=log_dir, extra_nodes=extra, echo=verbose,
                                       on_progress=on_progress, **limits)
            else:
                outcome = run_composed(plan, domain, run_dir, extra_nodes=extra, log_dir=log_dir, echo=verbose,
                                       on_progress=on_progress, **limits)
            break
        except RunFailed as exc:
            # A node that failed to start (DDS set-up under heavy load) is retried once from
            # scratch; the run is deterministic, so a retry cannot change its result (nor
            # would it end in time where it just did not).
            if attempt == 2 or isinstance(exc, RunTimedOut):
                raise
            print(f"sweep: run {run.run_id}: {exc}; retrying once (logs: {log_dir})", file=sys.stderr)
            shutil.rmtree(run_dir)
            run_dir.mkdir(parents=True)
    if recorder is not None:
        recorder.close(outcome)
    live.finish(outcome)
    _write_trajectory(Path(out_dir) / "trajectories" / f"{run.run_id}.csv", outcome)
    _write_snapshot(Path(out_dir) / "snapshots" / f"{run.run_id}.json", run, plan, outcome)
    from experiment_manager.result_row import result_row

    return result_row(run, plan, outcome)


def _write_trajectory(path: Path, outcome) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = ["tick,time_s,robot_id,opinion"]
    lines += [f"{tick},{tick / 10:.1f},{rid},{op}" for tick, rid, op in outcome.trajectory]
    path.write_text("\n".join(lines) + "\n")


def _write_snapshot(path: Path, run, plan, outcome) -> None:
    """The floor (regenerated from the run's seed, as the arena made it) and the final poses."""
    import json

    from arena_sim.config import ArenaConfig
    from arena_sim.tiles import TileMap
    from experiment_manager.run_plan import arena_config_kwargs

    config = ArenaConfig(**arena_config_kwargs(plan))
    tiles = TileMap.from_config(config)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({
        "run_id": run.run_id, "time_s": outcome.time_s, "size_m": config.arena_size_m, "origin": "corner",
        "tiles": [[int(v) for v in row] for row in tiles.grid], "poses": outcome.final_poses}))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ros2 run experiment_manager sweep",
        description="Run one collective-perception experiment or a grid of them over ROS 2.")
    parser.add_argument("--config", metavar="FILE.yaml", help="sweep file (flags override its keys)")
    add_sweep_arguments(parser)
    add_bool_flag(parser, "--verbose", dest="verbose", default=False,
                  help="also show the nodes' logs on the terminal (they always go to DIR/logs/<run_id>/)")
    parser.add_argument("--control", metavar="FILE.json", default=None,
                        help="read pause/resume and cancelled runs from this file (the dashboard writes "
                             "it): a cancelled queued run is dropped, a cancelled running run stopped")
    parser.add_argument("--cancel", metavar="RUN_ID", action="append", default=None,
                        help="with --control FILE: cancel this queued or running run of the sweep that reads "
                             "FILE (repeatable), then exit; nothing runs")
    parser.add_argument("--dry-run", action="store_true",
                        help="start nothing, write nothing: print how many of the grid's runs --out "
                             "already holds, what is left per approach and rule, and its projected "
                             "wall time at --jobs (from the recorded runs' wall_s)")
    parser.add_argument("--executor", choices=("local", "dask"), default="local",
                        help="local: --jobs worker processes here (default); dask: the runs on a "
                             "dask.distributed cluster (--scheduler)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT", default=None,
                        help="the dask scheduler's address (with --executor dask)")
    from experiment_manager.foxglove_bridge import add_foxglove_arguments

    add_foxglove_arguments(parser, "each run as it runs")
    return parser


def main(argv=None) -> int:
    from rclpy.utilities import remove_ros_args

    argv = remove_ros_args(sys.argv if argv is None else argv)[1:]
    args = parse_args_with_bool_flags(build_parser(), argv)
    if args.cancel:
        return _cancel(args.control, args.cancel)
    try:
        spec = load_sweep(args.config, overrides_from_args(args), allow_profile_path=True)
        runs = expand_grid(spec)
    except (SweepConfigError, FileNotFoundError) as exc:
        print(f"sweep: {exc}", file=sys.stderr)
        return 2
    single = len(runs) == 1
    runs = [r if r.record is not None else _with_record(r, single) for r in runs]
    try:
        _preflight(runs)
    except ValueError as exc:  # every component's config error is a ValueError naming key and value
        print(f"sweep: {exc}", file=sys.stderr)
        return 2
    if args.dry_run:
        return _dry_run(spec, runs)
    if args.executor == "dask" or args.scheduler is not None:
        return _run_on_dask(args, spec, runs)
    from experiment_manager.foxglove_bridge import FoxgloveServeError, sweep_port

    try:  # --foxglove: refused with --jobs > 1 and on a busy port, before any run starts
        foxglove_port = sweep_port(args.foxglove, args.foxglove_port, min(spec.jobs, len(runs)))
    except FoxgloveServeError as exc:
        print(f"sweep: {exc}", file=sys.stderr)
        return 2
    if foxglove_port is not None:
        print(f"sweep: Foxglove WebSocket on ws://127.0.0.1:{foxglove_port} (each run appears there as it starts)")
    return _run_all(spec, runs, verbose=bool(args.verbose), foxglove_port=foxglove_port,
                    control=args.control)


def _cancel(control: Optional[str], run_ids) -> int:
    """``--cancel RUN_ID --control FILE``: the sweep reading FILE drops or stops those runs."""
    from experiment_manager.dashboard.status import ControlWriter
    from experiment_manager.dashboard.views import RUN_ID
    from experiment_manager.user_yaml import excerpt

    if not control:
        print("sweep: --cancel: needs --control FILE, the control file of the running sweep", file=sys.stderr)
        return 2
    for run_id in run_ids:
        if not RUN_ID.match(run_id):
            print(f"sweep: --cancel: invalid value {excerpt(run_id)}: not a run id", file=sys.stderr)
            return 2
    writer = ControlWriter(control)
    for run_id in run_ids:
        writer.cancel(run_id)
        print(f"sweep: asked the sweep reading {control} to cancel {run_id}")
    return 0


def _dry_run(spec, runs) -> int:
    """--dry-run: the plan against the results directory, read only (nothing is created)."""
    from experiment_manager.results import read_results
    from experiment_manager.sweep_estimate import estimate_sweep, format_estimate

    out_dir = Path(spec.out)
    rows = []
    if out_dir.is_dir():
        try:
            rows = read_results(out_dir)
        except FileNotFoundError:
            rows = []  # a directory with no results yet
        except Exception as exc:  # a corrupt store: say so, as a sweep would on start
            print(f"sweep: cannot read the results in {out_dir}: {exc}", file=sys.stderr)
            return 2
    sys.stdout.write(format_estimate(estimate_sweep(runs, rows, spec.jobs), str(out_dir)))
    return 0


def _run_on_dask(args, spec, runs) -> int:
    """--executor dask: the grid on a dask.distributed cluster (experiment_manager.dask_executor)."""
    from experiment_manager.dask_executor import DaskExecutorError, check_scheduler_address, run_sweep_on_dask

    try:
        if args.executor != "dask":
            raise DaskExecutorError("--scheduler needs --executor dask")
        if args.foxglove:
            raise DaskExecutorError("--foxglove serves runs from this machine; it does not go with --executor dask")
        scheduler = check_scheduler_address(args.scheduler)
        return run_sweep_on_dask(spec, runs, scheduler, verbose=bool(args.verbose), control=args.control)
    except DaskExecutorError as exc:
        print(f"sweep: {exc}", file=sys.stderr)
        return 2


def _preflight(runs) -> None:
    """Every setting's node configuration checked, before any run starts. A setting's
    repetitions differ only in their seed, so its first repetition stands for all of them."""
    from experiment_manager.run_plan import check_plan, plan_run

    checked: set = set()
    for run in runs:
        if run.repetition != 0:
            continue
        try:
            check_plan(plan_run(run, derive_keys=False), checked)
        except ValueError as exc:
            raise ValueError(f"run {run.run_id}: {exc}") from exc


def _with_record(run, single: bool):
    import dataclasses

    return dataclasses.replace(run, record=single)


def _run_all(spec, runs, verbose: bool = False, foxglove_port: Optional[int] = None,
             control: Optional[str] = None) -> int:
    from experiment_manager.dashboard.status import ProgressWithStatus, SweepControl, SweepStatus
    from experiment_manager.progress import Progress
    from experiment_manager.results import ResultStore
    from experiment_manager.runner import RunCancelled
    from experiment_manager.stats import format_summary_table, summarize

    out_dir = Path(spec.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    from experiment_manager.secret import load_or_create_secret

    load_or_create_secret(out_dir)  # created once here, before any worker reads it
    failures = 0
    with ResultStore(out_dir) as store:
        done = store.completed_run_ids()
        todo = [r for r in runs if r.run_id not in done]
        if len(todo) < len(runs):
            print(f"sweep: resuming in {out_dir}: {len(runs) - len(todo)} of {len(runs)} runs already done")
        jobs = max(1, min(spec.jobs, len(todo) or 1))
        base = int(os.environ.get("ROS_DOMAIN_ID", "0"))
        ctx = multiprocessing.get_context("spawn")
        sim_times = ctx.Queue()
        with Progress(total=len(runs), done_already=len(runs) - len(todo)) as progress, \
                ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_init_worker,
                                    initargs=(base, sim_times)) as pool:
            status = SweepStatus(out_dir, runs, done)  # DIR/sweep-status.json, for the dashboard
            progress = ProgressWithStatus(progress, status)
            sweep_control = SweepControl(control) if control else None
            pending = {}
            queue = list(todo)
            while queue or pending:
                if sweep_control is not None:
                    queue = _apply_control(sweep_control, queue, status)
                while queue and len(pending) < jobs and not status.paused:
                    run = queue.pop(0)
                    pending[pool.submit(execute_run, run, str(out_dir), None, verbose, foxglove_port, control)] = run
                    progress.started(run.run_id, run.max_time)
                if not pending:  # paused with nothing running
                    time.sleep(POLL_S)
                    continue
                finished, _ = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
                _show_sim_times(progress, sim_times)
                for fut in finished:
                    run = pending.pop(fut)
                    try:
                        row = fut.result()
                    except RunCancelled as exc:  # stopped on request: not a failure, not retried
                        progress.run_cancelled(run.run_id, f"sweep: {exc}")
                        continue
                    except Exception as exc:  # one broken run must not lose the others
                        failures += 1
                        progress.run_failed(run.run_id, f"sweep: run {run.run_id} failed: {exc} "
                                                        f"(logs: {out_dir / 'logs' / run.run_id})")
                        _log_failure(out_dir, run, exc)
                        continue
                    store.append(row)
                    progress.advance(row)
        rows = [r for r in store.rows() if r["run_id"] in {x.run_id for x in runs}]
    status.finish()
    print()
    print(format_summary_table(summarize(rows)))
    print(f"\nresults: {out_dir / 'results.csv'} ({len(rows)} runs)")
    if failures:
        print(f"sweep: {failures} run(s) failed; see {out_dir / 'failures.log'}; re-run the same command to retry them",
              file=sys.stderr)
        return 1
    return 0


def _apply_control(control, queue, status) -> list:
    """--control: pause or resume starting queued runs; drop the cancelled ones from the queue."""
    paused, cancelled = control.poll()
    status.set_paused(paused)
    kept = []
    for run in queue:
        if run.run_id in cancelled:
            status.cancelled(run.run_id)
        else:
            kept.append(run)
    return kept


def _show_sim_times(progress, sim_times) -> None:
    """Hand every (run_id, simulated seconds) the workers reported since last time to the bars."""
    while True:
        try:
            run_id, sim_time_s = sim_times.get_nowait()
        except queue_module.Empty:
            return
        progress.running(run_id, sim_time_s)


def _log_failure(out_dir: Path, run, exc: BaseException) -> None:
    with open(out_dir / "failures.log", "a") as fh:
        fh.write(f"{time.strftime('%Y-%m-%dT%H:%M:%S')} {run.run_id}: {exc!r}\n")
        fh.write("".join(traceback.format_exception(exc)))


if __name__ == "__main__":
    sys.exit(main())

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
import sys
from pathlib import Path
from typing import Optional

from experiment_manager.live.foxglove_bridge import (
    FoxgloveObserver,
    FoxgloveServeError,
    add_foxglove_arguments,
    sweep_port,
)
from experiment_manager.results.store import read_results
from experiment_manager.spec.arguments import add_sweep_arguments, overrides_from_args
from experiment_manager.spec.errors import SweepConfigError
from experiment_manager.spec.flags import add_bool_flag, parse_args_with_bool_flags
from experiment_manager.spec.grid import expand_grid
from experiment_manager.spec.keys import RUN_ID
from experiment_manager.spec.load import load_sweep
from experiment_manager.spec.user_yaml import excerpt
from experiment_manager.sweep.estimate import estimate_sweep, format_estimate
from experiment_manager.sweep.local import run_local
from experiment_manager.sweep.prepare import preflight, with_record
from experiment_manager.sweep.status import ControlWriter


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
    add_foxglove_arguments(parser, "each run as it runs")
    return parser


def main(argv=None) -> int:
    from rclpy.utilities import remove_ros_args  # rclpy is heavy: loaded only when the command runs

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
    runs = [r if r.record is not None else with_record(r, single) for r in runs]
    try:
        preflight(runs)
    except ValueError as exc:  # every component's config error is a ValueError naming key and value
        print(f"sweep: {exc}", file=sys.stderr)
        return 2
    if args.dry_run:
        return _dry_run(spec, runs)
    if args.executor == "dask" or args.scheduler is not None:
        return _run_on_dask(args, spec, runs)
    try:  # --foxglove: refused with --jobs > 1 and on a busy port, before any run starts
        foxglove_port = sweep_port(args.foxglove, args.foxglove_port, min(spec.jobs, len(runs)))
    except FoxgloveServeError as exc:
        print(f"sweep: {exc}", file=sys.stderr)
        return 2
    if foxglove_port is not None:
        print(f"sweep: Foxglove WebSocket on ws://127.0.0.1:{foxglove_port} (each run appears there as it starts)")
    return run_local(spec, runs, verbose=bool(args.verbose), observers=_observers(foxglove_port), control=args.control)


def _observers(foxglove_port: Optional[int]) -> tuple:
    """What watches each run: the Foxglove bridge (``--foxglove``), then the dashboard's live feed."""
    from experiment_manager.live.feed import live_feed_observer  # an rclpy node: loaded only for a sweep

    return ((FoxgloveObserver(foxglove_port),) if foxglove_port is not None else ()) + (live_feed_observer,)


def _cancel(control: Optional[str], run_ids) -> int:
    """``--cancel RUN_ID --control FILE``: the sweep reading FILE drops or stops those runs."""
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
    """--executor dask: the grid on a dask.distributed cluster (experiment_manager.sweep.dask)."""
    # dask.distributed is heavy: loaded only for --executor dask
    from experiment_manager.sweep.dask import DaskExecutorError, check_scheduler_address, run_sweep_on_dask

    try:
        if args.executor != "dask":
            raise DaskExecutorError("--scheduler needs --executor dask")
        if args.foxglove:
            raise DaskExecutorError("--foxglove serves runs from this machine; it does not go with --executor dask")
        scheduler = check_scheduler_address(args.scheduler)
        return run_sweep_on_dask(spec, runs, scheduler, verbose=bool(args.verbose), control=args.control,
                                 observers=_observers(None))
    except DaskExecutorError as exc:
        print(f"sweep: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

"""Wall time of a whole sweep (default ``config/sweeps/thesis.yaml``, 720 runs) with ``--jobs 2``,
projected from a measured, stratified subset of its runs.

The grid's cells are its (approach, rule, difficulty) settings; every cell holds
``repetitions`` runs that differ only in their seed.

  --cells all   one run (repetition 0) of every cell, measured with the real sweep runner
                at --jobs; each grid run is projected from its own cell's run
  --cells N     N runs, spread evenly over the approaches (the stratum that decides the cost:
                chain or not, and which engine), each approach's cells drawn at random with
                --seed; each grid run is projected from its approach's measured mean

The subset runs through the sweep's own ``execute_run`` in --jobs spawned worker processes
(each in its own ROS domain, as ``sweep --jobs`` does); a run's "slot" is the wall time of its
whole ``execute_run`` (start-up, the run, shutdown, its files), so parallel runs slow each other
as in the sweep; the projection is the sum of the grid runs' slots over --jobs. The seeds' spread
inside a cell is not measured (one run per cell), nor are the cell differences inside an
approach with --cells N: the smaller N, the rougher the figure. The machine's load
average is printed: under load every figure is high.

    python bench/sweep_time.py [--config config/sweeps/thesis.yaml] [--jobs 2] [--cells 3|all] [--seed 0]
                               [--approach pow]   # that approach's runs only
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import random
import statistics
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def cell_of(run) -> tuple:
    return (run.approach, run.rule, run.difficulty)


def choose_subset(grid, cells_arg: str, seed: int):
    """(runs to measure, description): one run per cell, or N spread over the approaches."""
    firsts = {}
    for run in grid:  # the grid's order: the first run of a cell is its repetition 0
        firsts.setdefault(cell_of(run), run)
    if cells_arg == "all":
        return list(firsts.values()), f"one run (repetition 0) of each of the {len(firsts)} cells"
    n = int(cells_arg)
    if n < 1:
        raise SystemExit("--cells: expected 'all' or a number >= 1")
    by_approach = defaultdict(list)
    for cell, run in firsts.items():
        by_approach[cell[0]].append(run)
    rng = random.Random(seed)
    pools = {a: rng.sample(runs, len(runs)) for a, runs in sorted(by_approach.items())}
    chosen = []
    approaches = sorted(pools)
    i = 0
    while len(chosen) < n and any(pools.values()):
        pool = pools[approaches[i % len(approaches)]]
        if pool:
            chosen.append(pool.pop())
        i += 1
    return chosen, (f"{len(chosen)} runs spread over the approaches {', '.join(approaches)}, "
                    f"cells drawn with seed {seed}; grid runs projected from their approach's mean")


def _timed_execute(run, out_dir: str):
    """In a worker: one run as the sweep runs it; (row, wall seconds of the whole execute_run)."""
    from experiment_manager.sweep.worker import execute_run

    t0 = time.monotonic()
    row = execute_run(run, out_dir)
    return row, time.monotonic() - t0


def measure(runs, out: Path, jobs: int):
    """{run_id: (row, slot seconds)} and the wall time of the whole subset."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    from experiment_manager.run.secret import load_or_create_secret
    from experiment_manager.sweep.worker import init_worker

    out.mkdir(parents=True, exist_ok=True)
    load_or_create_secret(out)
    ctx = multiprocessing.get_context("spawn")
    base = int(os.environ.get("ROS_DOMAIN_ID", "0"))  # each worker leases a free domain from here
    results = {}
    t0 = time.monotonic()
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=init_worker,
                             initargs=(base, None)) as pool:
        futures = {pool.submit(_timed_execute, run, str(out)): run for run in runs}
        for fut in as_completed(futures):
            run = futures[fut]
            try:
                results[run.run_id] = fut.result()
            except Exception as exc:  # reported, and no projection
                print(f"  {run.run_id}: failed: {exc}", flush=True)
                continue
            row, slot = results[run.run_id]
            print(f"  {run.run_id}: {slot:7.1f} s slot, {row['sim_time_s']} simulated s, {row['end_reason']}",
                  flush=True)
    return results, time.monotonic() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=str(ROOT / "config" / "sweeps" / "thesis.yaml"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--cells", default="3", help="'all' (one run per cell) or a number of runs")
    ap.add_argument("--seed", type=int, default=0, help="which cells --cells N draws")
    ap.add_argument("--approach", default=None,
                    help="only these approaches' cells (comma-separated): measured and projected, the rest of "
                         "the grid left out of the figure (to re-measure one approach after a change to it)")
    ap.add_argument("--keep", metavar="DIR", default=None,
                    help="write the runs' files into DIR (kept) instead of a temp dir")
    args = ap.parse_args(argv)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

    from experiment_manager.spec.grid import expand_grid
    from experiment_manager.spec.load import load_sweep
    from experiment_manager.sweep.progress import format_duration

    spec = load_sweep(args.config, {})
    grid = expand_grid(spec)
    whole = len(grid)
    if args.approach:
        wanted = set(args.approach.split(","))
        unknown = wanted - {r.approach for r in grid}
        if unknown:
            raise SystemExit(f"--approach: {', '.join(sorted(unknown))} not in {args.config}")
        grid = [r for r in grid if r.approach in wanted]
    subset, how = choose_subset(grid, args.cells, args.seed)
    if args.approach:
        how += f"; only the {len(grid)} of {whole} runs of {', '.join(sorted(wanted))}"
    cells = len({cell_of(r) for r in grid})
    print(f"sweep-time bench: {args.config}: {whole} runs, {len(grid)} of them in {cells} cells; "
          f"measuring {how}; --jobs {args.jobs}; {os.cpu_count()} cores "
          f"(load average %.2f %.2f %.2f)" % os.getloadavg(), flush=True)
    with tempfile.TemporaryDirectory(prefix="poi-sweep-time-") as tmp:
        runs = [dataclasses.replace(r, record=False) for r in subset]
        results, measured_wall = measure(runs, Path(args.keep or tmp), args.jobs)
    missing = [r.run_id for r in subset if r.run_id not in results]
    if missing:
        print(f"sweep-time bench: {len(missing)} measured run(s) failed ({', '.join(missing)}); no projection")
        return 1
    rows = {run_id: row for run_id, (row, _) in results.items()}
    slot = {run_id: s for run_id, (_, s) in results.items()}
    by_cell = {cell_of(r): slot[r.run_id] for r in subset}
    by_approach = defaultdict(list)
    for r in subset:
        by_approach[r.approach].append(slot[r.run_id])
    approach_mean = {a: statistics.fmean(v) for a, v in by_approach.items()}
    total = 0.0
    unmeasured = set()
    for run in grid:
        s = by_cell.get(cell_of(run)) if args.cells == "all" else approach_mean.get(run.approach)
        if s is None:
            unmeasured.add(run.approach)
            s = statistics.fmean(slot.values())  # an approach the subset missed: the overall mean
        total += s
    projected = total / args.jobs

    print(f"\n{'run':42} {'slot s':>8} {'wall_s':>8} {'sim_time_s':>10} {'end':>9}")
    for r in subset:
        row = rows[r.run_id]
        print(f"{r.run_id:42} {slot[r.run_id]:8.1f} {float(row['wall_s']):8.1f} {float(row['sim_time_s']):10.1f} "
              f"{row['end_reason']:>9}")
    print(f"\nmeasured: {len(subset)} runs in {format_duration(measured_wall)} wall with --jobs {args.jobs}")
    for a in sorted(approach_mean):
        print(f"  {a:9} mean slot {approach_mean[a]:8.1f} s over {len(by_approach[a])} run(s)")
    if unmeasured:
        print(f"  (no measured run of {', '.join(sorted(unmeasured))}: projected with the overall mean)")
    print(f"projection: {len(grid)} runs with --jobs {args.jobs}: {format_duration(projected)} "
          f"({projected / 3600:.2f} h) -- from {how} (load average %.2f %.2f %.2f)" % os.getloadavg())
    return 0


if __name__ == "__main__":
    sys.exit(main())

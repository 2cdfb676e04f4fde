"""Real-time factor of whole runs: simulated seconds per wall-clock second, start-up apart.

Every (robots, approach, isolation) setting runs once over real DDS for ``--sim-time``
simulated seconds (consensus does not end it early) and prints one row of one table:

  ticking   wall seconds from the arena's first tick to the end (what the factor divides by)
  x real    simulated seconds / ticking seconds
  start-up  the rest of the run's wall time: node creation, discovery, enrollment, key files,
            chain genesis, shutdown

Issue 11's goals (20 robots, DC, 0.52): classical >= 50x, PoI >= 20x, PoW >= 10x; 100 robots:
classical >= 20x, PoI >= 2x. The machine may be shared: the load average is printed on each
row, and figures taken under load are low.

    python bench/realtime.py [--robots 10,20,50,100] [--approach classical,pow,poi,poa]
                             [--isolation composed,process] [--sim-time 60]
                             [--process-max-robots 20] [--rule dc] [--difficulty 0.52]
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _tree  # noqa: E402,F401  (the source tree's packages, here and in node processes)


def _ints(text: str):
    return [int(x) for x in text.split(",") if x.strip()]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--robots", default="10,20,50,100", help="swarm sizes, comma-separated")
    parser.add_argument("--sim-time", type=float, default=60.0, help="simulated seconds per run (no early stop)")
    parser.add_argument("--approach", default="classical,pow,poi,poa")
    parser.add_argument("--isolation", default="composed,process")
    parser.add_argument("--process-max-robots", type=int, default=20,
                        help="process isolation only up to this many robots (one OS process per robot); 0: all")
    parser.add_argument("--rule", default="dc")
    parser.add_argument("--difficulty", type=float, default=0.52)
    args = parser.parse_args(argv)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

    from experiment_manager.domain_lease import DomainLease
    from experiment_manager.run_plan import plan_run
    from experiment_manager.runner import RunFailed, run_composed, run_isolated
    from experiment_manager.sweep_config import expand_grid, load_sweep

    print(f"realtime bench: {args.rule}, difficulty {args.difficulty}, {args.sim_time:.0f} simulated s per run, "
          f"{os.cpu_count()} cores")
    hdr = (f"{'robots':>6} {'approach':9} {'isolation':9} | {'sim s':>6} {'ticking s':>9} {'x real':>7} | "
           f"{'start-up s':>10} | load average (1/5/15 min)")
    print(hdr)
    print("-" * len(hdr), flush=True)
    base = int(os.environ.get("ROS_DOMAIN_ID", "120"))
    for robots in _ints(args.robots):
        for approach in args.approach.split(","):
            for isolation in args.isolation.split(","):
                if isolation == "process" and args.process_max_robots and robots > args.process_max_robots:
                    continue
                spec = load_sweep(None, {"robots": robots, "rule": args.rule, "difficulty": args.difficulty,
                                         "approach": approach, "max_time": args.sim_time, "isolation": isolation})
                plan = plan_run(expand_grid(spec)[0])
                plan.arena["stop_on_consensus"] = False  # benchmark the full simulated span
                runner = run_isolated if isolation == "process" else run_composed
                with tempfile.TemporaryDirectory() as tmp, DomainLease(base) as domain:
                    (Path(tmp) / "logs").mkdir()
                    t0 = time.monotonic()
                    try:
                        outcome = runner(plan, domain, Path(tmp), log_dir=Path(tmp) / "logs", echo=False)
                    except RunFailed as exc:  # e.g. slower than the runner's wall-clock limit: a figure too
                        print(f"{robots:6d} {approach:9} {isolation:9} | failed after {time.monotonic() - t0:.0f} s: "
                              f"{exc} | " + "%.1f %.1f %.1f" % os.getloadavg(), flush=True)
                        continue
                    total = time.monotonic() - t0
                load = "%.1f %.1f %.1f" % os.getloadavg()
                print(f"{robots:6d} {approach:9} {isolation:9} | {outcome.time_s:6.0f} {outcome.wall_s:9.2f} "
                      f"{outcome.time_s / outcome.wall_s:7.1f} | {total - outcome.wall_s:10.2f} | {load}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

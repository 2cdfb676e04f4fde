"""Real-time factor of whole runs: simulated seconds per wall-clock second.

Default: 20 robots, DC, difficulty 0.52, classical, composed and process isolation, plus
the blockchain approaches (composed). Prints one line per setting. Goal: classical composed
>= 50x, PoI >= 10x, PoW >= 5x.

    python bench/realtime.py [--robots 20] [--sim-time 120] [--approach classical,poi,pow,poa]
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--robots", type=int, default=20)
    parser.add_argument("--sim-time", type=float, default=120.0, help="simulated seconds per run (no early stop)")
    parser.add_argument("--approach", default="classical,poi,pow,poa")
    parser.add_argument("--isolation", default="composed,process")
    parser.add_argument("--rule", default="dc")
    parser.add_argument("--difficulty", type=float, default=0.52)
    args = parser.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

    from experiment_manager.run_plan import plan_run
    from experiment_manager.runner import run_composed, run_isolated
    from experiment_manager.sweep_config import expand_grid, load_sweep

    print(f"realtime bench: {args.robots} robots, {args.rule}, difficulty {args.difficulty}, "
          f"{args.sim_time:.0f} simulated s per run, {os.cpu_count()} cores")
    domain = 120
    for approach in args.approach.split(","):
        for isolation in args.isolation.split(","):
            if approach != "classical" and isolation == "process":
                continue  # one process per robot chain: measured separately when needed
            spec = load_sweep(None, {"robots": args.robots, "rule": args.rule, "difficulty": args.difficulty,
                                     "approach": approach, "max_time": args.sim_time, "isolation": isolation})
            run = expand_grid(spec)[0]
            plan = plan_run(run)
            # Benchmark the full simulated span: consensus must not end the run early.
            plan.arena["stop_on_consensus"] = False
            with tempfile.TemporaryDirectory() as tmp:
                from pathlib import Path

                t0 = time.monotonic()
                runner = run_isolated if isolation == "process" else run_composed
                outcome = runner(plan, domain, Path(tmp))
                total = time.monotonic() - t0
            domain += 1
            print(f"  {approach:9s} {isolation:8s} sim {outcome.time_s:7.1f} s  ticking {outcome.wall_s:7.2f} s wall  "
                  f"-> {outcome.time_s / outcome.wall_s:7.1f}x real time   (with start-up {total:6.2f} s)")
            sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""How much slower a lossy radio makes a run: consensus time at radio_loss 0 / 10 / 20 / 30 %.

Every (approach, loss, seed) runs once over real DDS (composed, one ROS domain) and the
table gives per approach and loss: runs, runs that reached consensus, correct ones, the
median simulated consensus time of the consensus runs and its ratio to the lossless
median (the same seeds, so the same floors and walks). Simulated time does not depend on
the machine; the wall seconds are printed only to say what the figures cost.

    python bench/radio_loss.py [--approach classical,poi] [--loss 0,0.1,0.2,0.3]
                               [--seeds 1,2,3] [--robots 6] [--rule dc] [--max-time 1500]
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path


def _floats(text: str):
    return [float(x) for x in text.split(",") if x.strip()]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--approach", default="classical,poi")
    parser.add_argument("--loss", default="0,0.1,0.2,0.3", help="radio loss probabilities, 0 first")
    parser.add_argument("--seeds", default="1,2,3")
    parser.add_argument("--robots", type=int, default=6)
    parser.add_argument("--rule", default="dc")
    parser.add_argument("--difficulty", type=float, default=0.52)
    parser.add_argument("--comm-range", type=float, default=0.5)
    parser.add_argument("--max-time", type=float, default=1500.0)
    parser.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0")) or 90)
    args = parser.parse_args(argv)

    from experiment_manager.results.store import row_from_run
    from experiment_manager.run.outcome import outcome_columns
    from experiment_manager.run.plan import plan_run
    from experiment_manager.run.runner import run_composed
    from experiment_manager.spec.grid import expand_grid
    from experiment_manager.spec.load import load_sweep

    losses = _floats(args.loss)
    seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    print(f"{'approach':9} {'loss':>5} {'runs':>4} {'consensus':>9} {'correct':>7} {'median_t_s':>10} "
          f"{'x lossless':>10} {'wall_s':>7}")
    for approach in args.approach.split(","):
        lossless = None
        for loss in losses:
            times, consensus, correct, wall = [], 0, 0, 0.0
            for seed in seeds:
                run = expand_grid(load_sweep(None, {
                    "approach": approach, "rule": args.rule, "robots": args.robots, "seed": seed,
                    "difficulty": args.difficulty, "comm_range": args.comm_range, "radio_loss": loss,
                    "max_time": args.max_time, "repetitions": 1, "record": False}))[0]
                started = time.monotonic()
                with tempfile.TemporaryDirectory(prefix="radio-loss-") as tmp:
                    row = row_from_run(run, **outcome_columns(run_composed(plan_run(run), args.domain, Path(tmp))))
                wall += time.monotonic() - started
                if row["end_reason"] == "consensus":
                    consensus += 1
                    times.append(float(row["consensus_time_s"]))
                correct += bool(row["correct"])
            median = statistics.median(times) if times else None
            if loss == 0.0:
                lossless = median
            ratio = f"{median / lossless:.2f}" if median and lossless else "-"
            print(f"{approach:9} {loss:5.2f} {len(seeds):4d} {consensus:9d} {correct:7d} "
                  f"{median if median is not None else float('nan'):10.1f} {ratio:>10} {wall:7.0f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

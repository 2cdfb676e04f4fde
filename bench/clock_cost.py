"""Cost of one clock read right after some work, per clock.

Why the chain's stage timers use ``time.perf_counter``: on the Firecracker VMs this project
runs on, a CPU-clock read (CLOCK_THREAD_CPUTIME_ID / CLOCK_PROCESS_CPUTIME_ID) costs time in
proportion to the work done since the previous read, while the wall clocks stay at a fraction
of a microsecond. Prints microseconds per read after 3 amounts of pure-Python work.

    python bench/clock_cost.py [--reads 500]
"""
from __future__ import annotations

import argparse
import resource
import time

CLOCKS = {
    "time.perf_counter": time.perf_counter,
    "time.monotonic": time.monotonic,
    "time.thread_time": time.thread_time,
    "time.process_time": time.process_time,
    "getrusage(RUSAGE_THREAD) (4 ms ticks)": lambda: resource.getrusage(resource.RUSAGE_THREAD),
}


def busy(n: int) -> int:
    s = 0
    for i in range(n):
        s += i * i
    return s


def read_cost_us(clock, work: int, reads: int) -> float:
    spent = 0.0
    for _ in range(reads):
        busy(work)
        t0 = time.perf_counter()
        clock()
        spent += time.perf_counter() - t0
    return spent / reads * 1e6


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--reads", type=int, default=500)
    args = parser.parse_args(argv)
    works = (300, 3000, 30000)
    work_us = []
    for n in works:
        t0 = time.perf_counter()
        busy(n)
        work_us.append((time.perf_counter() - t0) * 1e6)
    print("clock read cost, us per read, after pure-Python work of about "
          + ", ".join(f"{w:.0f} us" for w in work_us))
    print(f"{'clock':40} " + " ".join(f"{f'after {w:.0f} us':>14}" for w in work_us))
    for name, clock in CLOCKS.items():
        print(f"{name:40} " + " ".join(f"{read_cost_us(clock, n, args.reads):14.2f}" for n in works), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Bag size per simulated minute, plain and with zstd-compressed MCAP chunks, and what the
compression costs.

Each setting records one whole run (composed, real DDS, the recorder node in the run's
process) twice: ``--compression none`` and ``zstd``. Printed per run: storage bytes per
simulated minute (``bagio.bag_size_per_sim_minute``), the run's process CPU and wall time.
The run-to-run CPU difference is noisy (other processes, scheduling), so the cost of
compressing is also measured alone: the plain bag's messages written again by rosbags'
writer with and without zstd chunks (thread CPU, median of ``--repeat``); that difference over
the run's CPU is the figure the recorder's default follows (zstd when it is < 5 %).

    python bench/bags.py [--robots 10] [--approach classical,poi] [--sim-time 60] [--repeat 5]
"""
from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

COST_LIMIT = 0.05  # compress only when it costs < 5 % of run time


def _cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def record_run(approach: str, robots: int, sim_time: float, compression: str, out: Path, domain: int):
    from experiment_manager.bags.recorder import make_recorder_factory
    from experiment_manager.run.plan import plan_run
    from experiment_manager.run.runner import run_composed
    from experiment_manager.spec.grid import expand_grid
    from experiment_manager.spec.load import load_sweep

    spec = load_sweep(None, {"robots": robots, "rule": "dc", "difficulty": 0.52, "approach": approach,
                             "max_time": sim_time, "record": True})
    run = expand_grid(spec)[0]
    plan = plan_run(run)
    plan.arena["stop_on_consensus"] = False  # the full simulated span, the same for both
    recorder, extra = make_recorder_factory(run, plan, out / "bag", compression=compression)
    (out / "logs").mkdir(parents=True)
    c0, w0 = _cpu_s(), time.monotonic()
    outcome = run_composed(plan, domain, out / "state", extra_nodes=extra, log_dir=out / "logs", echo=False)
    recorder.close(outcome)
    return out / "bag", _cpu_s() - c0, time.monotonic() - w0


def rewrite_cpu_s(bag: Path, compression: str, target: Path) -> float:
    """Thread CPU of writing ``bag``'s messages into a new MCAP bag (with or without zstd chunks)."""
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

    from experiment_manager.bags import io as bagio

    with bagio.open_reader(bag) as reader:
        conns = list(reader.connections)
        messages = [(c.id, stamp, bytes(raw)) for c, stamp, raw in reader.messages()]
    t0 = time.thread_time()
    writer = Writer(target, version=9, storage_plugin=StoragePlugin.MCAP)
    if compression == "zstd":
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    writer.open()
    out = {c.id: writer.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data, rihs01=c.digest,
                                       typestore=None) for c in conns}
    for cid, stamp, raw in messages:
        writer.write(out[cid], stamp, raw)
    writer.close()
    return time.thread_time() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robots", type=int, default=10)
    ap.add_argument("--approach", default="classical,poi")
    ap.add_argument("--sim-time", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

    from experiment_manager.bags import io as bagio
    from experiment_manager.bags.recorder import DEFAULT_COMPRESSION
    from experiment_manager.run.domain_lease import DomainLease

    print(f"bag bench: {args.robots} robots, DC, 0.52, {args.sim_time:.0f} simulated s per run "
          f"(load average %.2f %.2f %.2f)" % os.getloadavg())
    hdr = (f"{'approach':9} {'chunks':6} | {'KiB/sim min':>11} {'messages':>8} | {'run CPU s':>9} {'run wall s':>10} | "
           f"{'zstd CPU s':>10} {'of run CPU':>10} | load")
    print(hdr)
    print("-" * len(hdr), flush=True)
    worst = 0.0
    base = int(os.environ.get("ROS_DOMAIN_ID", "120"))
    for approach in args.approach.split(","):
        with tempfile.TemporaryDirectory() as tmp:
            results = {}
            for compression in ("none", "zstd"):
                with DomainLease(base) as domain:
                    bag, cpu, wall = record_run(approach, args.robots, args.sim_time, compression,
                                                Path(tmp) / compression, domain)
                with bagio.open_reader(bag) as reader:
                    count = reader.message_count
                results[compression] = (bagio.bag_size_per_sim_minute(bag), count, cpu, wall)
            plain_bag = Path(tmp) / "none" / "bag"
            costs = []
            for i in range(args.repeat):
                zstd = rewrite_cpu_s(plain_bag, "zstd", Path(tmp) / f"rz{i}")
                none = rewrite_cpu_s(plain_bag, "none", Path(tmp) / f"rn{i}")
                costs.append(zstd - none)
            cost = max(0.0, statistics.median(costs))
            share = cost / min(results["none"][2], results["zstd"][2])  # the smaller run CPU: conservative
            worst = max(worst, share)
            load = "%.1f %.1f %.1f" % os.getloadavg()
            for compression, (per_min, count, cpu, wall) in results.items():
                extra = f"{cost:10.3f} {share * 100:9.2f}%" if compression == "zstd" else f"{'':10} {'':10}"
                print(f"{approach:9} {compression:6} | {per_min / 1024:11.1f} {count:8d} | {cpu:9.2f} {wall:10.2f} | "
                      f"{extra} | {load}", flush=True)
            ratio = results["none"][0] / results["zstd"][0]
            print(f"{approach:9} zstd chunks: {ratio:.1f}x smaller", flush=True)
    verdict = "zstd" if worst < COST_LIMIT else "none"
    print(f"\ncompression costs at most {worst * 100:.2f} % of a run's CPU -> default should be {verdict!r} "
          f"(limit {COST_LIMIT * 100:.0f} %); the recorder's default is {DEFAULT_COMPRESSION!r} "
          f"(POI_BAG_COMPRESSION=none|zstd overrides it)")
    return 0 if verdict == DEFAULT_COMPRESSION else 1


if __name__ == "__main__":
    sys.exit(main())

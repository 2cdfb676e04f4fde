"""``ros2 run experiment_manager calibrate`` -- our world against ARGoS, quantity by quantity.

    calibrate --argos TRACES_DIR --ours BAGS_DIR [--label ours] --csv OUT.csv
    calibrate --table OUT.csv [MORE.csv ...]

The first form reads the ARGoS runs' ``.trace`` files (``tools/thesis_reference/run.sh`` with
``BUILD=build_trace TRACE_DIR=...``) and our runs' bags (a sweep with ``--record`` and
``--set arena.observer_period_ticks=1``), computes every quantity of
:mod:`experiment_manager.calibration.metrics` per run, writes one row per run and prints the
table. ``--ours`` and ``--label`` may repeat (e.g. before and after a change). The second form
prints the table of committed rows.

Exit status: 0 fine, 2 an input is unusable (the message names it and why).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import List, Optional, Sequence

from experiment_manager.bags.io import BagError, find_bags
from experiment_manager.calibration.compare import (
    CalibrationError,
    calibration_row,
    format_table,
    read_rows,
    write_rows,
)
from experiment_manager.calibration.trace import TraceError, read_argos_trace, trace_from_bag

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ros2 run experiment_manager calibrate",
                                description="Compare our world with ARGoS on what sets consensus time.")
    p.add_argument("--argos", action="append", default=[], metavar="DIR_OR_TRACE",
                   help="ARGoS .trace files or directories of them")
    p.add_argument("--ours", action="append", default=[], metavar="BAGS",
                   help="a bag or a directory of bags (recorded with a pose every tick)")
    p.add_argument("--label", action="append", default=[], metavar="NAME",
                   help="the source name of each --ours in turn (default ours, ours-2, ...)")
    p.add_argument("--csv", metavar="OUT.csv", help="write one row per run")
    p.add_argument("--table", nargs="+", metavar="ROWS.csv", help="print the table of existing rows")
    return p


def _argos_files(paths: Sequence[str]) -> List[Path]:
    out: List[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            out += sorted(p.glob("*.trace"))
        elif p.exists():
            out.append(p)
        else:
            raise TraceError(p, "no such file or directory")
    return out


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.table:
            rows = [r for path in args.table for r in read_rows(path)]
            print(format_table(rows), end="")
            return 0
        if not args.argos or not args.ours:
            print("calibrate: give --argos and --ours (or --table ROWS.csv)", file=sys.stderr)
            return 2
        if len(args.label) > len(args.ours):
            print("calibrate: more --label than --ours", file=sys.stderr)
            return 2
        rows = []
        for path in _argos_files(args.argos):
            rows.append(calibration_row(read_argos_trace(path), "argos"))
        labels = list(args.label) + [f"ours-{i + 1}" if i else "ours" for i in range(len(args.label), len(args.ours))]
        for label, path in zip(labels, args.ours):
            bags = find_bags(path)
            if not bags:
                raise TraceError(path, "holds no bag")
            rows += [calibration_row(trace_from_bag(b), label) for b in bags]
        if args.csv:
            write_rows(args.csv, rows)
        print(format_table(rows), end="")
        return 0
    except (TraceError, BagError, CalibrationError, ValueError) as exc:
        print(f"calibrate: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

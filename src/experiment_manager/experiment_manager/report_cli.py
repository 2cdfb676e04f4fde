"""``ros2 run experiment_manager report <results dir> [--compare file.csv] [--out DIR]``.

Writes the figures and ``report.md`` (default ``<results dir>/report/``) and prints the
per-setting summary table. Exit status 2 with a message naming the path when the results
directory is missing or empty.
"""
from __future__ import annotations

import argparse
import sys
from typing import List, Optional

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="report",
        description="Plots (exit probability, consensus time, Byzantine curves, trajectory, "
                    "arena) and a Markdown report of a sweep's results directory.")
    parser.add_argument("results_dir", help="directory holding results.sqlite / results.csv")
    parser.add_argument("--compare", metavar="FILE.csv", default=None,
                        help="overlay another data set (thesis-format CSV, or one of our "
                             "results CSVs/directories) dashed")
    parser.add_argument("--out", metavar="DIR", default=None,
                        help="output directory (default: <results_dir>/report)")
    parser.add_argument("--trajectory-run", metavar="RUN_ID", default=None,
                        help="which run's trajectory/snapshot to plot (default: the first)")
    parser.add_argument("--export-thesis", metavar="FILE.csv", default=None,
                        help="also write the results in the thesis tool's CSV format")
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="do not print the summary table")
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    from .report import ReportError, generate_report
    from .stats import format_summary_table

    try:
        result = generate_report(args.results_dir, out_dir=args.out, compare=args.compare,
                                 trajectory_run=args.trajectory_run)
    except ReportError as exc:
        print(f"report: error: {exc}", file=sys.stderr)
        return 2
    if not args.quiet:
        sys.stdout.write(format_summary_table(result.summaries))
    if args.export_thesis:
        from .report import load_results_dir
        from .thesis_format import export_thesis_csv

        rows, _ = load_results_dir(args.results_dir)
        n = export_thesis_csv(rows, args.export_thesis)
        print(f"wrote {args.export_thesis} ({n} runs, thesis format)")
    for note in result.notes:
        print(f"note: {note}", file=sys.stderr)
    for path in result.figures:
        print(f"wrote {path}")
    print(f"wrote {result.markdown}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

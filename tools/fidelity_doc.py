#!/usr/bin/env python3
"""Write docs/fidelity.md from the committed result files (issue 27): our runs against the
thesis's references, with the run counts and the tests behind every line.

    source .venv/bin/activate
    python tools/fidelity_doc.py           # write docs/fidelity.md
    python tools/fidelity_doc.py --check   # does docs/fidelity.md match the committed files?

Inputs (``data/results/``, commands in its README; ``data/calibration/``): the calibration rows of
ARGoS and our world (``calibrate``); the classical runs of the thesis-code
profile against the thesis's published code run as published
(``data/reference/published-code-classical.csv``); the chain runs (PoI, PoW) against the thesis's
export (``data/reference/thesis-export.csv``); the two chain networks (``peer-model-*.csv``).
Every figure is computed here by the report's own code (``stats.agreement``,
``stats.summary``), so the doc says what ``report --compare`` says about the same files.
Exit status: 0 written (or the check found it current), 1 the check found drift, 2 an input
is missing.
"""
from __future__ import annotations

import argparse
import pathlib
import statistics
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "fidelity.md"
RESULTS = ROOT / "data" / "results"

PUBLISHED = ("published-code-classical",
             "the thesis's ARGoS code built and run as published (tools/thesis_reference)")
EXPORT = ("thesis-export", "the thesis tool's results export (the published code needs the thesis's geth fork)")
BEFORE = ("Made before the calibration: the thesis-code profile then turned robots on the spot and had linear "
          "proximity sensors over 7 cm (reproduce with `--set agent.avoidance=front_threshold --set "
          "arena.proximity_model=linear --set arena.proximity_range_m=0.07`).")

#: (title, our results file, (reference name, what the reference is), a note, only the cells ours has)
COMPARISONS = (
    ("Classical approach: ours against the thesis's published code", "fidelity-classical-thesis-code-10r.csv",
     PUBLISHED, "", False),
    ("Blockchain approaches at 0.52: ours against the thesis's export", "fidelity-chain-thesis-code-10r-0.52.csv",
     EXPORT, "", True),
    ("Before the calibration: classical approach against the published code",
     "fidelity-classical-thesis-code-10r-before-calibration.csv", PUBLISHED, BEFORE, False),
    ("Before the calibration: blockchain approaches against the export",
     "fidelity-chain-thesis-code-10r-before-calibration.csv", EXPORT, BEFORE, False),
)
PEER_MODELS = ("radio", "geth")


def _agreement_section(title: str, ours_file: str, ref: tuple, note: str, ours_cells_only: bool) -> list:
    from experiment_manager.report.generate import load_compare
    from experiment_manager.results.store import read_results_csv
    from experiment_manager.stats.agreement import compare_summaries, format_agreement_markdown
    from experiment_manager.stats.summary import summarize

    reference, what = ref
    ours_rows = read_results_csv(str(RESULTS / ours_file), complete_only=True)
    ref_rows, label = load_compare(reference)
    if ours_cells_only:  # a partial grid: the reference's runs of the cells we ran
        cells = {(r["approach"], r["rule"], round(float(r["difficulty"]), 2)) for r in ours_rows}
        ref_rows = [r for r in ref_rows if (r["approach"], r["rule"], round(float(r["difficulty"]), 2)) in cells]
    agreement = compare_summaries(summarize(ours_rows), summarize(ref_rows), label)
    return [f"## {title}\n",
            f"Ours: `data/results/{ours_file}` ({len(ours_rows)} runs). Reference: `{reference}`, {what} "
            f"({len(ref_rows)} runs{', the cells ours has' if ours_cells_only else ''}).{' ' + note if note else ''}\n",
            format_agreement_markdown(agreement)]


def _peer_model_section() -> list:
    from experiment_manager.results.store import read_results_csv
    from experiment_manager.stats.summary import format_markdown_table, wilson_interval

    rows = []
    for model in PEER_MODELS:
        runs = read_results_csv(str(RESULTS / f"peer-model-thesis-code-10r-0.52-poi-dmvd-{model}.csv"),
                                complete_only=True)
        correct = [r for r in runs if r["correct"]]
        lo, hi = wilson_interval(len(correct), len(runs))
        times = [r["consensus_time_s"] for r in correct]
        rows.append([model, str(len(runs)), f"{len(correct)}/{len(runs)}", f"{lo:.2f}-{hi:.2f}",
                     f"{statistics.median(times):.0f}" if times else "-",
                     f"{statistics.median(r['blocks'] for r in runs):g}",
                     f"{statistics.median(r['orphaned_blocks'] for r in runs):g}"])
    headers = ["chain.peer_model", "runs", "correct", "95% CI", "median t of correct (s)",
               "canonical blocks (median)", "orphaned blocks (median)"]
    return ["## The chain network: radio links or geth peer links\n",
            "PoI DMVD, thesis-code, 10 robots, 0.52 (`data/results/peer-model-thesis-code-10r-0.52-poi-dmvd-*.csv`). "
            "The export has 9 of 10 correct there. " + BEFORE + "\n",
            format_markdown_table(headers, rows, left=1)]


CALIBRATION = ROOT / "data" / "calibration" / "thesis-code-classical-10r-0.34.csv"


def _calibration_section() -> list:
    from experiment_manager.calibration.compare import format_table, read_rows

    rows = read_rows(CALIBRATION)
    counts = {}
    for r in rows:
        counts.setdefault(r["source"], {}).setdefault(r["rule"], 0)
        counts[r["source"]][r["rule"]] += 1
    runs = "; ".join(f"{s}: " + ", ".join(f"{n} {rule.upper()}" for rule, n in sorted(c.items()))
                     for s, c in counts.items())
    return ["## Calibration against ARGoS, quantity by quantity\n",
            "The same controller in both worlds: the thesis's published code in ARGoS (the `TRACE=1` build "
            "of `tools/thesis_reference`, one line per robot and tick), and our classical robots under "
            "`--profile thesis-code`, recorded with a pose every tick. `ros2 run experiment_manager calibrate` "
            "measures both the same way (`experiment_manager.calibration.metrics`). 10 robots, 34 % black, "
            f"runs to consensus ({runs}); `data/calibration/{CALIBRATION.name}`, commands in "
            "`data/calibration/README.md`. Medians over runs; the ratio is ours / ARGoS; MW p is a two-sided "
            "Mann-Whitney test of the per-run values.\n",
            "`before` is the thesis-code profile as it was: avoidance by turning on the spot while a front "
            "sensor reads >= 0.1, linear proximity sensors over 7 cm. `after` adds what the table showed missing, "
            "read from the published controller and ARGoS's e-puck: `agent.avoidance: vector` (the controller's "
            "mean proximity vector; a pivot on one wheel unless it points within 10 deg ahead and is < 0.5 long, so "
            "a wall dead ahead is driven into) and `arena.proximity_model: argos` with `proximity_range_m: 0.05` "
            "(the plugin's 8 rays at 11.25 deg + k 45 deg and its quadratic response over 5 cm).\n",
            format_table(rows)]


def render() -> str:
    parts = ["# Fidelity: our runs against the thesis's references\n",
             "Generated by `python tools/fidelity_doc.py` from the committed result files; do not edit. "
             "`data/results/README.md` gives the command behind each file.\n",
             ] + _calibration_section()
    for comparison in COMPARISONS:
        parts += _agreement_section(*comparison)
    parts += _peer_model_section()
    return "\n".join(parts).rstrip() + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="compare with docs/fidelity.md, write nothing")
    args = parser.parse_args(argv)
    try:
        text = render()
    except FileNotFoundError as exc:
        print(f"fidelity_doc: error: input missing: {exc}", file=sys.stderr)
        return 2
    if args.check:
        if not DOC.exists() or DOC.read_text(encoding="utf-8") != text:
            print("fidelity_doc --check: docs/fidelity.md is not what the committed files give: run "
                  "`python tools/fidelity_doc.py`", file=sys.stderr)
            return 1
        return 0
    DOC.write_text(text, encoding="utf-8")
    print(f"fidelity_doc: wrote {DOC.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Convert result lines of the thesis's ARGoS code into the thesis export's CSV format.

Input lines (res_*.txt, and run.sh's OUT.csv.res.txt):  ``RULE PB REP JSON``, where JSON is the
loop function's ``RESULT`` line (the string the published code publishes to Redis). Lines with
no JSON (timeout / crash) are skipped and counted; if a (RULE, PB, REP) occurs twice the last
line wins.

    to_csv.py res_orig.txt [more.txt ...] [-o OUT.csv] [--summary]

Output columns are those of the thesis export (data/reference/thesis-export.csv); ``id`` is the setting id the export
uses for the classical run of that (decision rule, black %) so rows line up with the export.
``--summary`` prints per rule: runs, median secondsTaken, exit probability (share of runs ending
with every robot on the majority colour, white for black < 50 %).
"""
import argparse
import csv
import json
import os
import statistics
import sys

COLUMNS = ["secondsTaken", "numberOfWhites", "numberOfBlacks", "numberOfRobots", "isClassical",
           "consensusAlgorithm", "percentageOfBlackTiles", "decisionRule", "byzantineSwarmStyle",
           "numberOfByzantineRobots", "id"]
# (decisionRule, percentageOfBlackTiles) -> id of the classical setting in the thesis export.
EXPORT_IDS = {(1, 34): 0, (1, 36): 15, (1, 38): 24, (1, 40): 33, (1, 42): 42, (1, 44): 51,
              (1, 46): 60, (1, 48): 69, (2, 34): 3, (2, 36): 9, (2, 38): 18, (2, 40): 27,
              (2, 42): 36, (2, 44): 45, (2, 46): 54, (2, 48): 63, (3, 34): 6, (3, 36): 12,
              (3, 38): 21, (3, 40): 30, (3, 42): 39, (3, 44): 48, (3, 46): 57, (3, 48): 66}
RULE_NAMES = {1: "DMVD", 2: "DC", 3: "DMMD"}


def _num(v):
    """34.000000 -> 34, 874 -> 874, 0.5 -> 0.5 (the export writes integers without decimals)."""
    f = float(v)
    return int(f) if f.is_integer() else f


def read_results(paths):
    """{(rule, pb, rep): json dict} in first-seen order; also the count of empty lines."""
    runs, empty = {}, 0
    for path in paths:
        with open(path) as fh:
            for line in fh:
                parts = line.rstrip("\n").split(" ", 3)
                if len(parts) < 3 or not parts[0].strip():
                    continue
                key = (int(parts[0]), int(parts[1]), int(parts[2]))
                if len(parts) < 4 or not parts[3].strip():
                    empty += 1
                    continue
                runs[key] = json.loads(parts[3])
    return runs, empty


def to_row(rule, pb, result):
    row = {c: _num(result[c]) if c != "consensusAlgorithm" else result[c]
           for c in COLUMNS if c != "id"}
    if row["decisionRule"] != rule or row["percentageOfBlackTiles"] != pb:
        raise ValueError(f"line says rule {rule} / {pb}% but JSON says {result}")
    row["id"] = EXPORT_IDS.get((rule, pb), "")
    return row


def success(row):
    n = row["numberOfRobots"]
    majority = "numberOfWhites" if row["percentageOfBlackTiles"] < 50 else "numberOfBlacks"
    return n > 0 and row[majority] == n


def summary(rows, out=sys.stdout):
    by_rule = {}
    for r in rows:
        by_rule.setdefault(r["decisionRule"], []).append(r)
    for rule in sorted(by_rule):
        v = by_rule[rule]
        med = statistics.median(r["secondsTaken"] for r in v)
        ex = sum(success(r) for r in v) / len(v)
        print(f"{RULE_NAMES.get(rule, rule)}: runs={len(v)} median={med:g} s "
              f"exit={ex:.3f} ({sum(success(r) for r in v)}/{len(v)})", file=out)


def write_csv(rows, fh):
    w = csv.DictWriter(fh, fieldnames=COLUMNS, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("inputs", nargs="+")
    ap.add_argument("-o", "--output", help="CSV to write (default: stdout)")
    ap.add_argument("--summary", action="store_true", help="print per-rule median / exit probability")
    a = ap.parse_args(argv)
    runs, empty = read_results(a.inputs)
    rows = [to_row(k[0], k[1], v) for k, v in runs.items()]
    if a.output:
        with open(a.output + ".tmp", "w") as fh:
            write_csv(rows, fh)
        os.replace(a.output + ".tmp", a.output)
    elif not a.summary:
        write_csv(rows, sys.stdout)
    if empty:
        print(f"skipped {empty} line(s) without a result", file=sys.stderr)
    if a.summary:
        summary(rows)


if __name__ == "__main__":
    main()

"""Blockchain vs classical in the same Byzantine setting: pairing and Fisher's exact test."""
import csv
import os

import pytest

from experiment_manager.report.generate import generate_report
from experiment_manager.results.store import ResultStore, row_from_run
from experiment_manager.spec.grid import expand_grid
from experiment_manager.spec.load import load_sweep
from experiment_manager.stats.byzantine_compare import versus_classical
from experiment_manager.stats.summary import summarize


def rows_of(approach, rule, byzantine, style, correct, runs, robots=20):
    """``runs`` result rows of one setting, the first ``correct`` of them correct."""
    out = []
    for i in range(runs):
        out.append({"run_id": f"{approach}-{rule}-b{byzantine}s{style}-r{i}", "approach": approach, "rule": rule,
                    "difficulty": 0.52, "byzantine": byzantine, "byzantine_style": style, "robots": robots,
                    "consensus": 1, "correct": 1 if i < correct else 0, "consensus_time_s": 100.0})
    return out


def test_pairs_each_blockchain_setting_with_its_classical_twin_and_tests_the_difference():
    rows = (rows_of("classical", "dmvd", 3, 5, 0, 10) + rows_of("poi", "dmvd", 3, 5, 10, 10)
            + rows_of("classical", "dc", 3, 5, 3, 3) + rows_of("poa", "dc", 3, 5, 0, 3)
            + rows_of("poi", "dmvd", 3, 2, 3, 3)  # no classical run of style 2: not compared
            + rows_of("classical", "dmvd", 0, 5, 5, 5) + rows_of("poi", "dmvd", 0, 5, 5, 5))
    got = {(v.approach, v.rule, v.byzantine_style, v.byzantine): v for v in versus_classical(summarize(rows))}
    assert set(got) == {("poi", "dmvd", 5, 3), ("poa", "dc", 5, 3), ("poi", "dmvd", 0, 0)}
    better = got[("poi", "dmvd", 5, 3)]
    assert (better.classical_correct, better.classical_runs, better.correct, better.runs) == (0, 10, 10, 10)
    # 10/10 against 0/10: only this table and its mirror are as extreme, 2 / C(20, 10)
    assert better.p_fisher == pytest.approx(2 / 184756) and better.exit_difference == 1.0
    assert better.verdict == "better"
    worse = got[("poa", "dc", 5, 3)]
    assert worse.p_fisher == pytest.approx(0.1) and worse.exit_difference == -1.0  # 2 / C(6, 3)
    assert worse.verdict == "no difference shown"  # 3 runs a side cannot show it at 0.05
    same = got[("poi", "dmvd", 0, 0)]
    assert same.p_fisher == 1.0 and same.verdict == "no difference shown"


def test_report_writes_the_comparison_table_and_csv(tmp_path):
    spec = load_sweep(None, {"approach": "classical,poi", "rule": "dmvd", "difficulty": "0.52", "byzantine": "4",
                             "byzantine_style": "5", "repetitions": 6, "robots": 20, "out": str(tmp_path)})
    with ResultStore(tmp_path) as store:
        for run in expand_grid(spec):
            ok = run.approach == "poi"
            store.append(row_from_run(run, consensus=True, consensus_opinion="white" if ok else "black",
                                      consensus_time_s=200.0, sim_time_s=200.0, wall_s=5.0, end_reason="consensus",
                                      final_white=16 if ok else 0, final_black=0 if ok else 16))
    result = generate_report(str(tmp_path))
    md = open(result.markdown).read()
    assert "| poi | dmvd | 5 | 20 | 0.52 | 4 | 0/6 | 6/6 | +1.00 | 0.002 | better |" in md
    with open(os.path.join(result.out_dir, "byzantine_vs_classical.csv"), newline="") as fh:
        (row,) = list(csv.DictReader(fh))
    assert (row["approach"], row["byzantine"], row["classical_correct"], row["correct"]) == ("poi", "4", "0", "6")
    assert float(row["p_fisher"]) == pytest.approx(2 / 924, abs=1e-4)  # 2 / C(12, 6)

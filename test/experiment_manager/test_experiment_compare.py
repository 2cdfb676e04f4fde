"""report --compare: the agreement table against a thesis-format file, on data whose counts and
times were chosen by hand (expected figures worked out from the Wilson formula and by
counting, written as numbers), and on the thesis's own export."""
import csv
import os
import pathlib

import pytest

from experiment_manager.cli import report as report_cli
from experiment_manager.report.generate import ReportError, generate_report
from experiment_manager.report.thesis_format import THESIS_COLUMNS, import_thesis_csv
from experiment_manager.results.store import ResultStore
from experiment_manager.stats.agreement import compare_summaries, intervals_overlap
from experiment_manager.stats.summary import summarize

# the shared data folder next to the repository
THESIS_CSV = str(pathlib.Path(__file__).resolve().parents[2] / "data" / "reference" / "thesis-export.csv")

# 95 % Wilson intervals, (p + z²/2n ± z·sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n), z = 1.959964,
# worked out by hand (and equal to R's binom.wilson to 4 decimals).
W_9_10 = (0.5958, 0.9821)
W_8_10 = (0.4902, 0.9433)
W_10_10 = (0.7225, 1.0)
W_2_10 = (0.0567, 0.5098)

RESULT_HEADER = ["run_id", "approach", "rule", "robots", "difficulty", "byzantine",
                 "byzantine_style", "consensus", "consensus_opinion", "correct",
                 "consensus_time_s", "end_reason", "sim_time_s"]


def _ours(approach, difficulty, outcomes):
    """Result rows of one DC cell, 10 robots: outcomes are (kind, seconds), kind one of
    'white' (correct), 'black' (wrong consensus), 'undecided' (max_time)."""
    rows = []
    for i, (kind, t) in enumerate(outcomes):
        decided = kind != "undecided"
        rows.append([f"{approach}-dc-{difficulty}-{i}", approach, "dc", 10, difficulty, 0, 0,
                     int(decided), kind if decided else "", int(kind == "white"),
                     t if decided else "", "consensus" if decided else "max_time", t])
    return rows


def _theirs(approach, pct, outcomes):
    """Thesis-format records of one DC cell (decisionRule 2), 10 robots."""
    return [[t, 10 if kind == "white" else 0, 10 if kind == "black" else 0, 10, 0, approach,
             pct, 2, 0, 0, {34: 1, 48: 2}[pct] + (10 if approach == "pow" else 0)]
            for kind, t in outcomes]


@pytest.fixture()
def hand_data(tmp_path):
    """Ours (results.csv) and the reference (thesis format), counts chosen by hand:

    cell            ours                         reference
    poi dc 0.52     9/10, times 100..900         8/10, all at 600 s
    poi dc 0.92     10/10, all at 300 s          2/10, at 400 and 500 s
    pow dc 0.52     9/10 + 1 undecided, 550 med  10/10, all at 500 s
    classical 0.52  only ours
    pow dc 0.92     only the reference
    """
    res = tmp_path / "res"
    res.mkdir()
    rows = (_ours("poi", 0.52, [("white", 100.0 * k) for k in range(1, 10)] + [("black", 50.0)])
            + _ours("poi", 0.92, [("white", 300.0)] * 10)
            + _ours("pow", 0.52, [("white", t) for t in (500.0,) * 4 + (550.0,) + (600.0,) * 4]
                    + [("undecided", 3000.0)])
            + _ours("classical", 0.52, [("white", 200.0)] * 3))
    with open(res / "results.csv", "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(RESULT_HEADER)
        w.writerows(rows)
    ref = tmp_path / "reference.csv"
    records = (_theirs("poi", 34, [("white", 600)] * 8 + [("black", 700)] * 2)
               + _theirs("poi", 48, [("white", 400), ("white", 500)] + [("black", 900)] * 8)
               + _theirs("pow", 34, [("white", 500)] * 10)
               + _theirs("pow", 48, [("white", 800)] * 10))
    with open(ref, "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(THESIS_COLUMNS)
        w.writerows(records)
    return res, ref


def _cell(agreement, approach, difficulty):
    (cell,) = [c for c in agreement.cells
               if c.ours.approach == approach and c.ours.difficulty == difficulty]
    return cell


def test_cells_carry_both_wilson_intervals_medians_and_undecided(hand_data, tmp_path):
    res, ref = hand_data
    a = generate_report(res, out_dir=tmp_path / "rep", compare=ref).agreement
    assert a.label == "reference"
    assert len(a.cells) == 3 and a.unmatched_ours == 1 and a.unmatched_ref == 1

    c = _cell(a, "poi", 0.52)
    assert (c.ours.runs, c.ours.successes, c.ref.runs, c.ref.successes) == (10, 9, 10, 8)
    assert (c.ours.ci_low, c.ours.ci_high) == pytest.approx(W_9_10, abs=1e-4)
    assert (c.ref.ci_low, c.ref.ci_high) == pytest.approx(W_8_10, abs=1e-4)
    assert c.overlap
    assert (c.ours.median_time_s, c.ref.median_time_s) == (500.0, 600.0)
    assert c.median_ratio == pytest.approx(500 / 600)

    c = _cell(a, "poi", 0.92)
    assert (c.ours.ci_low, c.ours.ci_high) == pytest.approx(W_10_10, abs=1e-4)
    assert (c.ref.ci_low, c.ref.ci_high) == pytest.approx(W_2_10, abs=1e-4)
    assert not c.overlap  # 0.5098 < 0.7225
    assert (c.ours.median_time_s, c.ref.median_time_s) == (300.0, 450.0)

    c = _cell(a, "pow", 0.52)
    assert (c.ours_undecided, c.ref_undecided) == (1, 0)
    assert c.overlap and c.median_ratio == pytest.approx(1.1)


def test_pooled_tolerances_orderings_and_summary(hand_data, tmp_path):
    res, ref = hand_data
    a = generate_report(res, out_dir=tmp_path / "rep", compare=ref).agreement
    pooled = {(p.approach, p.rule): p for p in a.pooled}
    assert sorted(pooled) == [("poi", "dc"), ("pow", "dc")]
    poi = pooled[("poi", "dc")]
    # 19/20 vs 10/20; medians: ours 100,200,300 x11,400..900 -> 300; theirs 400,500,600 x8 -> 600
    assert (poi.ours.successes, poi.ours.runs, poi.ref.successes, poi.ref.runs) == (19, 20, 10, 20)
    assert poi.exit_difference == pytest.approx(0.45) and not poi.exit_pass
    assert (poi.ours.median_time_s, poi.ref.median_time_s) == (300.0, 600.0)
    assert poi.median_ratio == pytest.approx(0.5) and not poi.time_pass and not poi.passed
    pow_ = pooled[("pow", "dc")]
    # 9/10 vs 10/10: exactly the 0.10 tolerance passes; 550 / 500 = 1.1 is within 20 %
    assert pow_.exit_difference == pytest.approx(-0.10) and pow_.exit_pass
    assert pow_.time_pass and pow_.passed

    assert (a.overlapping, len(a.cells)) == (2, 3) and not a.overlap_pass
    assert a.undecided_where_ref_has_none == (1, 1)
    ours = {o.name: o.holds for o in a.ours_orderings}
    theirs = {o.name: o.holds for o in a.ref_orderings}
    falls = "exit probability falls from 0.52 to 0.92 for every approach"
    assert ours == {"DC fastest": None, "PoI not slower than PoW": True, falls: False}
    assert theirs == {"DC fastest": None, "PoI not slower than PoW": False, falls: True}
    assert a.summary_line() == (
        "Wilson intervals overlap in 2/3 cells (66.7 %; target >= 90 %: FAIL); "
        "pooled (approach, rule) within tolerance: 1/2; DC fastest: n/a (reference: n/a); "
        "PoI not slower than PoW: yes (reference: NO); " + falls + ": NO (reference: yes); "
        "undecided runs where reference has none: 1 in 1 cells")


def test_median_tolerance_edges():
    def rows(approach, t):
        return [{"approach": approach, "rule": "dc", "difficulty": 0.52, "robots": 10,
                 "correct": 1, "consensus": 1, "consensus_time_s": t}]

    ref = summarize(rows("poi", 500.0))
    for t, ok in ((600.0, True), (400.0, True), (601.0, False), (399.0, False)):
        (p,) = compare_summaries(summarize(rows("poi", t)), ref).pooled
        assert p.time_pass is ok, t
    # no correct run on one side: no ratio, no pass
    (p,) = compare_summaries(summarize([dict(rows("poi", 1.0)[0], correct=0)]), ref).pooled
    assert p.median_ratio is None and not p.time_pass
    assert intervals_overlap((0.1, 0.4), (0.4, 0.9)) and not intervals_overlap((0.1, 0.39),
                                                                                 (0.4, 0.9))


def test_cli_prints_and_writes_the_agreement(hand_data, tmp_path, capsys):
    res, ref = hand_data
    out = tmp_path / "cli"
    assert report_cli.main([str(res), "--compare", str(ref), "--out", str(out), "-q"]) == 0
    printed = capsys.readouterr().out
    assert "Agreement with reference: per cell" in printed
    assert "Summary: Wilson intervals overlap in 2/3 cells" in printed
    assert str(out / "agreement.csv") in printed
    for name in ("compare_exit_probability.png", "compare_consensus_time.png"):
        with open(out / name, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
        assert f"]({name})" in (out / "report.md").read_text()
    md = (out / "report.md").read_text()
    assert "| poi | dc | 10 | 0 | 0.52 | 10 | 9 | 0.90 | 0.60-0.98 | 10 | 8 | 0.80 | 0.49-0.94 " \
           "| yes | 500.0 | 600.0 | 0.83 | 0 | 0 |" in md
    assert "**Summary:** Wilson intervals overlap in 2/3 cells" in md
    with open(out / "agreement.csv") as fh:
        cells = {(r["approach"], r["difficulty"]): r for r in csv.DictReader(fh)}
    row = cells[("poi", "0.92")]
    assert (row["ours_correct"], row["ref_correct"], row["ci_overlap"]) == ("10", "2", "0")
    assert float(row["ref_ci_high"]) == pytest.approx(W_2_10[1], abs=1e-4)
    with open(out / "agreement_pooled.csv") as fh:
        pooled = {r["approach"]: r for r in csv.DictReader(fh)}
    assert pooled["pow"]["pass"] == "1" and pooled["poi"]["pass"] == "0"
    assert float(pooled["poi"]["median_ratio"]) == pytest.approx(0.5)


def test_the_export_against_itself_through_export_thesis(tmp_path, capsys):
    """The thesis export as our results, written back out with --export-thesis: compared
    with the original and with that export, every cell agrees; counts and medians the issue
    quotes (and awk over the CSV gives) come through."""
    res = tmp_path / "res"
    with ResultStore(res) as store:
        for row in import_thesis_csv(THESIS_CSV, warn=False).rows:
            store.append(row)
    exported = tmp_path / "exported.csv"
    assert report_cli.main([str(res), "--compare", THESIS_CSV, "--out", str(tmp_path / "a"),
                            "--export-thesis", str(exported), "-q"]) == 0
    printed = capsys.readouterr().out
    assert ("Wilson intervals overlap in 72/72 cells (100.0 %; target >= 90 %: pass); "
            "pooled (approach, rule) within tolerance: 9/9; DC fastest: yes") in printed
    assert "classical 27/30 -> 21/30" in printed
    for ref in (THESIS_CSV, exported):
        a = generate_report(res, out_dir=tmp_path / "b", compare=ref).agreement
        assert len(a.cells) == 72 and a.overlapping == 72
        assert all(p.passed and p.exit_difference == 0.0 and p.median_ratio == 1.0
                   for p in a.pooled)
        assert all(o.holds for o in a.ref_orderings + a.ours_orderings)
        assert a.undecided_where_ref_has_none == (0, 0)
        poi_dmvd = [c for c in a.cells if (c.ours.approach, c.ours.rule, c.ours.difficulty)
                    == ("poi", "dmvd", 0.52)][0]
        assert (poi_dmvd.ref.successes, poi_dmvd.ref.runs, poi_dmvd.ref.median_time_s) == (
            9, 10, 807.0)
        pow_dmvd = [c for c in a.cells if (c.ours.approach, c.ours.rule, c.ours.difficulty)
                    == ("pow", "dmvd", 0.52)][0]
        assert (pow_dmvd.ref.successes, pow_dmvd.ref.runs) == (8, 8)  # 2 glitch rows dropped


def test_a_malformed_comparison_file_is_a_clear_error(hand_data, tmp_path, capsys):
    res, ref = hand_data
    bad = tmp_path / "bad.csv"
    lines = ref.read_text().splitlines()
    bad.write_text("\n".join([lines[0], lines[1].replace(",2,0,0,", ",7,0,0,")] + lines[2:]))
    with pytest.raises(ReportError, match=r"bad\.csv:2: column decisionRule"):
        generate_report(res, out_dir=tmp_path / "x", compare=bad)
    assert report_cli.main([str(res), "--compare", str(bad), "--out", str(tmp_path / "x")]) == 2
    assert "decisionRule" in capsys.readouterr().err
    assert not os.path.exists(tmp_path / "x" / "agreement.csv")

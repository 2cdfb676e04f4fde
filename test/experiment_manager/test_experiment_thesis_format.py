"""The thesis tool's CSV export: import reproduces the file's own numbers; round trips."""
import csv
import pathlib
import statistics
import warnings
from collections import defaultdict

import pytest

from experiment_manager.report.thesis_format import (
    THESIS_COLUMNS,
    ThesisFormatError,
    difficulty_from_percentage,
    export_thesis_csv,
    import_thesis_csv,
    percentage_from_difficulty,
)
from experiment_manager.results.store import RESULT_COLUMNS, ResultStore, read_results
from experiment_manager.stats.summary import summarize

# the shared data folder next to the repository
THESIS_CSV = str(pathlib.Path(__file__).resolve().parents[2] / "data" / "reference" / "thesis-export.csv")
RULE = {"1": "dmvd", "2": "dc", "3": "dmmd"}
THESIS_DIFFICULTY = {34: 0.52, 36: 0.56, 38: 0.61, 40: 0.67, 42: 0.72, 44: 0.79, 46: 0.85,
                     48: 0.92}


def independent_expectations(path):
    """Per setting (approach, rule, difficulty): runs, successes, median time of successes,
    straight from the raw file with the csv module (not with the module under test)."""
    groups = defaultdict(lambda: [0, 0, []])
    excluded = 0
    with open(path, newline="") as fh:
        for rec in csv.DictReader(fh):
            if int(rec["numberOfRobots"]) == 0:
                excluded += 1
                continue
            approach = "classical" if rec["isClassical"] == "1" else rec["consensusAlgorithm"]
            key = (approach, RULE[rec["decisionRule"]],
                   THESIS_DIFFICULTY[int(rec["percentageOfBlackTiles"])])
            g = groups[key]
            g[0] += 1
            if int(rec["numberOfWhites"]) == int(rec["numberOfRobots"]):
                g[1] += 1
                g[2].append(float(rec["secondsTaken"]))
    return groups, excluded


@pytest.fixture(scope="module")
def imported():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = import_thesis_csv(THESIS_CSV)
    assert any("numberOfRobots = 0" in str(w.message) and "2 row" in str(w.message)
               for w in caught)
    return result


def test_import_excludes_glitch_rows(imported):
    assert imported.excluded == 2 and imported.excluded_lines == [27, 30]
    assert len(imported.rows) == 718
    assert all(set(r) == set(RESULT_COLUMNS) for r in imported.rows)


def test_import_reproduces_exit_probabilities_and_medians(imported):
    expected, excluded = independent_expectations(THESIS_CSV)
    assert excluded == imported.excluded
    summaries = {(s.approach, s.rule, s.difficulty): s for s in summarize(imported.rows)}
    assert len(summaries) == len(expected) == 72
    for key, (runs, successes, times) in expected.items():
        s = summaries[key]
        assert (s.runs, s.successes) == (runs, successes), key
        assert s.exit_probability == pytest.approx(successes / runs), key
        if times:
            assert s.median_time_s == pytest.approx(statistics.median(times)), key
        else:
            assert s.median_time_s is None
        assert s.robots == 10 and s.byzantine == 0


def test_hand_checked_settings(imported):
    s = {(x.approach, x.rule, x.difficulty): x for x in summarize(imported.rows)}
    # id 0: classical DMVD 34 % black: all 10 white; times 404..665, median (510+513)/2
    assert (s["classical", "dmvd", 0.52].successes, s["classical", "dmvd", 0.52].runs) == (10, 10)
    assert s["classical", "dmvd", 0.52].median_time_s == 511.5
    # id 2: PoW DMVD 34 %: 2 glitch rows dropped, the other 8 all white, median (890+925)/2
    assert (s["pow", "dmvd", 0.52].successes, s["pow", "dmvd", 0.52].runs) == (8, 8)
    assert s["pow", "dmvd", 0.52].median_time_s == 907.5
    # id 13: PoI DMMD 36 %: 2 black consensus, 8 white (one row says 10 white AND 10 black:
    # numberOfWhites == numberOfRobots, so it counts), median (682+704)/2
    assert s["poi", "dmmd", 0.56].successes == 8 and s["poi", "dmmd", 0.56].runs == 10
    assert s["poi", "dmmd", 0.56].median_time_s == 693.0
    # id 68: PoI DMMD 48 %: 5 of 10, correct times 677 684 724 804 890
    assert s["poi", "dmmd", 0.92].exit_probability == 0.5
    assert s["poi", "dmmd", 0.92].median_time_s == 724.0
    # classical rows carry pow/poi labels in the file; they are all classical here
    assert {r["approach"] for r in imported.rows} == {"classical", "pow", "poi"}
    assert sum(1 for r in imported.rows if r["approach"] == "classical") == 240


def test_exit_probability_is_not_the_sum_of_whites(imported):
    s = {(x.approach, x.rule, x.difficulty): x for x in summarize(imported.rows)}
    x = s["poi", "dmmd", 0.92]
    whites = sum(r["final_white"] for r in imported.rows
                 if (r["approach"], r["rule"], r["difficulty"]) == ("poi", "dmmd", 0.92))
    assert whites == 50 and x.exit_probability == 0.5  # summing whites would give 50, not 5/10


def test_percentage_difficulty_mapping():
    for pct, d in THESIS_DIFFICULTY.items():
        assert difficulty_from_percentage(pct) == d
        assert percentage_from_difficulty(d) == pct
    assert percentage_from_difficulty(0.6) == 37.5
    assert difficulty_from_percentage(percentage_from_difficulty(0.55)) == 0.55


def test_thesis_round_trip(imported, tmp_path):
    out = tmp_path / "again.csv"
    n = export_thesis_csv(imported.rows, out)
    assert n == 718
    with open(out, newline="") as fh:
        assert next(csv.reader(fh)) == list(THESIS_COLUMNS)
    again = import_thesis_csv(out, warn=False)
    assert again.excluded == 0
    a = summarize(imported.rows)
    b = summarize(again.rows)
    assert [(x.key, x.runs, x.successes, x.median_time_s) for x in a] == \
        [(x.key, x.runs, x.successes, x.median_time_s) for x in b]


def test_export_our_results_then_import(tmp_path):
    rows = []
    for i, (approach, rule, d, byz, opinion, t) in enumerate([
            ("classical", "dc", 0.52, 0, "white", 123.0),
            ("poi", "dmmd", 0.92, 0, "black", 456.0),
            ("poi", "dmmd", 0.92, 0, None, None),       # timed out, no consensus
            ("pow", "dmvd", 0.6, 3, "white", 789.0),    # Byzantines, a non-thesis difficulty
            ("poa", "dc", 0.52, 2, "white", 50.0)]):
        honest = 10 - byz
        rows.append({"run_id": f"r{i}", "approach": approach, "rule": rule, "robots": 10,
                     "difficulty": d, "black_share": d / (1 + d), "byzantine": byz,
                     "byzantine_style": 5, "consensus": opinion is not None,
                     "consensus_opinion": opinion, "correct": opinion == "white",
                     "consensus_time_s": t, "sim_time_s": t or 5000.0,
                     "final_white": honest if opinion == "white" else (6 if opinion is None else 0),
                     "final_black": honest if opinion == "black" else (4 if opinion is None else 0),
                     "max_time": 5000.0})
    with ResultStore(tmp_path / "res") as store:
        for r in rows:
            store.append(r)
    ours = read_results(tmp_path / "res")
    export_thesis_csv(ours, tmp_path / "thesis.csv")
    back = import_thesis_csv(tmp_path / "thesis.csv", warn=False).rows
    for mine, theirs in zip(ours, back):
        for col in ("approach", "rule", "robots", "byzantine", "consensus", "correct",
                    "consensus_opinion", "final_white", "final_black"):
            assert theirs[col] == mine[col], (col, mine["run_id"])
        assert theirs["difficulty"] == pytest.approx(mine["difficulty"])
        assert theirs["consensus_time_s"] == mine["consensus_time_s"]
    assert back[3]["byzantine_style"] == 5 and back[0]["byzantine_style"] == 0
    assert [x.key for x in summarize(ours)] == [x.key for x in summarize(back)]


def test_bad_thesis_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.csv"):
        import_thesis_csv(tmp_path / "nope.csv")
    p = tmp_path / "bad.csv"
    p.write_text("secondsTaken,numberOfWhites\n1,2\n")
    with pytest.raises(ThesisFormatError, match="missing column.*numberOfBlacks"):
        import_thesis_csv(p)
    p.write_text(",".join(THESIS_COLUMNS) + "\n10,10,0,10,1,pow,34,7,0,0,0\n")
    with pytest.raises(ThesisFormatError, match=r"bad.csv:2: column decisionRule"):
        import_thesis_csv(p)

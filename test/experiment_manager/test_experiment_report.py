"""Report: PNG figures and report.md from a results directory; CLI errors."""
import csv
import json
import os
import pathlib
import random

import pytest

from experiment_manager.cli import report as report_cli
from experiment_manager.report.generate import ReportError, generate_report, load_results_dirs
from experiment_manager.results.store import ResultStore, row_from_run
from experiment_manager.spec.grid import expand_grid
from experiment_manager.spec.load import load_sweep
from experiment_manager.stats.summary import summarize

# the shared data folder next to the repository
THESIS_CSV = str(pathlib.Path(__file__).resolve().parents[2] / "data" / "reference" / "thesis-export.csv")


def fill(out_dir, byzantine="0", approach="classical,poi", difficulty="0.52,0.92",
         rule="dmmd,dc", robots=10, reps=4):
    spec = load_sweep(None, {"approach": approach, "rule": rule, "difficulty": difficulty,
                             "byzantine": byzantine, "repetitions": reps, "robots": robots,
                             "out": str(out_dir)})
    runs = expand_grid(spec)
    with ResultStore(out_dir) as store:
        for run in runs:
            rnd = random.Random(run.seed)
            ok = rnd.random() < 0.9 - 0.4 * run.difficulty - 0.05 * run.byzantine
            t = rnd.uniform(200, 900)
            extra = {}
            if run.approach != "classical":
                extra = dict(blocks=rnd.randint(50, 90), reorgs=rnd.randint(0, 3), forks=1,
                             orphaned_blocks=1, rejected_blocks=0, txs=400,
                             mean_block_interval_s=4.2, seal_cpu_s=0.5, verify_cpu_s=0.7)
            store.append(row_from_run(run, consensus=True,
                                      consensus_opinion="white" if ok else "black",
                                      consensus_time_s=t, sim_time_s=t, wall_s=t / 50,
                                      end_reason="consensus",
                                      final_white=(run.robots - run.byzantine) if ok else 0,
                                      final_black=0 if ok else (run.robots - run.byzantine),
                                      **extra))
    return runs


def write_artifacts(out_dir, run_id):
    os.makedirs(out_dir / "trajectories")
    with open(out_dir / "trajectories" / f"{run_id}.csv", "w") as fh:
        fh.write("tick,time_s,robot_id,opinion\n")
        for rid in range(10):
            fh.write(f"0,0.0,{rid},{rid % 2}\n")
        for k, rid in enumerate(range(1, 10, 2)):
            fh.write(f"{(k + 1) * 100},{(k + 1) * 10.0},{rid},0\n")
    os.makedirs(out_dir / "snapshots")
    tiles = [[1 if (x * 7 + y * 3) % 5 < 2 else 0 for x in range(20)] for y in range(20)]
    poses = [{"id": i, "x": 0.1 + 0.18 * i, "y": 1.0, "theta": 0.3 * i, "opinion": i % 2,
              "byzantine": i == 3} for i in range(10)]
    (out_dir / "snapshots" / f"{run_id}.json").write_text(
        json.dumps({"run_id": run_id, "time_s": 12.5, "size_m": 2.0, "tiles": tiles,
                    "poses": poses}))


def assert_png(path, min_bytes=8000):
    assert os.path.exists(path), path
    with open(path, "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    assert os.path.getsize(path) > min_bytes, path


def test_report_full(tmp_path):
    res = tmp_path / "res"
    runs = fill(res)
    write_artifacts(res, runs[3].run_id)
    out = tmp_path / "rep"
    result = generate_report(res, out_dir=out, compare=THESIS_CSV)
    names = sorted(os.path.basename(p) for p in result.figures)
    assert names == ["arena.png", "compare_consensus_time.png", "compare_exit_probability.png",
                     "consensus_time.png", "exit_probability.png", "trajectory.png"]
    for p in result.figures:
        assert_png(p)
    md = (out / "report.md").read_text()
    assert len(md) > 1500
    for s in summarize(ResultStore(res).rows()):
        line = f"| {s.approach} | {s.rule} | {s.robots} | {s.difficulty:g} |"
        assert line in md, line
    for img in names:
        assert f"]({img})" in md
    assert "Comparison with thesis-export" in md
    assert "| classical | dc | 10 | 0 | 0.52 |" in md  # a matched comparison row
    assert runs[3].run_id in md
    assert "No runs with Byzantine robots" in md
    assert "Chain metrics" in md and "Performance" in md
    assert not result.notes


def test_report_byzantine_and_missing_artifacts(tmp_path):
    res = tmp_path / "res"
    fill(res, byzantine="0,1,2,3", approach="pow,poi", difficulty="0.52", rule="dc", robots=20,
         reps=3)
    result = generate_report(res)  # default out dir: res/report
    out = res / "report"
    names = sorted(os.path.basename(p) for p in result.figures)
    assert names == ["byzantine.png", "consensus_time.png", "exit_probability.png"]
    for p in result.figures:
        assert_png(p)
    md = (out / "report.md").read_text()
    assert "No trajectories recorded" in md and "No arena snapshots" in md
    assert len(result.notes) == 2
    for byz in (1, 2, 3):
        assert f"| pow | dc | 20 | 0.52 | {byz} | 5 |" in md


def test_report_unreadable_artifacts_are_skipped(tmp_path):
    res = tmp_path / "res"
    runs = fill(res, approach="classical", rule="dc", difficulty="0.52", reps=2)
    os.makedirs(res / "trajectories")
    (res / "trajectories" / f"{runs[0].run_id}.csv").write_text("a,b\n1,2\n")
    os.makedirs(res / "snapshots")
    (res / "snapshots" / f"{runs[0].run_id}.json").write_text("{not json")
    result = generate_report(res, out_dir=tmp_path / "o")
    assert len(result.notes) == 2 and all("skipped" in n for n in result.notes)
    assert_png(tmp_path / "o" / "exit_probability.png")


def test_report_several_swarm_sizes(tmp_path):
    res = tmp_path / "res"
    fill(res, approach="classical", rule="dc", robots=10, reps=2)
    fill(res, approach="classical", rule="dc", robots=20, reps=2)
    result = generate_report(res)
    names = sorted(os.path.basename(p) for p in result.figures)
    assert names == ["consensus_time_n10.png", "consensus_time_n20.png",
                     "exit_probability_n10.png", "exit_probability_n20.png"]


def test_report_errors_name_the_path(tmp_path):
    missing = tmp_path / "nowhere"
    with pytest.raises(ReportError, match=str(missing)):
        generate_report(missing)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ReportError, match=f"no results in {empty}"):
        generate_report(empty)
    ResultStore(empty).close()  # a store with zero rows
    with pytest.raises(ReportError, match=f"{empty}.*empty"):
        generate_report(empty)
    res = tmp_path / "res"
    fill(res, approach="classical", rule="dc", difficulty="0.52", reps=1)
    with pytest.raises(ReportError, match="nope.csv"):
        generate_report(res, compare=tmp_path / "nope.csv")


def test_report_cli(tmp_path, capsys):
    res = tmp_path / "res"
    fill(res, approach="classical,poi", rule="dc", difficulty="0.52,0.92", reps=2)
    out = tmp_path / "cli"
    exported = tmp_path / "ours-thesis-format.csv"
    assert report_cli.main([str(res), "--compare", THESIS_CSV, "--out", str(out),
                            "--export-thesis", str(exported)]) == 0
    printed = capsys.readouterr().out
    assert "exit_p" in printed and str(out / "report.md") in printed
    assert exported.read_text().startswith("secondsTaken,numberOfWhites")
    # our own export can be the comparison too
    assert report_cli.main([str(res), "--compare", str(exported), "--out", str(out), "-q"]) == 0
    assert "Comparison with ours-thesis-format" in (out / "report.md").read_text()
    assert (out / "report.md").exists() and (out / "exit_probability.png").exists()
    assert report_cli.main([str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err
    assert "report: error:" in err and str(tmp_path / "missing") in err


def test_report_byzantine_two_styles_panel_and_table(tmp_path):
    res = tmp_path / "res"
    spec = load_sweep(None, {"approach": "classical,poi", "rule": "dmvd,dc", "difficulty": "0.52",
                             "byzantine": "0,2,4", "byzantine_style": "5,2", "repetitions": 3,
                             "robots": 10, "out": str(res)})
    runs = expand_grid(spec)
    with ResultStore(res) as store:
        for run in runs:  # correct exactly when fewer than 3 Byzantine robots of style 5
            ok = run.byzantine < 3 or run.byzantine_style == 2
            store.append(row_from_run(run, consensus=True, consensus_opinion="white" if ok else "black",
                                      consensus_time_s=100.0, sim_time_s=100.0, wall_s=2.0,
                                      end_reason="consensus", final_white=10 if ok else 0,
                                      final_black=0 if ok else 10))
    result = generate_report(res)
    assert "byzantine.png" in [os.path.basename(p) for p in result.figures]
    assert_png(str(res / "report" / "byzantine.png"))
    md = (res / "report" / "report.md").read_text()
    # one line per approach, rule and style; the 0-Byzantine runs start both styles' curves
    assert "| classical | dmvd | 5 | 10 | 0.52 | 1.00 [0.44-1.00] 3/3 | 1.00 [0.44-1.00] 3/3 | " \
           "0.00 [0.00-0.56] 0/3 |" in md
    assert "| poi | dc | 2 | 10 | 0.52 | 1.00 [0.44-1.00] 3/3 | 1.00 [0.44-1.00] 3/3 | " \
           "1.00 [0.44-1.00] 3/3 |" in md
    import csv

    with open(res / "report" / "byzantine.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 * 2 * 2 * 3  # approaches x rules x styles x byzantine counts
    four = [r for r in rows if r["byzantine"] == "4" and r["byzantine_style"] == "5"]
    assert {(r["approach"], r["rule"], r["correct"], r["runs"]) for r in four} == {
        (a, ru, "0", "3") for a in ("classical", "poi") for ru in ("dmvd", "dc")}


def test_report_counts_the_robots_the_contract_flags(tmp_path):
    """The Byzantine section gains the flag table: per setting the mean of flagged Byzantine
    robots, the runs where all were flagged and the honest robots flagged; classical runs
    (no flag columns) and runs without Byzantine robots stay out of it."""
    from experiment_manager.report.generate import flag_table

    spec = load_sweep(None, {"approach": "classical,poi", "rule": "dmvd,dc", "difficulty": "0.52",
                             "byzantine": "0,3", "byzantine_style": "5", "repetitions": 2, "robots": 20,
                             "out": str(tmp_path)})
    flags = {("dmvd", 0): 3.0, ("dmvd", 1): 2.0, ("dc", 0): 0.0, ("dc", 1): 0.0}
    with ResultStore(tmp_path) as store:
        for run in expand_grid(spec):
            extra = {}
            if run.approach == "poi":
                extra = dict(flagged_byzantine=flags[(run.rule, run.repetition)] if run.byzantine else 0.0,
                             flagged_honest=1.0 if (run.rule, run.repetition) == ("dmvd", 1) else 0.0)
            store.append(row_from_run(run, consensus=True, consensus_opinion="white", consensus_time_s=100.0,
                                      sim_time_s=100.0, wall_s=2.0, end_reason="consensus",
                                      final_white=run.robots - run.byzantine, final_black=0, **extra))
    from experiment_manager.results.store import read_results

    headers, rows = flag_table(read_results(tmp_path))
    table = [dict(zip(headers, r)) for r in rows]
    assert [(t["approach"], t["rule"], t["byzantine"]) for t in table] == [("poi", "dmvd", "3"), ("poi", "dc", "3")]
    assert table[0]["flagged Byzantine (mean)"] == "2.5 of 3" and table[0]["all flagged (runs)"] == "1/2"
    assert table[0]["flagged honest (mean)"] == "0.5" and table[0]["correct"] == "2/2"
    assert table[1]["flagged Byzantine (mean)"] == "0.0 of 3" and table[1]["all flagged (runs)"] == "0/2"
    result = generate_report(str(tmp_path))
    md = open(os.path.join(result.out_dir, "report.md")).read()
    assert "| poi | dmvd | 5 | 20 | 3 | 2 | 2.5 of 3 | 1/2 | 0.5 | 2/2 |" in md
    with open(os.path.join(result.out_dir, "byzantine_flags.csv"), newline="") as fh:
        flag_csv = list(csv.DictReader(fh))
    assert [(f["approach"], f["rule"], f["byzantine_style"], f["byzantine"], f["runs"], f["flagged_byzantine_mean"],
             f["all_flagged_runs"], f["flagged_honest_mean"], f["correct"]) for f in flag_csv] == [
        ("poi", "dmvd", "5", "3", "2", "2.5000", "1", "0.5000", "2"),
        ("poi", "dc", "5", "3", "2", "0.0000", "0", "0.0000", "2")]


def test_report_of_several_directories_is_one_data_set(tmp_path, capsys):
    """A sweep run in pieces is reported as one: rows of every directory, figures into the
    first's report/; the same run id in two directories is refused, naming both."""
    a, b = tmp_path / "a", tmp_path / "b"
    fill(a, approach="classical", difficulty="0.52", rule="dc", reps=3)
    fill(b, approach="poi", difficulty="0.52", rule="dc", reps=2)
    assert report_cli.main([str(a), str(b), "-q"]) == 0
    md = (a / "report" / "report.md").read_text()
    assert "Runs: 5 in 2 settings" in md
    capsys.readouterr()
    assert report_cli.main([str(a), str(a), "-q"]) == 2
    err = capsys.readouterr().err
    assert "is in both" in err and str(a) in err
    assert "--duplicate-runs last" in err


def test_report_counts_a_run_in_two_directories_once_with_duplicate_runs_last(tmp_path, capsys):
    """A cell topped up into another directory repeats the first seeds' run ids: with
    ``--duplicate-runs last`` each counts once, the copy of the directory listed last wins,
    and the report says how many were merged."""
    old, new = tmp_path / "old", tmp_path / "new"
    runs = fill(old, approach="classical", difficulty="0.52", rule="dc", reps=3)
    fill(new, approach="classical", difficulty="0.52", rule="dc", reps=5)  # seeds 0-2 again
    assert report_cli.main([str(old), str(new), "-q", "--duplicate-runs", "last"]) == 0
    md = (old / "report" / "report.md").read_text()
    assert "Runs: 5 in 1 settings (3 run ids found in two directories counted once" in md
    assert "3 run ids were in two directories" in capsys.readouterr().err
    first_id = runs[0].run_id
    was = next(r for r in load_results_dirs([old])[0] if r["run_id"] == first_id)["consensus_opinion"]
    now = "black" if was == "white" else "white"
    rerun = tmp_path / "rerun"  # run r00 again, ending on the other opinion
    with ResultStore(rerun) as store:
        store.append(row_from_run(runs[0], consensus=True, consensus_opinion=now,
                                  consensus_time_s=300.0, sim_time_s=300.0, wall_s=6.0,
                                  end_reason="consensus", final_white=0, final_black=10))
    for order, expected in (([old, rerun], now), ([rerun, old], was)):
        rows, _, replaced = load_results_dirs(order, "last")
        kept = [r for r in rows if r["run_id"] == first_id]
        assert replaced == 1 and len(rows) == 3 and len(kept) == 1
        assert kept[0]["consensus_opinion"] == expected
    with pytest.raises(ReportError, match="duplicate_runs must be one of"):
        load_results_dirs([old], "first")

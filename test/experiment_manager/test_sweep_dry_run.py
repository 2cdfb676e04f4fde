"""``sweep --dry-run``: the grid against its results directory, and the projected wall time,
without starting a run or writing a file (no ROS graph)."""
import os

import pytest

from experiment_manager.cli import sweep as sweep_cli
from experiment_manager.results.store import ResultStore, row_from_run
from experiment_manager.spec.grid import expand_grid
from experiment_manager.spec.load import load_sweep
from experiment_manager.sweep.estimate import MIN_TIMED_RUNS, estimate_sweep

GRID = ["--robots", "4", "--approach", "classical,poi", "--rule", "dc,dmvd", "--difficulty", "0.52",
        "--repetitions", "4", "--jobs", "2"]


def grid(out_dir):
    spec = load_sweep(None, {"robots": 4, "approach": "classical,poi", "rule": "dc,dmvd",
                             "difficulty": "0.52", "repetitions": 4, "jobs": 2, "out": str(out_dir)})
    return spec, expand_grid(spec)


def record(out_dir, runs, wall_s):
    with ResultStore(out_dir) as store:
        for run in runs:
            store.append(row_from_run(run, consensus=True, consensus_opinion="white",
                                      consensus_time_s=100.0, sim_time_s=100.0, wall_s=wall_s(run),
                                      end_reason="consensus", final_white=run.robots, final_black=0))


def test_dry_run_counts_the_runs_done_and_projects_the_rest_from_their_wall_times(tmp_path, capsys):
    out = tmp_path / "res"
    _, runs = grid(out)
    walls = {"classical": 2.0, "poi": 40.0}
    # classical dc: 3 of 4 done (timed by its own rule); poi dc: 1 done, poi dmvd: none (timed
    # by poi dc's one run: fewer than MIN_TIMED_RUNS of its own rule); classical dmvd: none
    done = [r for r in runs if r.approach == "classical" and r.rule == "dc"][:3] + \
           [r for r in runs if r.approach == "poi" and r.rule == "dc"][:1]
    record(out, done, lambda run: walls[run.approach])
    before = sorted(os.listdir(out))
    assert sweep_cli.main(["sweep", *GRID, "--out", str(out), "--dry-run"]) == 0
    text = capsys.readouterr().out
    assert sorted(os.listdir(out)) == before  # nothing started, nothing written
    assert f"16 runs; 4 already in {out}" in text and "12 to run" in text
    lines = {tuple(line.split()[:2]): line for line in text.splitlines() if line.startswith(("classical", "poi"))}
    assert lines[("classical", "dc")].split()[3:7] == ["|", "4", "3", "1"]
    assert "2.0 s" in lines[("classical", "dc")] and "any rule" not in lines[("classical", "dc")]
    assert "2.0 s" in lines[("classical", "dmvd")] and "3 any rule" in lines[("classical", "dmvd")]
    assert "40.0 s" in lines[("poi", "dmvd")] and "1 any rule" in lines[("poi", "dmvd")]
    # left: classical 1 + 4 runs at 2 s, poi 3 + 4 runs at 40 s, over 2 jobs
    assert f"at --jobs 2: {round((5 * 2.0 + 7 * 40.0) / 2 / 60)} min" in text


def test_dry_run_says_unknown_without_a_timed_run_and_creates_no_directory(tmp_path, capsys):
    out = tmp_path / "never"
    assert sweep_cli.main(["sweep", *GRID, "--out", str(out), "--dry-run"]) == 0
    text = capsys.readouterr().out
    assert not out.exists()
    assert "16 runs; 0 already" in text and "unknown" in text
    assert "plus 16 runs of approaches and swarm sizes with no run" in text


def test_estimate_prefers_the_rules_own_runs_once_there_are_enough(tmp_path):
    _, runs = grid(tmp_path)
    poi_dc = [r for r in runs if r.approach == "poi" and r.rule == "dc"]
    poi_dmvd = [r for r in runs if r.approach == "poi" and r.rule == "dmvd"]
    rows = [row_from_run(r, wall_s=10.0) for r in poi_dc[:MIN_TIMED_RUNS]] + \
           [row_from_run(r, wall_s=100.0) for r in poi_dmvd[:1]]
    est = {(s.approach, s.rule): s for s in estimate_sweep(runs, rows, jobs=1).settings}
    assert est[("poi", "dc")].wall_per_run_s == 10.0 and est[("poi", "dc")].timed_by_rule
    # dmvd has one timed run: the approach's median over all four timed runs times it
    assert est[("poi", "dmvd")].wall_per_run_s == pytest.approx(10.0) and not est[("poi", "dmvd")].timed_by_rule
    assert est[("poi", "dmvd")].measured_runs == MIN_TIMED_RUNS + 1
    assert est[("classical", "dc")].wall_per_run_s is None and est[("classical", "dc")].slot_s is None


def test_dry_run_refuses_a_bad_grid_like_a_sweep(tmp_path, capsys):
    assert sweep_cli.main(["sweep", "--rule", "dmxd", "--out", str(tmp_path / "x"), "--dry-run"]) == 2
    assert "dmxd" in capsys.readouterr().err

"""analyze recomputes consensus, time, counts and chain figures from crafted run bags."""
from __future__ import annotations

import csv

import pytest

from bags_helpers import Scenario, consensus_scenario, make_run, write_scenario
from experiment_manager.bags.analyze import (
    DETERMINISTIC_COLUMNS,
    analyze_bag,
    analyze_path,
    compare_with_results,
    replay_stop_condition,
)
from experiment_manager.cli import analyze as analyze_cli
from experiment_manager.results.store import RESULT_COLUMNS, ResultStore, row_from_run


def test_consensus_time_counts_and_trajectory(tmp_path):
    sc = consensus_scenario(robots=4)
    a = analyze_bag(write_scenario(tmp_path / "run", sc))
    assert a.run_id == sc.run.run_id
    assert a.outcome.consensus and a.outcome.opinion == 0 and a.outcome.reason == "consensus"
    # the last change is published at tick 57: the arena sees it (and consensus) at tick 58
    assert a.recomputed.tick == 58 == a.outcome.end_tick
    assert a.consensus_time_s == 5.8 == a.row["consensus_time_s"]
    assert (a.row["final_white"], a.row["final_black"]) == (4, 0)
    assert a.row["consensus_opinion"] == "white" and a.row["correct"] is True
    assert a.row["end_reason"] == "consensus" and a.row["sim_time_s"] == 5.8
    assert a.trajectory == [(0, 0, 0), (0, 1, 1), (0, 2, 0), (0, 3, 1), (5, 0, 1), (9, 0, 0),
                            (47, 1, 0), (57, 3, 0)]
    assert a.opinion_counts()[-1] == (57, 4, 0)
    assert a.opinion_counts()[0] == (0, 2, 2)
    assert a.row["blocks"] is None  # classical
    assert a.warnings == []
    assert set(a.row) <= set(RESULT_COLUMNS)


def test_byzantine_robots_do_not_count(tmp_path):
    sc = consensus_scenario(robots=6, byzantine=2)
    byz = set(sc.plan.byzantine_ids)
    assert len(byz) == 2
    # Byzantine robots keep a black opinion throughout
    for r in byz:
        sc.plan.robots[r]["initial_opinion"] = 1
    sc.changes = [c for c in sc.changes if c[1] not in byz]
    honest_black = [r for r in sc.robot_ids if r not in byz and sc.initial(r) == 1]
    sc.changes = [(5, 0, 1), (9, 0, 0)] + [(20 + 10 * i, r, 0) for i, r in enumerate(honest_black)]
    sc.end_tick = sc.changes[-1][0] + 1
    sc.white, sc.black = 4, 0
    a = analyze_bag(write_scenario(tmp_path / "byz", sc))
    assert a.byzantine_ids == sorted(byz)
    assert a.outcome.consensus and a.recomputed.tick == sc.end_tick
    assert (a.row["final_white"], a.row["final_black"]) == (4, 0)
    assert a.warnings == []


def test_max_time_without_consensus(tmp_path):
    run, plan = make_run(robots=4, max_time=5.0)
    sc = Scenario(run, plan, changes=[(47, 1, 0)], end_tick=50, consensus=False, opinion=0,
                  reason="max_time", white=3, black=1)
    a = analyze_bag(write_scenario(tmp_path / "mt", sc))
    assert not a.outcome.consensus and a.outcome.reason == "max_time"
    assert a.recomputed == type(a.recomputed)(50, False, 0, "max_time", 3, 1)
    assert a.row["consensus_time_s"] is None and a.row["sim_time_s"] == 5.0
    assert a.row["correct"] is False and a.row["consensus_opinion"] is None
    assert a.warnings == []


def test_chain_figures(tmp_path):
    sc = consensus_scenario(robots=4, approach="poa")
    a = analyze_bag(write_scenario(tmp_path / "poa", sc))
    r = a.row
    assert r["blocks"] == 13  # max final height
    assert r["reorgs"] == 0 + 1 + 2 + 3 and r["orphaned_blocks"] == 12
    assert r["rejected_blocks"] == 4 and r["txs"] == 3 + 4 + 5 + 6
    assert r["mean_block_interval_s"] == round(5.8 / 13, 3)
    assert a.forks == 4 and a.chains[2]["head_hash"] == "02" * 32
    assert a.warnings == []


def test_run_end_that_disagrees_with_the_states_is_reported(tmp_path):
    sc = consensus_scenario(robots=4)
    sc.end_tick = 70  # the arena claims a later tick than the states allow
    a = analyze_bag(write_scenario(tmp_path / "bad", sc, outcome=False))
    assert a.outcome.end_tick == 70  # the row follows the arena's verdict ...
    assert any("disagrees with the states" in w and "tick 58" in w for w in a.warnings)


def test_without_run_end_the_verdict_is_recomputed(tmp_path):
    sc = consensus_scenario(robots=4)
    a = analyze_bag(write_scenario(tmp_path / "noend", sc, run_end=False))
    assert a.run_end is None and a.outcome.end_tick == 58 and a.outcome.consensus
    assert a.row["wall_s"] == 1.25  # from /run/outcome
    assert any("no /arena/run_end" in w for w in a.warnings)


def test_replay_edge_cases():
    # a single robot agrees with itself at tick 0
    assert replay_stop_condition({0: [(0, 1, False, False)]}).tick == 0
    # a change at tick 0 (after the first step) counts from tick 1
    v = replay_stop_condition({0: [(0, 0, False, False)], 1: [(0, 1, False, False),
                                                              (0, 0, False, False)]})
    assert v.tick == 1 and v.consensus
    # consensus exactly at max_ticks still counts as consensus
    v = replay_stop_condition({0: [(0, 0, False, False)], 1: [(0, 1, False, False),
                                                              (9, 0, False, False)]},
                              max_ticks=10)
    assert v.tick == 10 and v.consensus
    # no stop on consensus: runs to max time
    v = replay_stop_condition({0: [(0, 0, False, False)], 1: [(0, 0, False, False)]},
                              max_ticks=10, stop_on_consensus=False)
    assert v.tick == 10 and v.reason == "max_time"
    # states end before the run would: unknown
    assert replay_stop_condition({0: [(0, 0, False, False)], 1: [(0, 1, False, False)]}) is None


def expected_row(sc):
    """The results row a sweep would store for ``consensus_scenario(robots=4)``, written from
    the scenario's definition, not from analyze_bag: the last black robot turns white at
    tick 57, the arena sees consensus at tick 58 = 5.8 s (10 ticks/s), all 4 robots white."""
    outcome = dict(consensus=True, consensus_opinion="white", correct=True,
                   consensus_time_s=5.8, end_reason="consensus", sim_time_s=5.8,
                   final_white=4, final_black=0, wall_s=1.25)
    if sc.chain:  # robot r reports height 10 + r, 1 fork, r reorgs, 2r orphans, 1 rejected,
        # 2 deferred, r % 2 equivocations, 3 + r transactions: max height 13, sums 4, 0+1+2+3,
        # 2*(0+1+2+3), 4, 8, 2, 12 + 6
        outcome.update(blocks=13, forks=4, reorgs=6, orphaned_blocks=12, rejected_blocks=4,
                       deferred_blocks=8, equivocations=2, txs=18, mean_block_interval_s=round(5.8 / 13, 3))
    return row_from_run(sc.run, **outcome)


@pytest.fixture()
def sweep_like(tmp_path):
    """OUT/bags/<run_id> for three runs plus OUT/results.* holding the rows the scenarios
    define (worked out by hand, independent of analyze_bag)."""
    out = tmp_path / "sweep"
    scs = [consensus_scenario(robots=4), consensus_scenario(robots=4, approach="poa"),
           consensus_scenario(robots=4, seed=7)]
    analyses = []
    for sc in scs:
        bag = write_scenario(out / "bags" / sc.run.run_id, sc)
        analyses.append(analyze_bag(bag))
    with ResultStore(out) as store:
        for sc in scs:
            store.append(expected_row(sc))
    return out, analyses


def test_directory_of_bags_agrees_with_results(sweep_like):
    out, analyses = sweep_like
    found, errors = analyze_path(out / "bags")
    assert not errors and sorted(a.run_id for a in found) == sorted(a.run_id for a in analyses)
    check = compare_with_results(found, out)
    assert check == {"compared": 3, "mismatches": [], "missing": []}
    check = compare_with_results(found, out / "results.csv")
    assert check["compared"] == 3 and not check["mismatches"]
    assert "wall_s" not in DETERMINISTIC_COLUMNS and "consensus_time_s" in DETERMINISTIC_COLUMNS


def test_cli_table_csv_and_check(sweep_like, tmp_path, capsys):
    out, analyses = sweep_like
    rc = analyze_cli.main([str(out), "--csv", str(tmp_path / "rows.csv"),
                           "--trajectories", str(tmp_path / "traj")])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "approach" in text and "exit_p" in text  # the sweep's summary table
    assert "3 of 3 runs agree" in text
    with open(tmp_path / "rows.csv") as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == RESULT_COLUMNS and len(rows) == 4
    got = {r[0]: dict(zip(rows[0], r)) for r in rows[1:]}
    for a in analyses:
        assert got[a.run_id]["consensus_time_s"] == "5.8"
    traj = (tmp_path / "traj" / f"{analyses[0].run_id}.csv").read_text().splitlines()
    assert traj[0] == "tick,time_s,robot_id,opinion" and "57,5.7,3,0" in traj


def test_cli_reports_a_mismatch(sweep_like, capsys):
    out, analyses = sweep_like
    with ResultStore(out) as store:
        (row,) = [r for r in store.rows() if r["run_id"] == analyses[0].run_id]
        row = dict(row, consensus_time_s=9.9)
        store.append(row, replace=True)
    rc = analyze_cli.main([str(out / "bags")])
    captured = capsys.readouterr()
    assert rc == 1
    assert f"MISMATCH {analyses[0].run_id} consensus_time_s" in captured.err

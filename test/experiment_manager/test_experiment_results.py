"""ResultStore: append, resume, CSV/sqlite agreement, kill safety."""
import csv
import os
import pathlib
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time

import pytest

from experiment_manager.results.store import (
    CHAIN_COLUMNS,
    RESULT_COLUMNS,
    DuplicateRunError,
    ResultStore,
    read_results,
    read_results_csv,
    row_from_run,
)
from experiment_manager.spec.grid import expand_grid
from experiment_manager.spec.load import load_sweep

PKG = pathlib.Path(__file__).resolve().parents[2] / "src" / "experiment_manager"


def make_row(i, approach="poi"):
    r = {"run_id": f"run-{i:03d}", "approach": approach, "rule": "dc", "robots": 10,
         "black_share": 0.52 / 1.52, "difficulty": 0.52, "byzantine": 0, "byzantine_style": 5,
         "seed": 1000 + i, "consensus": True, "consensus_opinion": "white", "correct": True,
         "consensus_time_s": 100.5 + i, "final_white": 10, "final_black": 0, "wall_s": 2.0,
         "realtime_factor": 50.25, "contract": "strobel", "isolation": "composed",
         "max_time": 1000.0}
    if approach != "classical":
        r.update(blocks=40 + i, reorgs=1, orphaned_blocks=2, rejected_blocks=0, txs=300,
                 mean_block_interval_s=2.5, seal_cpu_s=0.1, verify_cpu_s=0.2)
    return r


def csv_rows(path):
    with open(path, newline="") as fh:
        return list(csv.reader(fh))


def assert_consistent(out_dir):
    """The CSV mirrors sqlite exactly: header once, same rows, same order."""
    store = ResultStore(out_dir)
    try:
        rows = store.rows()
    finally:
        store.close()
    lines = csv_rows(os.path.join(out_dir, "results.csv"))
    assert lines[0] == list(RESULT_COLUMNS)
    assert sum(1 for line in lines if line == list(RESULT_COLUMNS)) == 1
    assert [line[0] for line in lines[1:]] == [r["run_id"] for r in rows]
    assert all(len(line) == len(RESULT_COLUMNS) for line in lines)
    assert read_results_csv(os.path.join(out_dir, "results.csv")) == rows
    return rows


def test_columns_cover_the_brief():
    required = """run_id approach rule robots black_share difficulty byzantine byzantine_style seed
    consensus correct consensus_time_s final_white final_black wall_s realtime_factor blocks
    reorgs orphaned_blocks rejected_blocks txs mean_block_interval_s seal_cpu_s verify_cpu_s
    contract isolation max_time""".split()
    assert set(required) <= set(RESULT_COLUMNS)
    assert len(set(RESULT_COLUMNS)) == len(RESULT_COLUMNS)
    assert RESULT_COLUMNS[0] == "run_id"


def test_append_and_read_back(tmp_path):
    with ResultStore(tmp_path) as store:
        assert store.completed_run_ids() == set() and len(store) == 0
        store.append(make_row(1))
        store.append(make_row(2, approach="classical"))
        assert store.completed_run_ids() == {"run-001", "run-002"}
        assert "run-001" in store and len(store) == 2
        rows = store.rows()
    assert rows[0]["consensus"] == 1 and rows[0]["blocks"] == 41
    assert rows[0]["consensus_time_s"] == 101.5 and rows[0]["realtime_factor"] == 50.25
    assert all(rows[1][c] is None for c in CHAIN_COLUMNS)  # empty for classical
    lines = csv_rows(tmp_path / "results.csv")
    assert lines[2][RESULT_COLUMNS.index("blocks")] == ""
    assert lines[1][RESULT_COLUMNS.index("consensus")] == "1"
    con = sqlite3.connect(tmp_path / "results.sqlite")
    assert [r[0] for r in con.execute("SELECT run_id FROM runs ORDER BY rowid")] == \
        ["run-001", "run-002"]
    pk = [r for r in con.execute("PRAGMA table_info(runs)") if r[5]]
    assert [r[1] for r in pk] == ["run_id"]
    con.close()
    assert_consistent(tmp_path)
    assert read_results(tmp_path) == rows


def test_rejects_unknown_columns_and_duplicates(tmp_path):
    with ResultStore(tmp_path) as store:
        with pytest.raises(ValueError, match="consensus_tme_s"):
            store.append({**make_row(1), "consensus_tme_s": 3.0})
        with pytest.raises(ValueError, match="blocks"):
            store.append({**make_row(1), "blocks": "many"})
        store.append(make_row(1))
        with pytest.raises(DuplicateRunError):
            store.append(make_row(1))
        changed = {**make_row(1), "wall_s": 9.0}
        store.append(changed, replace=True)
        assert store.rows()[0]["wall_s"] == 9.0 and len(store) == 1
    assert_consistent(tmp_path)


def test_resume_skips_completed(tmp_path):
    with ResultStore(tmp_path) as store:
        for i in range(3):
            store.append(make_row(i))
    with ResultStore(tmp_path) as store:  # "re-running the same command"
        done = store.completed_run_ids()
        todo = [i for i in range(6) if f"run-{i:03d}" not in done]
        assert todo == [3, 4, 5]
        for i in todo:
            store.append(make_row(i))
    rows = assert_consistent(tmp_path)
    assert [r["run_id"] for r in rows] == [f"run-{i:03d}" for i in range(6)]


def test_half_written_csv_line_is_repaired(tmp_path):
    with ResultStore(tmp_path) as store:
        store.append(make_row(1))
        store.append(make_row(2))
    with open(tmp_path / "results.csv", "a") as fh:  # a killed writer's partial line
        fh.write("run-003,poi,dc,10,0.34")
    with ResultStore(tmp_path) as store:
        assert store.completed_run_ids() == {"run-001", "run-002"}
        store.append(make_row(3))
    rows = assert_consistent(tmp_path)
    assert [r["run_id"] for r in rows] == ["run-001", "run-002", "run-003"]


def test_kill_between_commit_and_csv(tmp_path, monkeypatch):
    store = ResultStore(tmp_path)
    store.append(make_row(1))

    def die(*a, **k):
        raise KeyboardInterrupt("killed before the CSV line")
    monkeypatch.setattr(store, "_append_csv_line", die)
    with pytest.raises(KeyboardInterrupt):
        store.append(make_row(2))
    store.close()
    monkeypatch.undo()
    assert len(csv_rows(tmp_path / "results.csv")) == 2  # header + run 1
    rows = assert_consistent(tmp_path)  # reopening restored the CSV from sqlite
    assert [r["run_id"] for r in rows] == ["run-001", "run-002"]


def test_csv_deleted_or_truncated_is_rebuilt(tmp_path):
    with ResultStore(tmp_path) as store:
        store.append(make_row(1))
    os.remove(tmp_path / "results.csv")
    assert_consistent(tmp_path)
    (tmp_path / "results.csv").write_text("")
    rows = assert_consistent(tmp_path)
    assert len(rows) == 1


def test_orphaned_csv_is_imported(tmp_path):
    with ResultStore(tmp_path) as store:
        store.append(make_row(1))
        store.append(make_row(2, approach="classical"))
        expected = store.rows()
    os.remove(tmp_path / "results.sqlite")
    with open(tmp_path / "results.csv", "a") as fh:
        fh.write("run-009,poi,d")  # and a torn last line
    with ResultStore(tmp_path) as store:
        assert store.rows() == expected
    assert_consistent(tmp_path)


def test_row_from_run():
    spec = load_sweep(None, {"approach": "classical,poi", "repetitions": 1})
    classical, poi = expand_grid(spec)
    row = row_from_run(poi, consensus=True, consensus_opinion=0, consensus_time_s=80.0,
                       sim_time_s=80.0, wall_s=2.0, final_white=10, final_black=0, blocks=12,
                       end_reason="consensus")
    assert row["correct"] is True and row["consensus_opinion"] == "white"
    assert row["realtime_factor"] == 40.0 and row["run_id"] == poi.run_id
    assert row["seed"] == poi.seed and row["black_share"] == poi.black_share
    wrong = row_from_run(classical, consensus=True, consensus_opinion="black", blocks=3)
    assert wrong["correct"] is False and wrong["blocks"] is None
    timeout = row_from_run(classical, consensus=False, sim_time_s=5000.0, end_reason="max_time")
    assert timeout["correct"] is False and timeout["consensus_time_s"] is None


WRITER = textwrap.dedent("""
    import sys
    from experiment_manager.results.store import ResultStore
    out, start = sys.argv[1], int(sys.argv[2])
    store = ResultStore(out)
    i = start
    for _ in sys.stdin:  # one "go" per row: the parent decides when a row is in flight
        rid = f"run-{i:05d}"
        store.append({"run_id": rid, "approach": "poi", "rule": "dc", "robots": 10,
                      "difficulty": 0.52, "black_share": 0.342, "consensus": 1,
                      "correct": 1, "consensus_time_s": i * 1.5, "wall_s": 0.01,
                      "blocks": i, "txs": i * 7})
        print(rid, flush=True)
        i += 1
""")


def test_sigkill_at_random_moments_loses_at_most_the_run_in_flight(tmp_path):
    script = tmp_path / "writer.py"
    script.write_text(WRITER)
    out = tmp_path / "res"
    env = {**os.environ, "PYTHONPATH": str(PKG) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    confirmed = []
    start = 0
    # kill delays after the last "go": before, during and after that row's append
    for k, delay in enumerate([0.0, 0.0002, 0.0005, 0.001, 0.002, 0.004, 0.02]):
        proc = subprocess.Popen([sys.executable, str(script), str(out), str(start)],
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                env=env)
        for _ in range(5 + k):
            proc.stdin.write("go\n")
            proc.stdin.flush()
            line = proc.stdout.readline()
            assert line, "writer died"
            confirmed.append(line.strip())
        proc.stdin.write("go\n")  # this row is in flight when the kill lands
        proc.stdin.flush()
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        proc.stdin.close()
        proc.stdout.close()
        rows = assert_consistent(out)
        ids = [r["run_id"] for r in rows]
        assert set(confirmed) <= set(ids)  # nothing acknowledged was lost
        assert len(ids) - len(confirmed) <= 1  # at most the run in flight
        confirmed = ids  # an unacknowledged row that made it in is stored for good
        start = int(ids[-1].split("-")[1]) + 1
    rows = assert_consistent(out)
    assert len({r["run_id"] for r in rows}) == len(rows) >= 5 * 7

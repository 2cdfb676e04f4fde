"""``sweep --executor dask``: a real LocalCluster of two worker processes on loopback.

Rows land once each in the client's results store, a re-run resumes (no run again), a worker
killed in the middle of a run has that run retried elsewhere (and its run's processes die with
it), and the bad uses of the flags are refused with exit code 2.
"""
from __future__ import annotations

import csv
import os
import signal
import threading
import time

import pytest

from experiment_manager.cli import sweep as sweep_cli
from experiment_manager.run.secret import SecretFileError, load_or_create_secret
from experiment_manager.sweep.dask import (
    DomainLease,
    RunOnWorkerFailed,
    SweepWorkerSetup,
    _collect_artifacts,
    _install_secret,
    _write_artifacts,
    choose_work_dir,
)

distributed = pytest.importorskip("distributed")

DOMAIN_BASE = 63  # the client's ROS_DOMAIN_ID: workers lease domains 64, 65, ... on this host
SWEEP = ["--robots", "3", "--approach", "classical", "--rule", "dc", "--difficulty", "0.52",
         "--repetitions", "4", "--max-time", "30", "--no-record"]


@pytest.fixture
def cluster(monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(DOMAIN_BASE))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, silence_logs=40) as lc:
        yield lc


def _rows(out):
    with open(out / "results.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def test_dask_sweep_streams_rows_once_resumes_and_retries_a_killed_workers_run(cluster, tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["sweep", *SWEEP, "--out", str(out), "--executor", "dask", "--scheduler", cluster.scheduler_address]
    result = {}
    sweep = threading.Thread(target=lambda: result.setdefault("rc", sweep_cli.main(argv)))
    sweep.start()
    with distributed.Client(cluster.scheduler_address, set_as_default=False) as watcher:
        victim = None
        while victim is None and sweep.is_alive():  # the first worker seen running a run
            busy = {w: keys for w, keys in watcher.processing().items() if keys}
            victim = sorted(busy)[0] if busy else None
            time.sleep(0.2)
        assert victim is not None, "no run was ever running on a worker"
        pid = watcher.run(os.getpid, workers=[victim])[victim]
        import psutil

        children = []
        while not children and sweep.is_alive():  # into the run: its child process is up
            children = psutil.Process(pid).children(recursive=True)
            time.sleep(0.2)
        assert children, "the worker runs its run in a child process"
        time.sleep(0.5)
        os.kill(pid, signal.SIGKILL)
        psutil.wait_procs(children, timeout=30)
        assert not [c for c in children if c.is_running() and c.status() != psutil.STATUS_ZOMBIE], \
            "the killed worker's run process must die with it"
    sweep.join(timeout=600)
    assert not sweep.is_alive()
    assert result["rc"] == 0
    rows = _rows(out)
    assert len(rows) == 4
    assert len({r["run_id"] for r in rows}) == 4  # once each, the retried run included
    assert all(r["end_reason"] in ("consensus", "max_time") for r in rows)
    text = capsys.readouterr().out
    assert "again (its worker was lost" in text  # the killed worker's run started a second time
    assert "runs per worker this session:" in text
    for r in rows:  # the workers ran in DIR itself (a shared file system): their files are there
        assert (out / "trajectories" / f"{r['run_id']}.csv").is_file()
    assert load_or_create_secret(out)  # the client's secret, untouched

    # the same command again: every run already done, none submitted, the store unchanged
    assert sweep_cli.main(argv) == 0
    text = capsys.readouterr().out
    assert "4 of 4 runs already done" in text
    assert _rows(out) == rows


def test_dask_flags_are_checked_before_any_run(tmp_path, capsys):
    base = ["sweep", *SWEEP, "--out", str(tmp_path / "o")]
    assert sweep_cli.main(base + ["--executor", "dask"]) == 2
    assert "--executor dask needs --scheduler" in capsys.readouterr().err
    assert sweep_cli.main(base + ["--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert "--scheduler needs --executor dask" in capsys.readouterr().err
    assert sweep_cli.main(base + ["--executor", "dask", "--scheduler", "127.0.0.1:8786"]) == 2
    assert "expected PROTOCOL://HOST:PORT" in capsys.readouterr().err
    assert not (tmp_path / "o" / "results.csv").exists()


def test_domain_leases_on_one_host_never_overlap_and_free_on_release(tmp_path):
    first, second = DomainLease(63, lock_dir=tmp_path), DomainLease(63, lock_dir=tmp_path)
    assert first.acquire() == 64
    assert second.acquire() == 65  # 64 is held by another holder on this host
    first.release()
    third = DomainLease(63, lock_dir=tmp_path)
    assert third.acquire() == 64
    second.release()
    third.release()


def test_a_worker_without_the_clients_directory_runs_in_scratch_with_the_secret(tmp_path):
    secret = bytes(range(32))
    client_dir = tmp_path / "client-out"  # not on this "host": no secret.key there
    scratch = tmp_path / "worker-local" / "poi-sweep-k"
    assert choose_work_dir(client_dir, secret, scratch) == (scratch, False)
    assert not client_dir.exists()  # a worker never creates DIR on its host
    assert load_or_create_secret(scratch) == secret
    assert oct(os.stat(scratch / "secret.key").st_mode & 0o777) == "0o600"
    assert choose_work_dir(client_dir, secret, scratch) == (scratch, False)  # again: the same file, kept
    with pytest.raises(SecretFileError):
        _install_secret(scratch, bytes(32))  # a scratch directory of another secret is refused
    _install_secret(client_dir, secret)  # now this host sees DIR (a shared file system)
    assert choose_work_dir(client_dir, secret, scratch) == (client_dir, True)
    assert choose_work_dir(client_dir, bytes(32), scratch / "other")[1] is False  # same path, other DIR
    assert "00010203" not in repr(SweepWorkerSetup(str(client_dir), secret, "k", 63))  # dask logs plugins by repr


def test_artifacts_from_a_worker_land_only_under_their_directories(tmp_path):
    _write_artifacts(tmp_path, {"trajectories/r1.csv": b"tick\n", "bags/r1/r1.mcap": b"x"})
    assert (tmp_path / "trajectories" / "r1.csv").read_bytes() == b"tick\n"
    for bad in ("results.csv", "../escape.csv", "trajectories/../results.csv", "/etc/x"):
        with pytest.raises(RunOnWorkerFailed):
            _write_artifacts(tmp_path, {bad: b"no"})
    assert not (tmp_path / "results.csv").exists() and not (tmp_path.parent / "escape.csv").exists()


def test_a_scratch_workers_run_files_reach_the_clients_directory(tmp_path):
    scratch, client = tmp_path / "scratch", tmp_path / "client"
    files = {"trajectories/r7.csv": b"tick,time_s\n", "snapshots/r7.json": b"{}",
             "bags/r7/r7_0.mcap": b"\x89MCAP", "bags/r7/metadata.yaml": b"x: 1\n",
             "trajectories/r8.csv": b"another run", "trajectories/r70.csv": b"another run",
             "logs/r7/nodes.log": b"stays on the worker"}
    for rel, data in files.items():
        (scratch / rel).parent.mkdir(parents=True, exist_ok=True)
        (scratch / rel).write_bytes(data)
    sent = _collect_artifacts(scratch, "r7")
    assert set(sent) == {"trajectories/r7.csv", "snapshots/r7.json", "bags/r7/r7_0.mcap", "bags/r7/metadata.yaml"}
    _write_artifacts(client, sent)
    for rel in sent:
        assert (client / rel).read_bytes() == files[rel]

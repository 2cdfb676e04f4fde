"""Runs that would never end, stopped: the wall-clock limit a grid states and a running run
cancelled from the command line and from the dashboard. Real sweeps over real DDS (``sweep`` as a
subprocess); a run lasts 600 simulated seconds at real-time pace, far longer than each test."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dashboard_server import Served, wait_for as _wait
from experiment_manager.sweep.status import read_status

DOMAIN = 41
SLOW = ["--robots", "3", "--approach", "classical", "--rule", "dc", "--max-time", "600", "--jobs", "1",
        "--set", "arena.pace=1", "--record", "false"]


def _sweep(args, **kw) -> subprocess.Popen:
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "experiment_manager.cli.sweep", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True, **kw)


def _states(out: Path) -> dict:
    try:
        status = read_status(out)
    except ValueError:
        return {}
    return {r["run_id"]: r["state"] for r in (status or {}).get("runs", [])}


def _node_processes(marker: str) -> list:
    """Processes whose command line names ``marker`` (a run's params file)."""
    found = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as fh:
                if marker.encode() in fh.read():
                    found.append(int(pid))
        except OSError:
            continue
    return found


def _finish(proc: subprocess.Popen, timeout: float) -> str:
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, 9)
        out, _ = proc.communicate()
        raise AssertionError("the sweep did not end:\n" + out[-3000:])
    return out


@pytest.mark.security(finding="front door 3", attack="a run that never ends (600 s simulated at real-time pace, "
                      "one process per node) in a grid stating `max_wall_s=15`", engine="all",
                      outcome="stopped at 15 s: every node process killed, the run recorded as failed with "
                              "`timed out ... wall-clock limit of 15 s (max_wall_s)`, earlier rows kept")
def test_a_run_past_its_wall_limit_is_stopped_and_recorded(tmp_path):
    from dashboard_server import store_rows as _store_rows
    from experiment_manager.results.store import read_results

    out = tmp_path / "out"
    _store_rows(out)  # results already in DIR: they must survive
    before = sorted(r["run_id"] for r in read_results(out))
    started = time.monotonic()
    proc = _sweep([*SLOW, "--repetitions", "1", "--isolation", "process", "--max-wall-s", "15", "--out", str(out)])
    text = _finish(proc, 120)
    elapsed = time.monotonic() - started
    assert proc.returncode == 1, text[-3000:]
    assert 15 <= elapsed < 90, elapsed
    (run_id, state), = [(k, v) for k, v in _states(out).items() if k not in before]
    assert state == "failed"
    log = (out / "failures.log").read_text()
    assert f"{run_id}: RunTimedOut" in log and "wall-clock limit of 15 s (max_wall_s)" in log
    assert _node_processes(str(out / "runs" / run_id / "params.yaml")) == []
    assert sorted(r["run_id"] for r in read_results(out)) == before


@pytest.mark.security(finding="front door 3", attack="a running run that would not end, stopped from the CLI "
                      "(`sweep --control FILE --cancel RUN`) and from the dashboard (POST /api/cancel)",
                      engine="all", outcome="each run stopped within seconds and recorded as cancelled, not failed; "
                                            "the sweep goes on to its next run and ends with exit 0")
def test_a_running_run_is_cancelled_from_the_cli_and_the_dashboard(tmp_path):
    out = tmp_path / "out"
    control = out / "dashboard" / "control.json"  # where the dashboard's launcher writes
    proc = _sweep([*SLOW, "--repetitions", "2", "--out", str(out), "--control", str(control)])
    dash = None
    try:
        first = _wait(lambda: next((k for k, v in _states(out).items() if v == "running"), None), 90,
                      "the first run to run")
        cli = subprocess.run([sys.executable, "-m", "experiment_manager.cli.sweep", "--control", str(control),
                              "--cancel", first], capture_output=True, text=True, timeout=60)
        assert cli.returncode == 0, cli.stderr
        _wait(lambda: _states(out).get(first) == "cancelled", 30, "the CLI's cancel")
        second = _wait(lambda: next((k for k, v in _states(out).items() if v == "running"), None), 90,
                       "the second run to run")
        dash = Served(out)
        status, body, _ = dash.post_json("/api/cancel", {"run_id": second})
        assert status == 200 and body == {"cancelled": second}
        _wait(lambda: _states(out).get(second) == "cancelled", 30, "the dashboard's cancel")
        text = _finish(proc, 60)
        assert proc.returncode == 0, text[-3000:]
        assert not (out / "failures.log").exists()
        assert "cancelled while it ran" in text
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, 9)
            proc.communicate()
        if dash is not None:
            dash.stop()

"""End to end: a real recorded sweep; analyze on its bags agrees with its results.csv.

Needs the whole run stack (arena, robots, supervisor) and an installed poi_interfaces that
matches msg/ (RunEnd.wall_s); skipped otherwise.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
rclpy = pytest.importorskip("rclpy")


def _stack_ready() -> str:
    from poi_interfaces.msg import RunEnd

    if "wall_s" not in RunEnd.get_fields_and_field_types():
        return "installed poi_interfaces lacks RunEnd.wall_s (rebuild msg/ into the venv)"
    try:
        import arena_sim.arena_node  # noqa: F401
        import epuck_agent.epuck_node  # noqa: F401
    except Exception as exc:  # noqa: BLE001
        return f"run stack not importable: {exc}"
    return ""


pytestmark = pytest.mark.skipif(bool(_stack_ready()), reason=_stack_ready() or "ready")


def _sweep(out: Path, domain: int, *extra: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOG_DIR="/tmp/roslog",
               AMENT_PREFIX_PATH=os.environ.get("AMENT_PREFIX_PATH") or sys.prefix)
    paths = [str(p) for p in sorted((ROOT / "src").iterdir()) if (p / "setup.py").exists()]
    env["PYTHONPATH"] = os.pathsep.join(paths + [env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    cmd = [sys.executable, "-m", "experiment_manager.cli.sweep", "--robots", "4",
           "--max-time", "300", "--record", "true", "--out", str(out), *extra]
    return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "out"
    proc = _sweep(out, 167, "--repetitions", "2")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out


def test_analyze_agrees_with_the_sweep(sweep, capsys):
    from experiment_manager.bags.analyze import analyze_path, compare_with_results
    from experiment_manager.cli import analyze as analyze_cli
    from experiment_manager.results.store import read_results

    rows = read_results(sweep)
    assert len(rows) == 2
    analyses, errors = analyze_path(sweep / "bags")
    assert not errors and len(analyses) == 2
    for a in analyses:
        assert not a.warnings, a.warnings
        assert a.recomputed.tick == a.outcome.end_tick
    check = compare_with_results(analyses, sweep)
    assert check["compared"] == 2 and check["mismatches"] == [], check
    # every column, the wall-clock ones too (they travel in RunEnd)
    check = compare_with_results(analyses, sweep, columns=[c for c in rows[0] if c != "seal_cpu_s"])
    assert check["mismatches"] == [], check
    rc = analyze_cli.main([str(sweep)])
    assert rc == 0
    assert "2 of 2 runs agree" in capsys.readouterr().out


def test_trajectories_match_the_sweeps(sweep):
    from experiment_manager.bags.analyze import analyze_path

    analyses, _ = analyze_path(sweep / "bags")
    for a in analyses:
        lines = (sweep / "trajectories" / f"{a.run_id}.csv").read_text().splitlines()[1:]
        ours = [f"{t},{t / 10:.1f},{r},{o}" for t, r, o in a.trajectory]
        assert ours == lines


def test_recording_is_deterministic(sweep, tmp_path):
    """The same run recorded again gives a byte-identical MCAP file."""
    proc = _sweep(tmp_path / "again", 169, "--repetitions", "1")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (bag,) = (tmp_path / "again" / "bags").iterdir()
    first = sweep / "bags" / bag.name
    from experiment_manager.bags.analyze import analyze_bag

    a, b = analyze_bag(first), analyze_bag(bag)
    assert a.message_counts == b.message_counts
    # message content and stamps are identical; only /arena/run_end's wall_s and the
    # /run/outcome text (wall time) may differ
    from experiment_manager.bags import io as bagio

    def content(p):
        with bagio.open_reader(p) as r:
            return [(c.topic, s, bytes(raw)) for c, s, raw in r.messages()
                    if c.topic not in ("/arena/run_end", bagio.OUTCOME_TOPIC)]

    assert content(first) == content(bag)


def test_analyze_gives_the_attack_and_flag_columns_of_a_chain_run(tmp_path):
    """A recorded PoI run with a withholding attacker: the bag gives the sweep's attack and flag columns."""
    from experiment_manager.bags.analyze import analyze_path, compare_with_results
    from experiment_manager.results.attack_metrics import ATTACK_COLUMNS
    from experiment_manager.results.flag_metrics import FLAG_COLUMNS
    from experiment_manager.results.store import read_results

    out = tmp_path / "attack"
    proc = _sweep(out, 171, "--approach", "poi", "--byzantine", "1", "--byzantine-style", "6",
                  "--repetitions", "1", "--max-time", "120")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (row,) = read_results(out)
    analyses, errors = analyze_path(out / "bags")
    assert not errors and len(analyses) == 1
    ours = analyses[0].row
    for col in ATTACK_COLUMNS[1:] + FLAG_COLUMNS:  # the hash share is None under PoI (nobody hashes)
        assert ours[col] is not None, col
    check = compare_with_results(analyses, out)
    assert check["compared"] == 1 and check["mismatches"] == [], check

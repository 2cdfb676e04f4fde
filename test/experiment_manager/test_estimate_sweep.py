"""End to end over real DDS: an estimate-task sweep (W-MSR on the radio and the token economy on
PoI chains), recorded; analyze recomputes its rows from the bags, reads the robots' token
balances back from the rebuilt chains, and the report draws both."""
from __future__ import annotations

import csv

import pytest
from test_bags_sweep import _stack_ready, _sweep

pytestmark = pytest.mark.skipif(bool(_stack_ready()), reason=_stack_ready() or "ready")


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("estimate") / "out"
    proc = _sweep(out, 168, "--task", "estimate", "--approach", "classical,poi", "--rule", "wmsr,economy",
                  "--robots", "8", "--byzantine", "2", "--byzantine-style", "2", "--repetitions", "1",
                  "--set", "agent.heard_window=0")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "estimate task" in proc.stdout
    return out


def test_rows_bags_balances_and_report_of_an_estimate_sweep(sweep):
    from experiment_manager.cli import analyze as analyze_cli
    from experiment_manager.report.generate import generate_report
    from experiment_manager.results.store import read_results

    rows = {r["rule"]: r for r in read_results(sweep)}
    assert set(rows) == {"wmsr", "economy"} and all(r["task"] == "estimate" for r in rows.values())
    assert rows["economy"]["approach"] == "poi" and rows["economy"]["estimate_error"] is not None
    assert rows["economy"]["blocks"] > 0 and rows["wmsr"]["blocks"] is None
    from experiment_manager.bags.analyze import analyze_path

    found, bad = analyze_path(sweep / "bags")  # the arena's verdict stands: nothing to warn about
    assert not bad and len(found) == 2 and not [w for a in found for w in a.warnings]
    balances = sweep / "balances.csv"
    # the bags give the same rows as results.csv (exit 0), and the economy run's balances
    assert analyze_cli.main([str(sweep), "-q", "--balances", str(balances), "--balance-every", "5"]) == 0
    readings = list(csv.DictReader(open(balances, encoding="utf-8")))
    assert {r["run_id"] for r in readings} == {rows["economy"]["run_id"]}
    last = max(int(r["block"]) for r in readings)
    final = [r for r in readings if int(r["block"]) == last]
    assert len(final) == 8
    liars = [int(r["balance"]) for r in final if r["is_byzantine"] == "True"]
    honest = [int(r["balance"]) for r in final if r["is_byzantine"] == "False"]
    # the rebuilt chain names the run's two liars and gives every robot a balance; who ends richer
    # is one run's outcome (keys come from the directory's secret, so it varies between clones;
    # Strobel's accept-all first round can pay the liars back): the economy's effect on the
    # liars is asserted in process, on fixed keys, in test/epuck_agent/test_economy_backend.py
    assert len(liars) == 2 and len(honest) == 6 and min(liars + honest) >= 0
    result = generate_report(sweep)
    names = {f.rsplit("/", 1)[-1] for f in result.figures}
    assert {"estimate_error.png", "balances.png"} <= names

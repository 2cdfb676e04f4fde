"""The contract rules table catches broken contracts: test/data/strobel_mutants.yaml lists
broken versions of strobel.vy (one text replacement each); every one must compile and fail
test/poi_chain/test_contract_rules_table.py.

Compiling and running the table for each takes minutes of CPU, so the full check runs in
``make mutation`` (POI_CONTRACT_MUTANTS=1); ``make test`` checks that every mutant still
applies to the current source, so the list cannot silently go stale.
"""
from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

import pytest
import yaml

HERE = pathlib.Path(__file__).resolve().parents[1]                 # test/
MUTANTS = HERE / "data" / "strobel_mutants.yaml"
SOURCE = HERE.parent / "src" / "poi_chain" / "poi_chain" / "contract" / "strobel.vy"


def mutants():
    return yaml.safe_load(MUTANTS.read_text())


def test_every_mutant_applies_to_the_current_source_once():
    src = SOURCE.read_text()
    ms = mutants()
    assert len({m["id"] for m in ms}) == len(ms) >= 10
    for m in ms:
        assert src.count(m["old"]) == 1, (m["id"], src.count(m["old"]))
        assert m["new"] != m["old"]


@pytest.mark.skipif(not os.environ.get("POI_CONTRACT_MUTANTS"),
                    reason="minutes of vyper and EVM: run by make mutation (POI_CONTRACT_MUTANTS=1)")
def test_the_rules_table_fails_on_every_broken_contract(tmp_path):
    env = dict(os.environ, POI_CONTRACT_CACHE=str(tmp_path / "compiled"))
    proc = subprocess.run([sys.executable, str(HERE / "contract_mutant_run.py"), str(MUTANTS)],
                          capture_output=True, text=True, timeout=3600, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    results = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    assert [r["id"] for r in results] == [m["id"] for m in mutants()]
    not_compiled = [r for r in results if not r["compiled"]]
    survived = [r["id"] for r in results if r["compiled"] and r["pytest_exit"] == 0]
    assert not not_compiled, not_compiled
    assert not survived, f"the rules table passes on broken contracts: {survived}"
    assert all(r["pytest_exit"] == 1 for r in results), results  # failed tests, not a broken run

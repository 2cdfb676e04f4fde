"""One short run of each attack config (config/sweeps/{attack51,collusion,sybil}.yaml) over DDS.

6 robots, 60 simulated seconds: the strategies run in real robot nodes, and the attack
columns of the result row (experiment_manager.results.attack_metrics) come out of the normal
pipeline. Each test has its own ROS domain (75..79 here). The columns' values from known
inputs are test_attack_metrics.py's; here: that a real run fills them, and what the attack
gets.
"""
import hashlib
import os
from pathlib import Path

from experiment_manager.results.row import result_row
from experiment_manager.run.plan import plan_run
from experiment_manager.run.runner import run_composed
from experiment_manager.spec.grid import expand_grid
from experiment_manager.spec.load import load_sweep

SWEEPS = Path(__file__).resolve().parents[2] / "config" / "sweeps"


def run_from_config(name, domain, tmp_path, **overrides):
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    settings = {"repetitions": 1, "record": False, "max_time": 60}
    settings.update(overrides)
    run = expand_grid(load_sweep(str(SWEEPS / f"{name}.yaml"), settings))[-1]
    # a fixed key secret: keys (so block hashes and PoI slots) and hence the run are the same
    # on every machine; with the per-process random secret these short runs differ each time
    plan = plan_run(run, secret=hashlib.sha256(f"test-attack-experiments/{name}".encode()).digest())
    outcome = run_composed(plan, domain, tmp_path / name)
    return run, result_row(run, plan, outcome)


def test_attack51_poi_attacker_without_certificate_gets_no_block_accepted(tmp_path):
    run, row = run_from_config("attack51", 75, tmp_path, approach="poi", byzantine=1, byzantine_style=9,
                               attacker_hash_share=0.5)
    assert run.byzantine_style == 9 and run.attacker_hash_share is None  # PoI has no hash power
    assert row["attacker_hash_share"] is None
    assert row["attacker_canonical_share"] == 0.0  # every block it seals is refused
    assert row["rejected_blocks"] > 0
    assert row["max_reorg_depth"] is not None


def test_collusion_one_certified_colluder_is_held_to_the_signer_limit(tmp_path):
    run, row = run_from_config("collusion", 76, tmp_path, approach="poi", byzantine=1, signer_limit="true")
    assert run.signer_limit is True and row["signer_limit"] is True
    assert row["blocks"] > 2
    # sealing at every opportunity, a lone signer still gets at most one of two consecutive blocks
    assert 0.0 < row["attacker_canonical_share"] <= 0.5 + 1.0 / row["blocks"]
    # the contract's flags come back from every robot's final status (the colluder votes black
    # against a white assignment only if it was assigned white: 0 or 1 of 1 Byzantine robot)
    assert row["flagged_byzantine"] in (0.0, 1.0) and row["flagged_honest"] is not None


def test_sybil_classical_run_fills_the_attack_columns(tmp_path):
    run, row = run_from_config("sybil", 77, tmp_path, approach="classical", byzantine=1)
    assert run.byzantine_style == 8
    assert row["attacker_hash_share"] is None and row["attacker_canonical_share"] is None  # no chain
    assert row["max_reorg_depth"] is None  # classical: no chains, nothing re-organised
    assert isinstance(row["decision_flipped"], bool)


def test_sybil_identities_are_refused_by_a_poi_swarm_and_admitted_by_a_pow_swarm(tmp_path):
    """Robot 0 funds 5 fresh identities (style 8). Under PoI the strobel contract admits only
    certified senders: 6 voters on the honest chains. Under PoW keys are free: the identities
    register on the honest chains too."""
    _, poi = run_from_config("sybil", 78, tmp_path / "poi", approach="poi", byzantine=1, max_time=120)
    assert poi["registered_voters"] == 6.0
    _, pow_ = run_from_config("sybil", 79, tmp_path / "pow", approach="pow", byzantine=1, max_time=400)
    shown = ("registered_voters", "consensus_time_s", "end_reason", "blocks", "txs", "sim_time_s")
    assert pow_["registered_voters"] == 11.0, {k: pow_[k] for k in shown}

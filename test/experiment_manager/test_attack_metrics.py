"""The attack columns of a result row (experiment_manager.results.attack_metrics) from hand-built runs,
plans and outcomes whose answers are worked out by hand (no ROS, no formula repeated)."""
from __future__ import annotations

from types import SimpleNamespace

import pytest

from experiment_manager.results.attack_metrics import attack_columns, attacker_hash_share
from experiment_manager.run.outcome import ChainFigures, RunOutcome

WHITE, BLACK = 0, 1


def _run(approach="pow", byzantine=1, style=6):
    return SimpleNamespace(approach=approach, byzantine=byzantine, byzantine_style=style)


def _plan(byzantine_ids, budgets=None):
    robots = [dict(robot_id=i) if budgets is None else dict(robot_id=i, chain_hash_budget=b)
              for i, b in enumerate(budgets or [0] * 4)]
    return SimpleNamespace(byzantine_ids=list(byzantine_ids), robots=robots)


def _outcome(consensus=True, opinion=WHITE, chains=None):
    return RunOutcome(end_tick=100, time_s=10.0, consensus=consensus, opinion=opinion, reason="consensus",
                      final_white=3, final_black=1, wall_s=1.0, chains=chains or {})


def test_canonical_share_is_the_mean_of_the_honest_robots_shares():
    """4 robots, robot 3 attacks. Honest views of who sealed the canonical blocks:
    robot 0: 1 of 4 by the attacker; robot 1: 3 of 6; robot 2: 0 of 2. Mean (0.25 + 0.5 + 0) / 3
    = 0.25. The attacker's own view (all 10 its own) does not count."""
    chains = {0: ChainFigures(canonical_by_robot=(1, 1, 1, 1), max_reorg_depth=2),
              1: ChainFigures(canonical_by_robot=(2, 1, 0, 3), max_reorg_depth=5),
              2: ChainFigures(canonical_by_robot=(1, 1, 0, 0), max_reorg_depth=0),
              3: ChainFigures(canonical_by_robot=(0, 0, 0, 10), max_reorg_depth=9)}
    cols = attack_columns(_run(), _plan([3], [10, 10, 10, 30]), _outcome(chains=chains))
    assert cols == {"attacker_hash_share": 0.5, "attacker_canonical_share": 0.25, "max_reorg_depth": 5,
                    "decision_flipped": False}


def test_an_honest_robot_with_no_canonical_block_does_not_count_in_the_share():
    chains = {0: ChainFigures(canonical_by_robot=(0, 0, 0)), 1: ChainFigures(canonical_by_robot=(1, 0, 3)),
              2: ChainFigures(canonical_by_robot=(0, 0, 5))}
    cols = attack_columns(_run(approach="poi", style=7), _plan([2]), _outcome(chains=chains))
    assert cols["attacker_canonical_share"] == 0.75  # robot 1 only: 3 of 4
    assert cols["attacker_hash_share"] is None  # PoI: nobody hashes
    assert cols["max_reorg_depth"] == 0


def test_no_honest_canonical_block_leaves_the_share_empty():
    chains = {0: ChainFigures(canonical_by_robot=()), 1: ChainFigures(canonical_by_robot=(0, 0))}
    assert attack_columns(_run(), _plan([1]), _outcome(chains=chains))["attacker_canonical_share"] is None


@pytest.mark.parametrize("consensus, opinion, flipped", [
    (True, BLACK, True),    # the honest swarm agreed on the attackers' colour
    (True, WHITE, False),   # it agreed on the right one
    (False, BLACK, False),  # stalled: shows in `consensus`, not here
    (False, WHITE, False),
])
def test_decision_flipped_only_for_a_consensus_on_black(consensus, opinion, flipped):
    cols = attack_columns(_run(approach="classical", style=8), _plan([0]), _outcome(consensus, opinion))
    assert cols == {"attacker_hash_share": None, "attacker_canonical_share": None, "max_reorg_depth": None,
                    "decision_flipped": flipped}  # classical: no chains


@pytest.mark.parametrize("run", [_run(byzantine=0), _run(style=5), _run(style=0)])
def test_runs_without_attackers_have_no_attack_columns(run):
    chains = {0: ChainFigures(canonical_by_robot=(1, 1))}
    assert attack_columns(run, _plan([1]), _outcome(True, BLACK, chains)) == dict.fromkeys(
        ("attacker_hash_share", "attacker_canonical_share", "max_reorg_depth", "decision_flipped"))


def test_hash_share_is_the_attackers_budget_over_everybodys():
    assert attacker_hash_share(_plan([1, 2], [40, 20, 20, 0])) == 0.5  # (20 + 20) / 80
    assert attacker_hash_share(_plan([0], [1, 2, 0, 0])) == round(1 / 3, 4)
    assert attacker_hash_share(_plan([0], [0, 0, 0, 0])) is None  # nobody hashes
    assert attacker_hash_share(_plan([0])) is None  # no budgets in the plan

"""The attack columns of a result row, from the run plan and its outcome (pure).

Filled only for runs with attackers (Byzantine styles 6-9, :mod:`epuck_agent.attacks`);
empty otherwise.

* ``attacker_hash_share``: the attackers' PoW hashes per tick over everybody's
  (``chain_hash_budget`` of the plan), the configured mining power; empty under PoI and
  PoA, where nobody hashes (one run stands for every share).
* ``attacker_canonical_share``: share of the blocks on an honest robot's final canonical
  chain (genesis excluded) sealed by an attacker, averaged over the honest chain robots.
* ``max_reorg_depth``: the most canonical blocks a single re-org took off any honest
  robot's chain.
* ``decision_flipped``: 1 when the run ended in consensus of the honest robots on black,
  the attackers' colour (every attack config has a white majority, so this is the wrong
  decision the attackers push), else 0; a swarm the attack stalls (no consensus by
  ``max_time``) counts 0 here and shows in ``consensus``.
"""
from __future__ import annotations

from typing import Dict, Optional

from epuck_agent.config import ATTACK_STYLES, BLACK
from experiment_manager.spec.keys import HASH_POWER_APPROACHES

ATTACK_COLUMNS = ("attacker_hash_share", "attacker_canonical_share", "max_reorg_depth", "decision_flipped")


def has_attackers(run) -> bool:
    return int(getattr(run, "byzantine", 0) or 0) > 0 and int(getattr(run, "byzantine_style", 0) or 0) in ATTACK_STYLES


def attacker_hash_share(plan) -> Optional[float]:
    attackers = set(plan.byzantine_ids)
    budgets = {int(r["robot_id"]): int(r["chain_hash_budget"]) for r in plan.robots if "chain_hash_budget" in r}
    total = sum(budgets.values())
    if not total:
        return None
    return round(sum(b for rid, b in budgets.items() if rid in attackers) / total, 4)


def attack_columns(run, plan, outcome) -> Dict[str, object]:
    """The four attack columns (all None for a run without attackers)."""
    cols: Dict[str, object] = {c: None for c in ATTACK_COLUMNS}
    if not has_attackers(run):
        return cols
    attackers = set(plan.byzantine_ids)
    cols["decision_flipped"] = bool(outcome.consensus) and int(outcome.opinion) == BLACK
    if not outcome.chains:
        return cols
    if getattr(run, "approach", None) in HASH_POWER_APPROACHES:
        cols["attacker_hash_share"] = attacker_hash_share(plan)
    honest = {rid: f for rid, f in outcome.chains.items() if rid not in attackers}
    cols["max_reorg_depth"] = max((f.max_reorg_depth for f in honest.values()), default=0)
    shares = []
    for f in honest.values():
        total = sum(f.canonical_by_robot)
        if total:
            shares.append(sum(n for rid, n in enumerate(f.canonical_by_robot) if rid in attackers) / total)
    cols["attacker_canonical_share"] = round(sum(shares) / len(shares), 4) if shares else None
    return cols


__all__ = ["ATTACK_COLUMNS", "attack_columns", "attacker_hash_share", "has_attackers"]

"""How many robots the decision contract flags Byzantine at the end of a run (pure).

Strobel et al. (2018) explain why the blockchain swarm survives Byzantine robots: the
contract flags a robot whose vote contradicts the colour it assigned that robot, and
ignores it from then on.  These columns measure that mechanism per run, from each robot's
final status (``flagged_byzantine_by_robot``: ``is_byzantine`` of every robot id, read at
that robot's final head):

* ``flagged_byzantine``: Byzantine robots flagged, the median over the honest robots'
  final chains (0 in a run without Byzantine robots);
* ``flagged_honest``: honest robots flagged (false positives), the same median;
* ``registered_voters``: identities registered in the contract (``robot_count``), the same
  median: the swarm size, or more when a Sybil's fresh identities got in.

Empty for classical runs and with ``--contract native``, whose rules flag nobody.
"""
from __future__ import annotations

from statistics import median
from typing import Dict

FLAG_COLUMNS = ("flagged_byzantine", "flagged_honest", "registered_voters")


def flag_columns(run, plan, outcome) -> Dict[str, object]:
    cols: Dict[str, object] = {c: None for c in FLAG_COLUMNS}
    if getattr(run, "contract", "strobel") != "strobel" or not outcome.chains:
        return cols
    byzantine = set(plan.byzantine_ids)
    views = [f.flagged_by_robot for rid, f in outcome.chains.items() if rid not in byzantine and f.flagged_by_robot]
    if not views:
        return cols
    cols["flagged_byzantine"] = float(median(sum(1 for rid, v in enumerate(view) if v and rid in byzantine)
                                             for view in views))
    cols["flagged_honest"] = float(median(sum(1 for rid, v in enumerate(view) if v and rid not in byzantine)
                                          for view in views))
    voters = [f.registered_voters for rid, f in outcome.chains.items()
              if rid not in byzantine and f.flagged_by_robot and f.registered_voters is not None]
    cols["registered_voters"] = float(median(voters)) if voters else None  # None: a bag from before the field
    return cols


__all__ = ["FLAG_COLUMNS", "flag_columns"]

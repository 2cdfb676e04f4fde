"""A robot chain's statistics: counters only, read by status reports and benchmarks.

Nothing here feeds back into the protocol (the stage seconds included), so two robots with
different counters still take the same decisions.
"""
from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field
from typing import Dict

from ..errors import DEFERRED_RULES, BlockRejected, TransactionRejected

#: Clock of the per-stage seconds (seal, build, verify, execute). Elapsed time of the calling
#: thread, not a CPU clock: on these VMs a CPU-clock read (``time.thread_time``) costs wall
#: time that grows with the work since the last read -- 0.1-0.5 ms after a millisecond of work
#: (bench/clock_cost.py), against 0.1-0.4 us for ``perf_counter``. A stage runs on one thread
#: without blocking, so the two differ only by preemption.
stage_clock = time.perf_counter


def _bump(counts: Dict[str, int], rule: str) -> None:
    counts[rule] = counts.get(rule, 0) + 1


@dataclass
class ChainStats:
    """Counters of one :class:`~poi_chain.chain.RobotChain` (``chain.stats``)."""

    #: blocks stored beside a sibling (a second child of one parent)
    forks_seen: int = 0
    reorgs: int = 0
    #: most canonical blocks one re-org took off the chain
    max_reorg_depth: int = 0
    orphaned_blocks: int = 0
    #: blocks that failed validation, by rule (deferrals are in ``deferred_by_rule``)
    rejected_by_rule: Dict[str, int] = field(default_factory=dict)
    #: "not yet" outcomes (unknown parent, future timestamp), by rule: not failures
    deferred_by_rule: Dict[str, int] = field(default_factory=dict)
    #: blocks older than ``max_block_age_s`` when received (stored, may not steal the head)
    late_blocks: int = 0
    #: late blocks that fork choice alone would have made head but that were kept beside it
    late_heads_refused: int = 0
    #: transactions that left the pool without reaching the chain, by the rule of the typed
    #: error that says why
    txs_lost_by_rule: Dict[str, int] = field(default_factory=dict)
    #: the most recent lost-transaction errors, oldest first (bounded)
    lost_transactions: "deque[TransactionRejected]" = field(default_factory=lambda: deque(maxlen=64))
    #: blocks rejected as a second block of one signer at one height
    equivocations: int = 0
    tx_rejected_by_rule: Dict[str, int] = field(default_factory=dict)
    blocks_sealed_by_me: int = 0
    blocks_imported: int = 0
    exec_cache_hits: int = 0
    txs_accepted: int = 0
    #: seconds in the engine's seal of blocks this robot built
    seal_cpu_s: float = 0.0
    #: seconds executing transactions of blocks this robot built
    build_cpu_s: float = 0.0
    #: seconds in every check of a received block before execution
    verify_cpu_s: float = 0.0
    #: seconds executing received blocks
    exec_cpu_s: float = 0.0

    def count_block_rejected(self, exc: BlockRejected) -> None:
        """A received block refused: a deferral ("not yet") or a rejection, by its rule."""
        _bump(self.deferred_by_rule if exc.rule in DEFERRED_RULES else self.rejected_by_rule, exc.rule)

    def count_stored_block_dropped(self, rule: str) -> None:
        """A stored block a newly installed revocation list invalidates."""
        _bump(self.rejected_by_rule, rule)

    def count_tx_rejected(self, exc: TransactionRejected) -> None:
        _bump(self.tx_rejected_by_rule, exc.rule)

    def count_lost(self, exc: TransactionRejected) -> None:
        """A transaction that left the pool without reaching the chain (kept as its error)."""
        _bump(self.txs_lost_by_rule, exc.rule)
        self.lost_transactions.append(exc)

"""What the chain hands back: the outcome of an import, a status snapshot, a built block."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, Tuple

from ..errors import TransactionRejected
from ..execcache import ExecOutcome


@dataclass(frozen=True)
class ImportResult:
    block_hash: bytes
    number: int
    new_canonical: Tuple[bytes, ...] = ()
    old_canonical: Tuple[bytes, ...] = ()
    reorg: bool = False
    known: bool = False
    exec_cached: bool = False
    #: older than ``engine.max_block_age_s`` at receipt (stored; see fork choice)
    late: bool = False
    #: transactions that left the pool without reaching the chain in this import, each as
    #: the typed error saying why (also counted in ``ChainStatus.txs_lost_by_rule``)
    lost_transactions: Tuple[TransactionRejected, ...] = ()

    @property
    def head_changed(self) -> bool:
        return bool(self.new_canonical)


@dataclass
class ChainStatus:
    height: int
    head_hash: str
    forks_seen: int
    reorgs: int
    orphaned_blocks: int
    #: blocks that failed validation, by rule (deferrals are in ``deferred_by_rule``)
    rejected_by_rule: Dict[str, int]
    mempool_size: int
    blocks_sealed_by_me: int
    seal_cpu_s: float
    verify_cpu_s: float
    #: seconds executing transactions of blocks this robot built (seal_cpu_s: engine seal only)
    build_cpu_s: float = 0.0
    #: seconds executing received blocks (verify_cpu_s: every check before execution)
    exec_cpu_s: float = 0.0
    blocks_imported: int = 0
    exec_cache_hits: int = 0
    txs_accepted: int = 0
    tx_rejected_by_rule: Dict[str, int] = field(default_factory=dict)
    head_timestamp: int = 0
    engine: str = ""
    #: "not yet" outcomes (unknown parent, future timestamp), by rule: not failures
    deferred_by_rule: Dict[str, int] = field(default_factory=dict)
    #: blocks rejected as a second block of one signer at one height
    equivocations: int = 0
    #: signers with equivocation evidence kept
    equivocators: int = 0
    #: blocks older than ``max_block_age_s`` when received (stored, may not steal the head)
    late_blocks: int = 0
    #: late blocks that fork choice alone would have made head but that were kept beside it
    late_heads_refused: int = 0
    #: transactions that left the pool without reaching the chain (orphaned and not
    #: re-queued, evicted, superseded), by the rule of the typed error that says why
    txs_lost_by_rule: Dict[str, int] = field(default_factory=dict)
    #: most canonical blocks one re-org took off the chain
    max_reorg_depth: int = 0

    @property
    def rejected_blocks(self) -> int:
        return sum(self.rejected_by_rule.values())

    @property
    def deferred_blocks(self) -> int:
        return sum(self.deferred_by_rule.values())


@dataclass
class PendingBlock:
    """A built (executed) but unsealed block."""

    block: object
    parent_hash: bytes
    parent_state_root: bytes
    outcome: ExecOutcome
    built_at_s: int
    tx_hashes: Tuple[bytes, ...]


@dataclass
class DrawnWork:
    """Work on a head whose solution is drawn (PoW, timing "drawn"): what the candidate
    would have been built from when the work started -- template and transactions -- so
    the block built at the solution's tick is the one a searching miner would have sealed."""

    parent_hash: bytes
    template: object
    candidates: list
    started_s: float

"""Storing a valid block and choosing the head (step 6 of the import).

Fork choice is py-evm's total difficulty, ties broken by the engine's ``tie_break`` (a value
no author can choose), then the lower block hash.  A *late* block (``timestamp < now -
engine.max_block_age_s`` at receipt) is stored but does not take the head from a head
received in time unless it is higher (``HEADER_LAYOUT.md``, "Fork choice").  On a re-org,
transactions of orphaned blocks go back to the mempool and included ones leave it; one that
cannot go back, or that leaves the pool without reaching the chain, is counted in
``stats.txs_lost_by_rule`` with its typed error (nothing is lost silently).
"""
from __future__ import annotations

from collections import OrderedDict
from typing import Dict, List, Optional, Tuple

import rlp
from eth.constants import GENESIS_PARENT_HASH
from eth.db.chain import ChainDB
from eth.db.chain_gaps import reopen_gap
from eth.db.schema import SchemaV1
from eth.rlp.sedes import chain_gaps

from ..engines.base import fork_choice_key
from ..errors import TransactionRejected
from .results import ImportResult


class ForkChoice:
    """Persisting and head selection of a :class:`~poi_chain.chain.RobotChain`; owns the
    stored tips (``_tips``), children per parent (``_children``) and the late blocks
    (``_late``)."""

    def _init_forkchoice(self, genesis_hash: bytes) -> None:
        #: stored blocks without a stored child (fork choice picks among their ancestors)
        self._tips = {genesis_hash}
        self._children: Dict[bytes, int] = {}
        #: blocks received late (bounded, newest last): a head among them is not protected
        self._late: "OrderedDict[bytes, None]" = OrderedDict()

    def _force_head(self, header) -> Tuple[Tuple[bytes, ...], Tuple[bytes, ...]]:
        with self._db.atomic_batch() as db:
            new_h, old_h = ChainDB._set_as_canonical_chain_head(db, header, GENESIS_PARENT_HASH)
            for hh in new_h:
                for idx, txh in enumerate(ChainDB._get_block_transaction_hashes(db, hh)):
                    ChainDB._add_transaction_to_canonical_chain(db, txh, hh, idx)
        return tuple(x.hash for x in new_h), tuple(x.hash for x in old_h)

    def pin_head(self, block_hash: bytes) -> bool:
        """Make the stored block ``block_hash`` the canonical head whatever fork choice says (a
        read-only copy that follows another robot's view); False when it is not stored."""
        header = self.get_header(bytes(block_hash))
        if header is None:
            return False
        if header.hash != self.head_hash:
            self._move_head(header)
        return True

    def fork_key(self, header, score: Optional[int] = None) -> Tuple[int, int, int]:
        """Fork choice, bigger is better: total difficulty, then the engine's tie-break
        (lower wins; no author can choose it), then the lower hash."""
        score = self.score(header.hash) if score is None else score
        return fork_choice_key(score, header.hash, self.engine.tie_break(header))

    def _takes_head(self, header, prev_head, timely: bool) -> Tuple[bool, bool]:
        """(wins fork choice, becomes head).  A late block that wins is kept beside the head
        when the head came in time and the late block is not higher: publishing a
        back-dated block late cannot orphan a tip the robot already holds.  A late block
        still takes a head that itself came late (a robot syncing old blocks reaches the
        swarm's head) and a lower head (old blocks with descendants are fine)."""
        score = self.score(header.parent_hash) + header.difficulty  # py-evm's score rule
        if self.fork_key(header, score) <= self.fork_key(prev_head):
            return False, False
        protected = prev_head.hash not in self._late
        return True, timely or not protected or header.block_number > prev_head.block_number

    def _reopen_gaps_above_head(self, number: int) -> None:
        """py-evm marks the number of every block it persists as held in its chain gaps, head
        or not; a side block above the head (a longer chain of less total difficulty: PoA's
        out-of-turn blocks, PoI's priorities) leaves numbers marked held with no canonical
        block, and the next block persisted at such a number fails in py-evm's gap check
        (HeaderNotFound: one valid side block crashed the robot). Mark them missing again."""
        head_number = self._chaindb.get_canonical_head().block_number
        if number <= head_number:
            return
        cls = type(self._chaindb)
        with self._db.atomic_batch() as db:
            for key, read in ((SchemaV1.make_chain_gaps_lookup_key(), cls._get_chain_gaps),
                              (SchemaV1.make_header_chain_gaps_lookup_key(), cls._get_header_chain_gaps)):
                gaps = before = read(db)
                for n in range(head_number + 1, number + 1):
                    gaps = reopen_gap(n, gaps)
                if gaps != before:
                    db.set(key, rlp.encode(gaps, sedes=chain_gaps))

    def _store_beside_head(self, block) -> None:
        """Persist a block without making it canonical: header and score, as py-evm stores
        any side block (its state and transactions were written by execution)."""
        header = block.header
        cls = type(self._chaindb)
        with self._db.atomic_batch() as db:
            db.set(header.hash, rlp.encode(header))
            cls._set_hash_scores_to_db(db, header, cls._get_score(db, header.parent_hash))

    def _remember_late(self, block_hash: bytes) -> None:
        self._late[block_hash] = None
        if len(self._late) > 4096:
            self._late.popitem(last=False)

    def _persist(self, block, raw: bytes, exec_cached: bool = False, *, timely: bool = True) -> ImportResult:
        header = block.header
        bh = header.hash
        parent_hash = header.parent_hash
        siblings = self._children.get(parent_hash, 0)
        if siblings:
            self.stats.forks_seen += 1
        self._children[parent_hash] = siblings + 1

        prev_head = self.head
        wins, takes = self._takes_head(header, prev_head, timely)
        if wins and not takes:
            self._store_beside_head(block)
            new_hashes, old_hashes = (), ()
            self.stats.late_heads_refused += 1
        else:
            new_hashes, old_hashes = self._chaindb.persist_block(block)
            new_hashes, old_hashes = tuple(new_hashes), tuple(old_hashes)
            if takes and not new_hashes:  # equal score: py-evm keeps the old head
                new_hashes, old_hashes = self._force_head(header)
            if not new_hashes:
                self._reopen_gaps_above_head(header.block_number)
        if not timely:
            self.stats.late_blocks += 1
            self._remember_late(bh)
        self._index_stored(header)
        self._tips.discard(parent_hash)
        self._tips.add(bh)
        self._headers[bh] = header
        self._remember_raw(bh, raw)

        lost: Tuple[TransactionRejected, ...] = ()
        if new_hashes:
            lost = self._on_head_change(block, new_hashes, old_hashes)
        return ImportResult(
            block_hash=bh,
            number=header.block_number,
            new_canonical=new_hashes,
            old_canonical=old_hashes,
            reorg=bool(old_hashes),
            exec_cached=exec_cached,
            late=not timely,
            lost_transactions=lost,
        )

    def _on_head_change(self, block, new_hashes, old_hashes) -> Tuple[TransactionRejected, ...]:
        """Pool bookkeeping after the head moved; returns (and counts) what was lost."""
        included = set()
        for nh in new_hashes:
            for tx in self._block_txs(nh, block):
                included.add(tx.hash)
                self.mempool.remove(tx.hash)
        lost: List[TransactionRejected] = []
        if old_hashes:
            self.stats.reorgs += 1
            self.stats.orphaned_blocks += len(old_hashes)
            self.stats.max_reorg_depth = max(self.stats.max_reorg_depth, len(old_hashes))
            for oh in old_hashes:
                for tx in self._block_txs(oh):
                    if tx.hash not in included:
                        lost.extend(self._requeue_tx(tx))
        lost.extend(self._drop_superseded())
        for exc in lost:
            self.stats.count_lost(exc)
        return tuple(lost)

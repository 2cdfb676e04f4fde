"""Building and sealing this robot's own blocks, following the py-evm notes:
``create_header_from_parent`` -> ``apply_transaction`` per candidate ->
``set_block_transactions_and_withdrawals`` -> ``vm.mine_block`` (state root) -> engine seal ->
persist (through fork choice, like a received block)."""
from __future__ import annotations

from typing import Callable, Optional, Tuple

import rlp
from eth_utils import ValidationError

from ..engines.base import floor_s
from ..mempool import fair_order
from .execution import executed_outcome
from .results import DrawnWork, PendingBlock
from .stats import stage_clock


class BlockProducer:
    """Block production of a :class:`~poi_chain.chain.RobotChain`; owns the block being
    built (``_pending``), the wait for this robot's slot (``_idle_until``) and the builder's
    inclusion policy ``tx_filter``."""

    def _init_producer(self) -> None:
        self._pending: Optional[PendingBlock] = None
        self._idle_until: Optional[Tuple[bytes, int]] = None  # (head, first second of my slot on it)
        self._work: Optional[DrawnWork] = None  # the head a drawn solution is being worked towards
        #: senders whose transactions this robot's blocks include (None: all); see build_block
        self.tx_filter: Optional[Callable[[bytes], bool]] = None

    def build_block(self, now_s, *, allow_empty: Optional[bool] = None,
                    work: Optional[DrawnWork] = None) -> Optional[PendingBlock]:
        """Execute a new block on the head if the engine allows it now; unsealed result.
        With ``work`` (same head): the block from its template and transactions, those
        still pooled, built as at ``work.started_s``."""
        allow_empty = self.seal_empty if allow_empty is None else allow_empty
        parent = self.head
        if work is None:
            tpl, candidates = self._block_inputs(parent, now_s, allow_empty)
            if tpl is None:
                return None
        else:
            tpl, now_s = work.template, work.started_s
            candidates = [ptx for ptx in work.candidates if ptx.tx_hash in self.mempool]
        t0 = stage_clock()
        header = self._child_header(parent, tpl, gas_limit=parent.gas_limit)
        vm = self._chain.get_vm(header)
        applied, receipts, drop = [], [], []
        blocked = set()
        self._kv.start()
        try:
            cur = header
            for ptx in candidates:
                if len(applied) >= self.max_txs_per_block:
                    break
                if ptx.sender in blocked:
                    continue
                if cur.gas_used + ptx.gas > cur.gas_limit:
                    blocked.add(ptx.sender)
                    continue
                try:
                    receipt, _computation = vm.apply_transaction(cur, ptx.tx)
                except ValidationError:
                    # fails *validation* (fee, balance, nonce): no state was touched
                    drop.append(ptx.tx_hash)
                    blocked.add(ptx.sender)
                    continue
                cur = vm.add_receipt_to_header(cur, receipt)
                applied.append(ptx.tx)
                receipts.append(receipt)
            if not applied and not allow_empty:
                block = None
            else:
                block = vm.set_block_transactions_and_withdrawals(vm.get_block(), cur, applied, receipts)
                block = vm.mine_block(block).block
        finally:
            writes = self._kv.stop()
            self.stats.build_cpu_s += stage_clock() - t0
        for h in drop:
            self.mempool.remove(h)
        if block is None:
            return None
        outcome = executed_outcome(block.header, writes)
        return PendingBlock(
            block=block,
            parent_hash=parent.hash,
            parent_state_root=parent.state_root,
            outcome=outcome,
            built_at_s=floor_s(now_s),
            tx_hashes=tuple(tx.hash for tx in applied),
        )

    def _block_inputs(self, parent, now_s, allow_empty: bool):
        """(header template, transactions in building order) for a block on ``parent`` now;
        (None, None) when the engine or the rules refuse one."""
        if self.sealed_at(parent.block_number + 1):
            return None, None  # a second block at this height would be an equivocation
        tpl = self.engine.prepare(parent, now_s, self._view)
        if tpl is None:
            return None, None
        candidates = fair_order(self.mempool.candidates(self.nonce_of), own=tpl.coinbase)
        rl = self.revocations
        if rl is not None:  # no votes from a robot revoked as a whole, even before its time (policy)
            candidates = [ptx for ptx in candidates if not rl.is_robot_revoked(ptx.sender)]
        if self.tx_filter is not None:  # a builder's own inclusion policy (e.g. a censoring attacker)
            candidates = [ptx for ptx in candidates if self.tx_filter(ptx.sender)]
        if not candidates and not allow_empty:
            return None, None
        return tpl, candidates

    def seal(self, pending: PendingBlock, budget: Optional[int] = None) -> Optional[bytes]:
        """Seal ``pending`` with the engine; on success persist it and return its raw RLP."""
        t0 = stage_clock()
        try:
            sealed = self.engine.seal(pending.block.header, budget)
        finally:
            self.stats.seal_cpu_s += stage_clock() - t0
        return None if sealed is None else self._seal_done(pending, sealed)

    def _seal_done(self, pending: PendingBlock, sealed) -> bytes:
        block = pending.block.copy(header=sealed)
        raw = rlp.encode(block)
        if self.exec_cache is not None:
            self.exec_cache.put(pending.parent_state_root, block.hash, pending.outcome)
        self._persist(block, raw)
        self.stats.blocks_sealed_by_me += 1
        return raw

    def mine(self, now_s, budget: Optional[int] = None) -> Optional[bytes]:
        """One mining tick: (re)build on the current head when needed, then seal.

        Keeps a PoW block across ticks (the nonce search resumes) until the head moves or
        executable transactions arrive for an empty pending block.  Returns the raw sealed block or None.
        An engine that draws its solutions builds only at the solution's tick (:meth:`_mine_drawn`).
        """
        if self.engine.draws_solutions:
            return self._mine_drawn(now_s, budget)
        p = self._pending = self._resumable_pending()
        if p is None:
            head = self.head_hash
            idle = self._idle_until
            if idle is not None and idle[0] == head and now_s < idle[1]:
                return None  # before my slot on this head: building would be refused anyway
            p = self._pending = self.build_block(now_s)
            if p is None:
                self._idle_until = None
                if self.engine.slot_is_exact:
                    slot = self.engine.earliest_time(self.head, self._view)
                    if slot is not None and now_s < slot:
                        self._idle_until = (head, slot)
                return None
        raw = self.seal(p, budget)
        if raw is not None:
            self._pending = None
        return raw

    def _mine_drawn(self, now_s, budget: Optional[int]) -> Optional[bytes]:
        """One mining tick of drawn work: the same calls as :meth:`mine` makes, the candidate
        built and sealed (a real nonce search) only once this tick reaches the drawn solution."""
        work = self._current_work(now_s)
        if work is None or not self.engine.spend(budget):
            return None
        self._work = None
        self.engine.drop_work()
        pending = self.build_block(now_s, work=work)
        if pending is None:
            return None  # every transaction failed validation and empty blocks are off
        t0 = stage_clock()
        try:
            sealed = self.engine.solve(pending.block.header)
        finally:
            self.stats.seal_cpu_s += stage_clock() - t0
        return self._seal_done(pending, sealed)

    def _current_work(self, now_s) -> Optional[DrawnWork]:
        """The drawn work of this tick: kept while :meth:`mine` would keep its pending block,
        started again where it would build one (a new head, or transactions for an empty
        one); a new head draws a new solution."""
        work, head = self._work, self.head
        if self._work_resumable():
            return work
        tpl, candidates = self._block_inputs(head, now_s, self.seal_empty)
        if tpl is None:
            self._work = None
            return None
        if work is None or work.parent_hash != head.hash:
            self.engine.draw_work()
        self._work = DrawnWork(parent_hash=head.hash, template=tpl, candidates=candidates, started_s=now_s)
        return self._work

    def _work_resumable(self) -> bool:
        w = self._work
        if w is None or w.parent_hash != self.head_hash:
            return False
        return bool(w.candidates) or next(self.mempool.candidates(self.nonce_of), None) is None

    def slot_wait_s(self) -> Optional[int]:
        """The first second of my slot on the current head while :meth:`mine` is waiting for it
        with nothing pending: until then (or a new head) every ``mine`` call returns None
        untouched. None when ``mine`` would do work, or when the engine cannot say when."""
        idle = self._idle_until
        if self._pending is not None or idle is None or idle[0] != self.head_hash:
            return None
        return idle[1]

    def _resumable_pending(self) -> Optional[PendingBlock]:
        """The pending block :meth:`mine` would go on sealing unchanged (same head; not an
        empty one that executable transactions would replace)."""
        p = self._pending
        if p is None or p.parent_hash != self.head_hash:
            return None
        if not p.tx_hashes and next(self.mempool.candidates(self.nonce_of), None) is not None:
            return None
        return p

    def seals_needed(self, budget: Optional[int], max_calls: int, max_keccaks: int) -> Optional[int]:
        """The first of my next :meth:`mine` calls (nothing else changing) that must run
        (:meth:`PoWEngine.seals_needed`), for an engine that can tell; None otherwise."""
        if self.engine.draws_solutions:
            return self.engine.calls_to_solution(budget, max_calls) if self._work_resumable() else None
        p = self._resumable_pending()
        ahead = getattr(self.engine, "seals_needed", None)
        if p is None or ahead is None:
            return None
        return ahead(p.block.header, budget, max_calls, max_keccaks)

    def skip_seals(self, calls: int, budget: Optional[int]) -> None:
        """Account for ``calls`` :meth:`mine` calls that would each have sealed nothing."""
        if calls <= 0:
            return
        if self.engine.draws_solutions:
            self.engine.skip_spends(calls, budget)
        else:
            self.engine.skip_seals(self._pending.block.header, calls, budget)

"""Receiving a block (:meth:`BlockValidator.import_block`), in order, stopping at the first
failure with a typed :class:`~poi_chain.errors.BlockRejected`:

1. size bound, strict/canonical RLP decode with py-evm's ``LondonBlock`` sedes;
2. already known?  parent known?  If not, the block is authenticated without its parent
   (body bound to the header, ``engine.check_header_standalone``: seal and certificate, or
   the PoW target; no equivocation) and only then deferred as ``unknown_parent`` (gossip
   keeps it as an orphan);
3. py-evm header rules (number, gas limit, base fee, timestamp > parent, extra-data size),
   no uncles, transaction root matches the body, every transaction signed for this chain id;
4. the engine's rules (seal, author, certificate, revocation, timestamps, difficulty,
   signer limit); one block per authenticated signer and height (a second one is rule
   ``equivocation`` and both headers are kept as ``evidence``), at most
   ``max_blocks_per_height`` stored blocks per height (``too_many_siblings``); then the
   transactions' signatures (EIP-2 low s, sender recovery) and, under an installed
   revocation list, no transaction of a robot revoked as a whole in a block stamped from
   its revocation time on (``revoked_sender``) -- all before any EVM execution;
5. execution (or a hit in the shared :class:`~poi_chain.execcache.ExecutionCache`) and the
   comparison of state root, receipt root, gas used and bloom with the header
   (:mod:`.execution`);
6. persist and fork choice (:mod:`.forkchoice`).

Deferrals ("not yet": ``unknown_parent``, ``future_timestamp``) are counted in
``stats.deferred_by_rule``, everything else in ``stats.rejected_by_rule``: an honest swarm
rejects nothing.
"""
from __future__ import annotations

from eth.constants import EMPTY_UNCLE_HASH
from eth.db.trie import make_trie_root_and_nodes
from eth_utils import ValidationError

from ..errors import (
    BadBlockTransaction,
    BadChainIdInBlock,
    BadTransactionRoot,
    BlockRejected,
    InvalidHeader,
    RevokedCertificate,
    UnclesNotAllowed,
    UnknownParent,
)
from .decode import decode_block
from .evm import tx_chain_id, tx_sender
from .results import ImportResult
from .stats import stage_clock


class BlockValidator:
    """The import pipeline of a :class:`~poi_chain.chain.RobotChain`, one method per step;
    holds no state of its own (what a step remembers belongs to the mixin that owns it)."""

    def import_block(self, raw: bytes, now_s) -> ImportResult:
        """Validate, execute and persist a block received as raw RLP (see module doc)."""
        t0 = stage_clock()
        try:
            block = decode_block(raw, self.max_block_bytes)  # 1
            header = block.header
            if self.has_block(header.hash):  # 2
                return ImportResult(block_hash=header.hash, number=header.block_number, known=True)
            parent = self._known_parent(block, now_s)
            cached = None
            if self.exec_cache is not None:
                cached = self.exec_cache.get(parent.state_root, header.hash)
            self._check_body(block, parent)  # 3
            self._check_consensus(block, parent, now_s, cached)  # 4
        except BlockRejected as exc:
            self.stats.count_block_rejected(exc)
            raise
        finally:
            self.stats.verify_cpu_s += stage_clock() - t0
        try:
            hit = self._execute(block, parent, cached)  # 5
        except BlockRejected as exc:
            self.stats.count_block_rejected(exc)
            raise
        if hit:
            self.stats.exec_cache_hits += 1
        result = self._persist(block, bytes(raw), exec_cached=hit,  # 6
                               timely=self.engine.is_timely(header, now_s))
        self.stats.blocks_imported += 1
        return result

    def _known_parent(self, block, now_s):
        """Step 2: the stored parent, not one a revocation list took off the chain; a block
        without one is authenticated as an orphan, then deferred as ``unknown_parent``."""
        header = block.header
        bh = header.hash
        parent = self.get_header(header.parent_hash)
        if parent is None:
            author = self._check_orphan(block, now_s)
            raise UnknownParent(
                f"parent 0x{header.parent_hash.hex()} of #{header.block_number} not known",
                parent_hash=header.parent_hash,
                number=header.block_number,
                author=author,
                block_hash=bh,
            )
        if parent.hash in self._revoked_out:
            raise RevokedCertificate(
                f"parent 0x{parent.hash.hex()} was sealed under a revoked certificate "
                "(or descends from such a block)",
                block_hash=bh,
            )
        return parent

    def _check_consensus(self, block, parent, now_s, cached) -> None:
        """Step 4: the engine's rules, one block per signer and height, the transactions'
        signatures and senders; ``cached`` is the shared execution of this block, if any."""
        header = block.header
        author = self.engine.verify(header, parent, self._view, now_s)
        self._check_height_slot(header, author)
        # With a successful cached execution of exactly this body (the transaction root
        # was just checked, and the block hash commits to it) the senders were already
        # recovered by that execution; chain ids were still checked by this robot.
        if cached is None or cached.error is not None or self._ejects_anyone():
            self._check_tx_signatures(block)
        self._check_no_ejected_sender(block)

    def _check_orphan(self, block, now_s) -> bytes:
        """A block whose parent is unknown is authenticated before anyone keeps it: the body
        binds to the header (else a copied header with a junk body would squat its hash), the
        header passes the engine's parent-free rules and is no equivocation.  Returns the author."""
        header = block.header
        self._check_binding(block)
        author = self.engine.check_header_standalone(header, self._view, now_s)
        self._check_height_slot(header, author)
        return author

    def _check_body(self, block, parent) -> None:
        """Header rules and body binding: cheap, no public-key recovery."""
        header = block.header
        bh = header.hash
        try:
            self._vm_class.validate_header(header, parent)
        except ValidationError as exc:
            raise InvalidHeader(str(exc).splitlines()[0], block_hash=bh) from None
        self._check_binding(block)

    def _check_binding(self, block) -> None:
        """No uncles, the transaction root commits to the body, chain id of every transaction."""
        header = block.header
        bh = header.hash
        if block.uncles or header.uncles_hash != EMPTY_UNCLE_HASH:
            raise UnclesNotAllowed("uncles are not used on this chain", block_hash=bh)
        tx_root, _ = make_trie_root_and_nodes(block.transactions)
        if tx_root != header.transaction_root:
            raise BadTransactionRoot("transaction_root does not match the block body", block_hash=bh)
        for i, tx in enumerate(block.transactions):
            cid = tx_chain_id(tx)
            if cid != self.chain_id:
                raise BadChainIdInBlock(
                    f"transaction {i} (0x{tx.hash.hex()}) signed for chain id {cid}, not {self.chain_id}",
                    field=f"transactions[{i}].chain_id",
                    block_hash=bh,
                )

    @staticmethod
    def _check_tx_signatures(block) -> None:
        bh = block.header.hash
        for i, tx in enumerate(block.transactions):
            try:
                tx_sender(tx)
            except Exception as exc:
                raise BadBlockTransaction(
                    f"transaction {i}: bad signature ({type(exc).__name__})",
                    field=f"transactions[{i}].signature",
                    block_hash=bh,
                ) from None

"""Transactions into and out of the pool: admission of received transactions, the return of
an orphaned block's transactions after a re-org, and the removal of superseded ones.  What
leaves the pool without reaching the chain is counted with its typed error (``stats``)."""
from __future__ import annotations

from typing import Dict, List

from ..errors import (
    BadChainIdTx,
    BadTransactionSignature,
    MalformedTransaction,
    MempoolFull,
    NonceGap,
    RequeueFailed,
    StaleNonce,
    TransactionRejected,
    TransactionTooLarge,
    TxGasTooHigh,
)
from ..mempool import Mempool, PooledTx
from .decode import _decode_tx
from .evm import tx_chain_id, tx_sender


class ChainTxPool:
    """Pool handling of a :class:`~poi_chain.chain.RobotChain`; owns ``mempool``."""

    def _init_txpool(self, mempool_max: int) -> None:
        self.mempool = Mempool(mempool_max)

    def decode_transaction(self, raw: bytes):
        raw = bytes(raw)
        if len(raw) > self.max_tx_bytes:
            raise TransactionTooLarge(f"{len(raw)} bytes > limit {self.max_tx_bytes}")
        return _decode_tx(raw)

    def _check_tx(self, tx) -> bytes:
        """Chain id, signature, intrinsic validity; returns the sender."""
        h = tx.hash
        cid = tx_chain_id(tx)
        if cid != self.chain_id:
            raise BadChainIdTx(f"signed for chain id {cid}, this chain is {self.chain_id}", tx_hash=h)
        try:
            sender = tx_sender(tx)
        except Exception as exc:
            raise BadTransactionSignature(f"{type(exc).__name__}: {exc}", tx_hash=h) from None
        try:
            tx.validate()
        except Exception as exc:
            raise MalformedTransaction(f"{type(exc).__name__}: {exc}", tx_hash=h) from None
        return sender

    def add_transaction(self, raw: bytes) -> bytes:
        """Validate and pool a raw (EIP-2718 / legacy EIP-155) transaction; returns its hash.

        A transaction already pooled returns its hash again without error.
        """
        try:
            tx = self.decode_transaction(raw)
            h = tx.hash
            if h in self.mempool:
                return h
            sender = self._check_tx(tx)
            if tx.gas > self.head.gas_limit:
                raise TxGasTooHigh(f"gas {tx.gas} > block gas limit {self.head.gas_limit}", tx_hash=h)
            n = self.nonce_of(sender)
            if tx.nonce < n:
                raise StaleNonce(f"nonce {tx.nonce} < account nonce {n}", tx_hash=h)
            if tx.nonce >= n + self.nonce_window:
                raise NonceGap(f"nonce {tx.nonce} >= account nonce {n} + window {self.nonce_window}", tx_hash=h)
            ptx = PooledTx(tx_hash=h, sender=sender, nonce=tx.nonce, gas=tx.gas, raw=bytes(raw), tx=tx)
            inserted, evicted = self.mempool.add(ptx)
            if not inserted:
                raise MempoolFull(f"pool holds {len(self.mempool)} transactions", tx_hash=h)
        except TransactionRejected as exc:
            self.stats.count_tx_rejected(exc)
            raise
        if evicted is not None:
            self.stats.count_lost(self._evicted_error(evicted, h))
        self.stats.txs_accepted += 1
        return h

    def has_transaction(self, tx_hash: bytes) -> bool:
        return bytes(tx_hash) in self.mempool

    def _requeue_tx(self, tx) -> List[TransactionRejected]:
        """Put a transaction of an orphaned block back into the pool, under the rules of
        :meth:`add_transaction` against the new head.  Returns the typed errors of what was
        lost: this transaction (why it could not go back) and/or one it evicted."""
        h = tx.hash
        try:
            sender = self._check_tx(tx)
            if tx.gas > self.head.gas_limit:
                raise TxGasTooHigh(f"gas {tx.gas} > block gas limit {self.head.gas_limit}", tx_hash=h)
            n = self.nonce_of(sender)
            if tx.nonce < n:
                raise StaleNonce(
                    f"orphaned; nonce {tx.nonce} < account nonce {n}: another transaction of "
                    "its sender took that nonce on the new canonical chain",
                    tx_hash=h,
                )
            if tx.nonce >= n + self.nonce_window:
                raise NonceGap(f"orphaned; nonce {tx.nonce} >= account nonce {n} + window {self.nonce_window}",
                               tx_hash=h)
            inserted, evicted = self.mempool.add(PooledTx(h, sender, tx.nonce, tx.gas, tx.encode(), tx))
            if not inserted:
                raise MempoolFull(f"orphaned; pool full ({len(self.mempool)}) and it sorts after every "
                                  "pooled transaction", tx_hash=h)
        except TransactionRejected as exc:
            return [exc]
        except Exception as exc:  # not a known rule: still typed and counted, never dropped quietly
            return [RequeueFailed(f"{type(exc).__name__}: {exc}", tx_hash=h)]
        return [] if evicted is None else [self._evicted_error(evicted, h)]

    @staticmethod
    def _evicted_error(evicted: PooledTx, by: bytes) -> MempoolFull:
        return MempoolFull(f"evicted from the full pool by 0x{bytes(by).hex()}", tx_hash=evicted.tx_hash)

    def _drop_superseded(self) -> List[TransactionRejected]:
        """Remove pooled transactions whose nonce the new head already used (another
        transaction of the same sender is on the chain); returns them as errors."""
        out: List[TransactionRejected] = []
        nonces: Dict[bytes, int] = {}
        for ptx in list(self.mempool):
            n = nonces.get(ptx.sender)
            if n is None:
                n = nonces[ptx.sender] = self.nonce_of(ptx.sender)
            if ptx.nonce < n:
                self.mempool.remove(ptx.tx_hash)
                out.append(StaleNonce(
                    f"superseded: nonce {ptx.nonce} < account nonce {n} on the new head", tx_hash=ptx.tx_hash))
        return out

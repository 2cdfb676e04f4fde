"""A bounded, deterministic transaction pool.

Order is always ``(sender, nonce, tx hash)`` ascending, so two robots holding the same
transactions pick the same ones for a block whatever order they arrived in.  When the pool
is full a new transaction evicts the greatest entry if it sorts before it, else it is
refused (``MempoolFull``).
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass
from typing import Callable, Dict, Iterable, Iterator, List, Optional, Tuple

__all__ = ["PooledTx", "Mempool"]


@dataclass(frozen=True)
class PooledTx:
    tx_hash: bytes
    sender: bytes
    nonce: int
    gas: int
    raw: bytes
    tx: object  # py-evm SignedTransaction

    @property
    def key(self) -> Tuple[bytes, int, bytes]:
        return (self.sender, self.nonce, self.tx_hash)


class Mempool:
    def __init__(self, max_size: int = 1024) -> None:
        if max_size < 1:
            raise ValueError("max_size must be >= 1")
        self.max_size = int(max_size)
        self._by_hash: Dict[bytes, PooledTx] = {}
        self._keys: List[Tuple[bytes, int, bytes]] = []  # sorted

    def __len__(self) -> int:
        return len(self._by_hash)

    def __contains__(self, tx_hash: bytes) -> bool:
        return tx_hash in self._by_hash

    def get(self, tx_hash: bytes) -> Optional[PooledTx]:
        return self._by_hash.get(tx_hash)

    def add(self, ptx: PooledTx) -> Tuple[bool, Optional[PooledTx]]:
        """Insert; returns (inserted, evicted-or-None)."""
        if ptx.tx_hash in self._by_hash:
            return False, None
        evicted = None
        if len(self._by_hash) >= self.max_size:
            worst = self._keys[-1]
            if ptx.key >= worst:
                return False, None
            evicted = self.remove(worst[2])
        bisect.insort(self._keys, ptx.key)
        self._by_hash[ptx.tx_hash] = ptx
        return True, evicted

    def remove(self, tx_hash: bytes) -> Optional[PooledTx]:
        ptx = self._by_hash.pop(tx_hash, None)
        if ptx is not None:
            i = bisect.bisect_left(self._keys, ptx.key)
            if i < len(self._keys) and self._keys[i] == ptx.key:
                del self._keys[i]
        return ptx

    def __iter__(self) -> Iterator[PooledTx]:
        for k in list(self._keys):
            yield self._by_hash[k[2]]

    def prune(self, nonce_of: Callable[[bytes], int]) -> int:
        """Drop transactions whose nonce is below the sender's state nonce."""
        cache: Dict[bytes, int] = {}
        stale = []
        for sender, nonce, h in self._keys:
            n = cache.get(sender)
            if n is None:
                n = cache[sender] = nonce_of(sender)
            if nonce < n:
                stale.append(h)
        for h in stale:
            self.remove(h)
        return len(stale)

    def candidates(self, nonce_of: Callable[[bytes], int]) -> Iterator[PooledTx]:
        """Executable transactions in deterministic order: senders ascending, each sender's
        consecutive nonces from its state nonce (lowest hash first on a nonce clash)."""
        current: Optional[bytes] = None
        expected = 0
        for sender, nonce, h in list(self._keys):
            if sender != current:
                current = sender
                expected = nonce_of(sender)
            if nonce == expected:
                expected += 1
                yield self._by_hash[h]


def fair_order(candidates: Iterable[PooledTx], own: Optional[bytes] = None) -> List[PooledTx]:
    """Block-building order: the builder's own transactions first (as geth treats local
    ones), then one transaction per sender in turn (senders by address, each in nonce
    order), so with a per-block cap no sender starves the others by its address."""
    queues: Dict[bytes, List[PooledTx]] = {}
    for ptx in candidates:
        queues.setdefault(ptx.sender, []).append(ptx)
    out: List[PooledTx] = list(queues.pop(own, [])) if own is not None else []
    others = [queues[s] for s in sorted(queues)]
    depth = max((len(q) for q in others), default=0)
    for i in range(depth):
        out.extend(q[i] for q in others if i < len(q))
    return out

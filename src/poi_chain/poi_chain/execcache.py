"""Process-wide cache of EVM execution results (phase-2 speed-up for many chains in one process).

When 20 robots in one process import the same block on the same parent, the EVM work is
identical.  :class:`ExecutionCache` maps ``(parent state root, block hash)`` to an immutable
:class:`ExecOutcome`: the execution-determined header fields (state root, receipt root, gas
used, bloom, transaction root), or the error that made execution fail, plus every database
write the execution made (state/storage trie nodes, contract code, transaction and receipt
trie nodes: all content-addressed, keccak(value) == key).

A robot that finds an entry still decodes the block, checks its size, seal, certificate,
header rules, transaction signatures and chain ids itself, then copies the writes into its
own database (checking each node is content-addressed) and compares the cached state root,
receipt root, gas used and bloom with the header's claims, exactly as it would compare its
own execution.  What it skips is running the EVM.  Entries are only ever created from a real
execution (never from a header's claims), so a hit gives the same verdict as executing.
Python ``bytes`` are immutable and shared, so the copied nodes cost a dict entry per robot,
not a second copy of the data.

It also keeps the database a genesis produced (``get_genesis`` / ``put_genesis``): every robot
of a run starts from the same genesis, and building its state trie is most of a chain robot's
start-up (0.28 s a robot here, 28 s for 100).  A later chain copies the first one's database
(the same bytes ``Chain.from_genesis`` would write: keys and values are immutable ``bytes``).

Switch it on by passing the same ``ExecutionCache`` (e.g. :func:`shared_cache`) to every
``RobotChain``; ``None`` (the default) executes everything.
"""
from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass
from typing import Dict, Optional, Tuple

from eth.db.backends.memory import MemoryDB

__all__ = ["ExecOutcome", "ExecutionCache", "RecordingMemoryDB", "shared_cache"]


@dataclass(frozen=True)
class ExecOutcome:
    state_root: bytes = b""
    receipt_root: bytes = b""
    gas_used: int = 0
    bloom: int = 0
    transaction_root: bytes = b""
    writes: Tuple[Tuple[bytes, bytes], ...] = ()
    error: Optional[str] = None
    error_rule: Optional[str] = None

    @property
    def size_bytes(self) -> int:
        return sum(len(k) + len(v) for k, v in self.writes)


class ExecutionCache:
    def __init__(self, max_entries: int = 1024, max_reads: int = 65536, max_geneses: int = 4) -> None:
        self.max_entries = int(max_entries)
        self.max_reads = int(max_reads)
        self.max_geneses = int(max_geneses)
        self._geneses: "OrderedDict[tuple, Dict[bytes, bytes]]" = OrderedDict()
        self.genesis_hits = 0
        self._entries: "OrderedDict[Tuple[bytes, bytes], ExecOutcome]" = OrderedDict()
        self._reads: "OrderedDict[tuple, object]" = OrderedDict()
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0
        self.inserts = 0
        self.evictions = 0

    def __len__(self) -> int:
        return len(self._entries)

    def get(self, parent_state_root: bytes, block_hash: bytes) -> Optional[ExecOutcome]:
        key = (bytes(parent_state_root), bytes(block_hash))
        with self._lock:
            out = self._entries.get(key)
            if out is None:
                self.misses += 1
            else:
                self.hits += 1
                self._entries.move_to_end(key)
            return out

    def put(self, parent_state_root: bytes, block_hash: bytes, outcome: ExecOutcome) -> None:
        key = (bytes(parent_state_root), bytes(block_hash))
        with self._lock:
            if key in self._entries:
                return
            self._entries[key] = outcome
            self.inserts += 1
            while len(self._entries) > self.max_entries:
                self._entries.popitem(last=False)
                self.evictions += 1

    # -- reads of a state (pure functions of a state root or a header) -----------------
    def get_read(self, key: tuple):
        """A memoised state read (an account nonce at a state root, a view call at a header)
        made by any chain sharing this cache, or None."""
        return self._reads.get(key)

    def put_read(self, key: tuple, value) -> None:
        with self._lock:
            self._reads[key] = value
            while len(self._reads) > self.max_reads:
                self._reads.popitem(last=False)

    # -- genesis databases ------------------------------------------------------------
    def get_genesis(self, key: tuple) -> Optional[Dict[bytes, bytes]]:
        """The database (key -> value) a chain built from the genesis ``key`` names, or None.
        The caller copies it; it must not change the returned dict."""
        with self._lock:
            db = self._geneses.get(key)
            if db is not None:
                self.genesis_hits += 1
                self._geneses.move_to_end(key)
            return db

    def put_genesis(self, key: tuple, database: Dict[bytes, bytes]) -> None:
        with self._lock:
            if key in self._geneses:
                return
            self._geneses[key] = dict(database)
            while len(self._geneses) > self.max_geneses:
                self._geneses.popitem(last=False)

    def clear(self) -> None:
        with self._lock:
            self._entries.clear()
            self._reads.clear()
            self._geneses.clear()

    def stats(self) -> Dict[str, int]:
        return {
            "entries": len(self._entries),
            "hits": self.hits,
            "misses": self.misses,
            "inserts": self.inserts,
            "evictions": self.evictions,
        }


_SHARED: Optional[ExecutionCache] = None


def shared_cache() -> ExecutionCache:
    """The process-wide cache instance (created on first use)."""
    global _SHARED
    if _SHARED is None:
        _SHARED = ExecutionCache()
    return _SHARED


class RecordingMemoryDB(MemoryDB):
    """MemoryDB that can record every key written while ``recording`` is a dict."""

    def __init__(self, kv_store=None) -> None:
        super().__init__(kv_store)
        self.recording: Optional[Dict[bytes, bytes]] = None

    def __setitem__(self, key: bytes, value: bytes) -> None:
        self.kv_store[key] = value
        rec = self.recording
        if rec is not None:
            rec[key] = value

    def start(self) -> None:
        self.recording = {}

    def stop(self) -> Dict[bytes, bytes]:
        rec, self.recording = self.recording or {}, None
        return rec

"""Following a running robot's chain from the blocks the swarm publishes (no ROS here).

Every robot publishes the blocks it seals (``/epuck_<i>/chain/sealed``) and its view of its
chain (``/epuck_<i>/chain/status``); a read-only copy of robot N's chain imports every sealed
block into a verifying :class:`~poi_chain.chain.RobotChain` and pins the head to the one robot
N last reported. Topic bytes are hostile: a block that does not decode or fails verification
is counted and dropped; a block whose parent is not known yet (topics of different robots
arrive in any order) waits in a bounded buffer, the oldest dropped (and counted) when full,
and is imported once its parent is.
"""
from __future__ import annotations

import dataclasses
from collections import OrderedDict, deque
from typing import Dict, List, Optional, Set, Tuple

__all__ = ["FollowCounts", "LiveFollower", "EarlyBlocks", "DEFAULT_MAX_PENDING"]

#: blocks waiting for their parent (a partition of a few minutes at ~1 block/s, as gossip's pool)
DEFAULT_MAX_PENDING = 512


@dataclasses.dataclass
class FollowCounts:
    imported: int = 0
    known: int = 0  #: offered again (every robot that stores a block may be heard sealing it once)
    bad_rlp: int = 0
    refused: int = 0  #: decoded but failed verification (seal, state root, ...)
    pending: int = 0  #: waiting for their parent now
    pending_dropped: int = 0  #: evicted from a full buffer
    head_pins: int = 0  #: the head moved to the one the robot reported
    refused_by_rule: Dict[str, int] = dataclasses.field(default_factory=dict)


class LiveFollower:
    """Robot N's chain rebuilt from every robot's sealed blocks; ``offer`` never raises on
    what a topic carried."""

    def __init__(self, chain, max_pending: int = DEFAULT_MAX_PENDING) -> None:
        if max_pending < 1:
            raise ValueError(f"max_pending: {max_pending}: expected at least 1")
        self.chain = chain
        self.max_pending = int(max_pending)
        self.counts = FollowCounts()
        #: block hash -> (parent hash, raw), oldest first
        self._pending: "OrderedDict[bytes, Tuple[bytes, bytes]]" = OrderedDict()
        self._waiting_on: Dict[bytes, Set[bytes]] = {}
        #: the head robot N reported last (None: none yet; fork choice decides meanwhile)
        self.reported_head: Optional[Tuple[int, bytes]] = None

    def offer(self, raw: bytes) -> str:
        """Import one published block (and whatever waited on it): ``imported``, ``known``,
        ``pending``, ``bad_rlp`` or ``refused``."""
        outcome, block_hash = self._import(bytes(raw))
        if outcome == "imported":
            self._release(block_hash)
            self._pin()
        return outcome

    def report_head(self, height: int, head_hash: bytes) -> bool:
        """Robot N says its head is ``head_hash``: serve that head once the block is here
        (True when it is, now)."""
        head_hash = bytes(head_hash)
        if len(head_hash) != 32 or height < 0:
            return False
        self.reported_head = (int(height), head_hash)
        return self._pin()

    @property
    def synced(self) -> bool:
        """The served head is the one robot N reported last."""
        return self.reported_head is not None and self.chain.head_hash == self.reported_head[1]

    def _pin(self) -> bool:
        if self.reported_head is None:
            return False
        target = self.reported_head[1]
        if self.chain.head_hash == target:
            return True
        if not self.chain.pin_head(target):
            return False
        self.counts.head_pins += 1
        return True

    def _import(self, raw: bytes) -> Tuple[str, bytes]:
        from experiment_manager.rpc.rebuild import block_timestamp_of
        from poi_chain.errors import BlockRejected, UnknownParent

        try:
            now_s = block_timestamp_of(raw)  # judged at its own sealing time, as a replay is
        except ValueError:
            self.counts.bad_rlp += 1
            return "bad_rlp", b""
        try:
            result = self.chain.import_block(raw, now_s=now_s)
        except UnknownParent as exc:
            block_hash = bytes.fromhex(str(exc.block_hash).removeprefix("0x"))  # the error carries it as hex
            self._hold(block_hash, exc.parent_hash, raw)
            return "pending", block_hash
        except BlockRejected as exc:
            rule = str(getattr(exc, "rule", type(exc).__name__))
            self.counts.refused_by_rule[rule] = self.counts.refused_by_rule.get(rule, 0) + 1
            if rule in ("malformed_rlp", "too_large"):
                self.counts.bad_rlp += 1
                return "bad_rlp", b""
            self.counts.refused += 1
            return "refused", b""
        except Exception:  # noqa: BLE001 - a decoder or EVM fault on hostile bytes: counted, not raised
            self.counts.bad_rlp += 1
            return "bad_rlp", b""
        if result.known:
            self.counts.known += 1
            return "known", result.block_hash
        self.counts.imported += 1
        return "imported", result.block_hash

    def _hold(self, block_hash: bytes, parent_hash: bytes, raw: bytes) -> None:
        if block_hash in self._pending:
            return
        while len(self._pending) >= self.max_pending:
            old, (old_parent, _raw) = self._pending.popitem(last=False)
            self._forget(old, old_parent)
            self.counts.pending_dropped += 1
        self._pending[block_hash] = (parent_hash, raw)
        self._waiting_on.setdefault(parent_hash, set()).add(block_hash)
        self.counts.pending = len(self._pending)

    def _forget(self, block_hash: bytes, parent_hash: bytes) -> None:
        children = self._waiting_on.get(parent_hash)
        if children is not None:
            children.discard(block_hash)
            if not children:
                del self._waiting_on[parent_hash]

    def _release(self, parent_hash: bytes) -> None:
        """Import what waited on ``parent_hash``, and on those, ... (a loop, not recursion: a
        long chain of buffered blocks must not exhaust the stack)."""
        ready = [parent_hash]
        while ready:
            for child in sorted(self._waiting_on.pop(ready.pop(), ())):
                _parent, raw = self._pending.pop(child)
                self.counts.pending = len(self._pending)
                if self._import(raw)[0] == "imported":
                    ready.append(child)
        self.counts.pending = len(self._pending)


class EarlyBlocks:
    """Blocks heard before the genesis is known, newest kept: at most ``max_blocks`` and
    ``max_bytes`` (the oldest go first, counted in ``dropped``)."""

    def __init__(self, max_blocks: int, max_bytes: int) -> None:
        self.max_blocks, self.max_bytes = int(max_blocks), int(max_bytes)
        self._blocks: "deque[bytes]" = deque()
        self._bytes = 0
        self.dropped = 0

    def add(self, raw: bytes) -> None:
        self._blocks.append(raw)
        self._bytes += len(raw)
        while len(self._blocks) > self.max_blocks or self._bytes > self.max_bytes:
            self._bytes -= len(self._blocks.popleft())
            self.dropped += 1

    def drain(self) -> List[bytes]:
        out, self._blocks, self._bytes = list(self._blocks), deque(), 0
        return out

    def __len__(self) -> int:
        return len(self._blocks)

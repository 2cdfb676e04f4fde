"""Pure gossip logic for transactions and blocks over a lossy, range-limited broadcast radio.

No ROS, no sockets, no clock: the node feeds received packets to :meth:`Gossip.on_packet`
and, once per step, sends what :meth:`Gossip.outgoing` returns.  Payloads:

=================  ====  ===========================================================
kind               id    payload
=================  ====  ===========================================================
``KIND_TX``        2     raw signed transaction (EIP-2718 typed or EIP-155 legacy)
``KIND_BLOCK``     3     raw block RLP (py-evm ``LondonBlock`` sedes)
``KIND_GET_BLOCKS``4     ``RLP([block_hash (32 B), count])``: that block and up to
                         ``count - 1`` of its ancestors, please
``KIND_BLOCKS``    5     ``RLP([raw_block, ...])`` newest first (reply to GET_BLOCKS)
=================  ====  ===========================================================

(``KIND_OPINION = 1`` belongs to the agent layer and is not handled here.)

* Dedup by hash (bounded FIFO "seen" sets); a valid new transaction or block is relayed
  once.  After a sync (BLOCKS reply, or orphans connecting) the new head is relayed once.
* A block whose parent is unknown is first authenticated by the chain (seal and
  certificate, or PoW target: ``RobotChain.import_block`` raises ``unknown_parent`` only
  for such blocks) and then goes to a bounded orphan pool; the first missing ancestor is
  requested by hash (re-requested every ``request_retry_s`` while missing, because the
  radio loses packets).  The pool is shared fairly between authors: at most
  ``max_orphans_per_author`` each, and when it is full the author holding the most orphans
  loses its oldest one, so a flood by one signer evicts only its own blocks.
* Block requests are answered from a per-sender byte budget (``reply_bytes_per_s``, burst
  ``reply_burst_bytes``; ``sender`` is the radio's ground-truth id), so a small request cannot
  draw unbounded replies.
* Sending is fair: the robot's own blocks and transactions go first every step, then
  relays, requests, replies and relayed transactions take turns (round robin, rotating
  start), so no kind of received traffic can starve the others or the robot's own.
* Every ``head_announce_s`` (default 10 s; None: never) the head block is re-broadcast, so
  robots that come into range after a partition learn each other's heads even when no new
  block is being sealed.
* Everything iterates in insertion or sorted order, so the same packets in the same order
  give the same output.  Malformed input is counted by typed rule, never raised.
"""
from __future__ import annotations

from collections import OrderedDict, deque
from dataclasses import dataclass
from typing import Deque, Dict, List, Optional, Tuple

import rlp

from . import wire
from .chain import RobotChain, block_hash_of
from .crypto import keccak_bytes as keccak
from .errors import DEFERRED_RULES, BlockRejected, ChainError, MalformedPayload, MalformedRLP, TransactionRejected

__all__ = [
    "KIND_TX",
    "KIND_BLOCK",
    "KIND_GET_BLOCKS",
    "KIND_BLOCKS",
    "GOSSIP_KINDS",
    "Gossip",
    "GossipError",
    "encode_get_blocks",
    "decode_get_blocks",
    "encode_blocks",
    "decode_blocks",
]

KIND_TX = 2
KIND_BLOCK = 3
KIND_GET_BLOCKS = 4
KIND_BLOCKS = 5
GOSSIP_KINDS = (KIND_TX, KIND_BLOCK, KIND_GET_BLOCKS, KIND_BLOCKS)

#: rejections that may succeed later: the block is not remembered as bad
TRANSIENT_RULES = DEFERRED_RULES
#: the body does not match the header, or does not decode at all: the block hash (a header
#: hash) names the honest block too, so it must not be remembered as bad (else a copied header
#: with a junk body, sent first, would bar the real block)
BODY_MISMATCH_RULES = frozenset({"bad_tx_root", "uncles_not_allowed", "malformed_rlp", "too_large"})


class GossipError(ChainError):
    """A gossip packet that is not a valid message (counted under ``rule``)."""

    def __init__(self, rule: str, detail: str = "") -> None:
        self.rule = rule
        self.field = None
        self.block_hash = None
        super().__init__(f"gossip packet rejected [rule={rule}]: {detail}")


#: transaction rules that hold whatever the chain does next (the bytes themselves are bad)
INVALID_TX_RULES = frozenset({"malformed_tx", "tx_too_large", "bad_tx_signature", "bad_chain_id_tx",
                              "tx_gas_too_high"})


#: what the decoding libraries raise for bytes of the wrong shape (the shape guard's typed
#: error, pyrlp's decoding errors); anything else out of a decoder is a bug and is not
#: reported as a hostile packet
HOSTILE_BYTES_ERRORS = (MalformedPayload, rlp.exceptions.RLPException)


def encode_get_blocks(block_hash: bytes, count: int) -> bytes:
    return rlp.encode([bytes(block_hash), int(count)])


def decode_get_blocks(payload: bytes) -> Tuple[bytes, int]:
    try:
        payload = wire.check_shape(payload, wire.GET_BLOCKS_SHAPE, what="get-blocks request",
                                   max_bytes=wire.MAX_GET_BLOCKS_BYTES)
        item = rlp.decode(payload, strict=True)
    except HOSTILE_BYTES_ERRORS as exc:  # only the bytes' fault; a bug of ours propagates
        raise GossipError("malformed_get_blocks", str(exc)) from None
    if not (isinstance(item, list) and len(item) == 2 and isinstance(item[0], bytes)
            and isinstance(item[1], bytes) and len(item[0]) == 32):
        raise GossipError("malformed_get_blocks", "expected [hash32, count]")
    if item[1][:1] == b"\x00":
        raise GossipError("malformed_get_blocks", "non-canonical count")
    count = int.from_bytes(item[1], "big")
    if count < 1:
        raise GossipError("malformed_get_blocks", "count must be >= 1")
    return item[0], count


def encode_blocks(raw_blocks) -> bytes:
    return rlp.encode([bytes(b) for b in raw_blocks])


def decode_blocks(payload: bytes) -> List[bytes]:
    try:
        payload = wire.check_shape(payload, wire.BLOCKS_SHAPE, what="blocks reply",
                                   max_bytes=len(payload))
        items = rlp.decode(payload, strict=True)
    except HOSTILE_BYTES_ERRORS as exc:
        raise GossipError("malformed_blocks", str(exc)) from None
    if not isinstance(items, list) or not all(isinstance(x, bytes) for x in items):
        raise GossipError("malformed_blocks", "expected a list of raw blocks")
    return items


class _Seen:
    """Bounded FIFO set."""

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self._d: "OrderedDict[bytes, None]" = OrderedDict()

    def __contains__(self, key: bytes) -> bool:
        return key in self._d

    def add(self, key: bytes) -> None:
        if key in self._d:
            return
        self._d[key] = None
        if len(self._d) > self.capacity:
            self._d.popitem(last=False)

    def discard(self, key: bytes) -> None:
        self._d.pop(key, None)

    def __len__(self) -> int:
        return len(self._d)


@dataclass
class _Orphan:
    raw: bytes
    parent_hash: bytes
    number: int
    author: Optional[bytes] = None


class _ByteBudget:
    """Token bucket per sender in simulated seconds (LRU-bounded number of senders)."""

    def __init__(self, rate_per_s: float, burst: int, max_senders: int = 256) -> None:
        self.rate = float(rate_per_s)
        self.burst = int(burst)
        self.max_senders = int(max_senders)
        self._tokens: "OrderedDict[object, Tuple[float, float]]" = OrderedDict()

    def available(self, sender, now_s) -> float:
        tokens, at = self._tokens.get(sender, (float(self.burst), float(now_s)))
        return min(float(self.burst), tokens + max(0.0, float(now_s) - at) * self.rate)

    def spend(self, sender, amount: int, now_s) -> None:
        left = self.available(sender, now_s) - amount
        self._tokens[sender] = (left, float(now_s))
        self._tokens.move_to_end(sender)
        while len(self._tokens) > self.max_senders:
            self._tokens.popitem(last=False)


class Gossip:
    def __init__(
        self,
        chain: RobotChain,
        *,
        max_payload_bytes: int = 32 * 1024,
        max_msgs_per_step: int = 4,
        max_bytes_per_step: Optional[int] = None,
        max_orphans: int = 512,  # a partition of a few minutes: pairs seal ~1 block/s (thesis_code slots)
        seen_capacity: int = 4096,
        request_batch: int = 16,
        request_retry_s: float = 2.0,
        head_announce_s: Optional[float] = 10.0,
        max_queue: int = 256,
        max_orphans_per_author: Optional[int] = None,
        reply_bytes_per_s: float = 65536.0,  # two full replies a second: a deep fork syncs within a brief contact
        reply_burst_bytes: Optional[int] = None,
    ) -> None:
        self.chain = chain
        self.max_payload_bytes = int(max_payload_bytes)
        self.max_msgs_per_step = int(max_msgs_per_step)
        self.max_bytes_per_step = max_bytes_per_step
        self.max_orphans = int(max_orphans)
        self.request_batch = int(request_batch)
        self.request_retry_s = float(request_retry_s)
        self.head_announce_s = head_announce_s
        self.max_queue = int(max_queue)
        self.max_orphans_per_author = (
            max(1, self.max_orphans // 4) if max_orphans_per_author is None else int(max_orphans_per_author)
        )
        burst = self.max_payload_bytes if reply_burst_bytes is None else int(reply_burst_bytes)
        self._reply_budget = _ByteBudget(reply_bytes_per_s, burst)

        self._seen_tx = _Seen(seen_capacity)
        self._invalid_tx = _Seen(seen_capacity)  # seen and refused for a rule no head change lifts
        self._stale_tx = _Seen(seen_capacity)  # seen with a nonce my chain has already used
        self._stale_epoch = chain.stats.reorgs
        self._seen_block = _Seen(seen_capacity)
        self._orphans: "OrderedDict[bytes, _Orphan]" = OrderedDict()
        self._orphan_children: Dict[bytes, set] = {}
        self._requested: Dict[bytes, float] = {}
        # outgoing queues: own traffic first, then the others in turn
        self._q_own: Deque[Tuple[int, bytes]] = deque()
        self._q_blocks: Deque[Tuple[int, bytes]] = deque()
        self._q_requests: Deque[Tuple[int, bytes]] = deque()
        self._q_replies: Deque[Tuple[int, bytes]] = deque()
        self._q_txs: Deque[Tuple[int, bytes]] = deque()
        self._queued_keys: set = set()
        self._turn = 0
        self._last_relayed_head: bytes = chain.head_hash
        self._last_announce: Optional[float] = None

        self.counters: Dict[str, int] = {}
        self.rejected_by_rule: Dict[str, int] = {}

    # -- bookkeeping ---------------------------------------------------------------------
    def _inc(self, name: str, by: int = 1) -> None:
        self.counters[name] = self.counters.get(name, 0) + by

    def _rejected(self, rule: str) -> str:
        self.rejected_by_rule[rule] = self.rejected_by_rule.get(rule, 0) + 1
        return "rejected:" + rule

    def _enqueue(self, queue: Deque, kind: int, payload: bytes) -> bool:
        """Queue a packet; False when it is too big or already queued."""
        if len(payload) > self.max_payload_bytes:
            self._inc("dropped_oversize_out")
            return False
        key = (kind, keccak(payload))
        if key in self._queued_keys:
            return False
        queue.append((kind, payload))
        self._queued_keys.add(key)
        while len(queue) > self.max_queue:
            k, p = queue.popleft()
            self._queued_keys.discard((k, keccak(p)))
            self._inc("dropped_queue_full")
        return True

    @property
    def orphan_count(self) -> int:
        return len(self._orphans)

    def stats(self) -> Dict[str, object]:
        return {
            "counters": dict(sorted(self.counters.items())),
            "rejected_by_rule": dict(sorted(self.rejected_by_rule.items())),
            "orphans": len(self._orphans),
            "pending_requests": len(self._requested),
            "queued": sum(len(q) for q in self._queues()),
        }

    # -- local publishing ----------------------------------------------------------------
    def publish_tx(self, raw: bytes, now_s=None) -> bytes:
        """Add a locally created transaction to the chain and queue it (raises on rejection)."""
        h = self.chain.add_transaction(raw)
        if h not in self._seen_tx:
            self._seen_tx.add(h)
            self._enqueue(self._q_own, KIND_TX, bytes(raw))
        return h

    def reannounce_tx(self, raw: bytes) -> bool:
        """Send one of my pooled transactions again (geth announces its pool to new peers):
        a neighbour met after a partition, or one whose pool dropped it, has not got it.
        It shares the relayed-transaction turn, so it never delays blocks."""
        return self._enqueue(self._q_txs, KIND_TX, bytes(raw))

    def announce_head(self) -> bool:
        """Queue my head block (the periodic announcement; for a peer that just connected,
        geth's handshake: it asks for the ancestors it lacks, as for any orphan): False before a head."""
        if self.chain.height == 0:
            return False
        raw = self.chain.get_block_rlp(self.chain.head_hash)
        return raw is not None and self._enqueue(self._q_blocks, KIND_BLOCK, raw)

    def publish_block(self, raw: bytes) -> None:
        """Queue a block this robot sealed (already in its chain)."""
        try:
            h = block_hash_of(raw)
        except MalformedRLP:
            return
        self._seen_block.add(h)
        self._enqueue(self._q_own, KIND_BLOCK, bytes(raw))
        if self.chain.head_hash == h:
            self._last_relayed_head = h

    # -- receiving -----------------------------------------------------------------------
    def on_packet(self, kind: int, payload: bytes, now_s, sender=None) -> str:
        """Handle one received packet; returns a short outcome tag (never raises).

        ``sender`` is the radio's ground-truth id of the transmitter (the arena stamps it);
        it keys the per-sender reply budget.
        """
        try:
            payload = bytes(payload)
        except (TypeError, ValueError):  # not a byte sequence (an int over 255, a str...)
            return self._rejected("malformed_packet")
        if len(payload) > self.max_payload_bytes:
            return self._rejected("oversized_packet")
        try:
            if kind == KIND_TX:
                return self._on_tx(payload)
            if kind == KIND_BLOCK:
                out = self._on_block(payload, now_s, relay=True)
                self._relay_head_if_changed()
                return out
            if kind == KIND_GET_BLOCKS:
                return self._on_get_blocks(payload, now_s, sender)
            if kind == KIND_BLOCKS:
                return self._on_blocks(payload, now_s)
            return self._rejected("unknown_kind")
        except GossipError as exc:
            return self._rejected(exc.rule)
        except Exception as exc:  # defensive: a packet must never take the robot down
            self._inc("internal_error")
            return self._rejected("internal_error:" + type(exc).__name__)

    def _on_tx(self, payload: bytes) -> str:
        h = keccak(payload)  # == tx hash for typed and legacy encodings
        if self._stale_epoch != self.chain.stats.reorgs:  # a re-org can make a mined one pending again
            self._stale_epoch = self.chain.stats.reorgs
            self._stale_tx = _Seen(self._stale_tx.capacity)
        if h in self._seen_tx and (h in self._invalid_tx or h in self._stale_tx or self.chain.has_transaction(h)):
            self._inc("tx_dup")
            return "known"
        # seen but not pooled: a re-org, an eviction or a nonce gap dropped it; take it again
        self._seen_tx.add(h)
        try:
            self.chain.add_transaction(payload)
        except TransactionRejected as exc:
            self._inc("tx_rejected")
            if exc.rule in INVALID_TX_RULES:
                self._invalid_tx.add(h)  # refused for good: a repeat costs no signature check
            elif exc.rule == "stale_nonce":
                self._stale_tx.add(h)  # mined here (or superseded) until the next re-org
            return self._rejected(exc.rule)
        self._inc("tx_new")
        self._enqueue(self._q_txs, KIND_TX, payload)
        return "new"

    def _on_block(self, raw: bytes, now_s, relay: bool) -> str:
        try:
            h = block_hash_of(raw)
        except MalformedRLP:
            self.chain.stats.count_block_rejected(MalformedRLP("gossip payload is not block RLP"))
            return self._rejected("malformed_rlp")
        if h in self._seen_block or h in self._orphans:
            self._inc("block_dup")
            return "known"
        if self.chain.has_block(h):
            self._seen_block.add(h)
            self._inc("block_dup")
            return "known"
        try:
            self.chain.import_block(raw, now_s)
        except BlockRejected as exc:
            if exc.rule == "unknown_parent":
                self._add_orphan(h, raw, exc.parent_hash, exc.number, now_s, author=exc.author)
                return "orphan" if h in self._orphans else "orphan_dropped"
            if exc.rule not in TRANSIENT_RULES and exc.rule not in BODY_MISMATCH_RULES:
                self._seen_block.add(h)
            self._inc("block_rejected")
            return self._rejected(exc.rule)
        self._seen_block.add(h)
        self._requested.pop(h, None)
        self._inc("block_new")
        if relay:
            self._enqueue(self._q_blocks, KIND_BLOCK, raw)
        self._connect_orphans(h, now_s)
        return "new"

    def _on_get_blocks(self, payload: bytes, now_s, sender=None) -> str:
        want, count = decode_get_blocks(payload)
        count = min(count, self.request_batch)
        hashes = self.chain.ancestor_hashes(want, count)
        if not hashes:
            self._inc("get_blocks_unknown")
            return "unknown"
        allowance = min(self.max_payload_bytes, self._reply_budget.available(sender, now_s))
        raws: List[bytes] = []
        size = 8
        trimmed = False
        for bh in hashes:
            raw = self.chain.get_block_rlp(bh)
            if raw is None:
                break
            if size + len(raw) + 8 > allowance:
                trimmed = size + len(raw) + 8 <= self.max_payload_bytes  # the budget cut it short
                break
            raws.append(raw)
            size += len(raw) + 8
        if trimmed and raws:
            self._inc("get_blocks_trimmed")
        if not raws:
            if trimmed:
                self._inc("get_blocks_throttled")
                return "throttled"
            self._inc("get_blocks_too_big")
            return "too_big"
        reply = encode_blocks(raws)
        if self._enqueue(self._q_replies, KIND_BLOCKS, reply):
            self._reply_budget.spend(sender, len(reply), now_s)
        self._inc("get_blocks_served")
        return "served"

    def _on_blocks(self, payload: bytes, now_s) -> str:
        raws = decode_blocks(payload)
        outcomes = []
        for raw in reversed(raws):  # oldest first
            outcomes.append(self._on_block(raw, now_s, relay=False))
        self._relay_head_if_changed()
        self._inc("blocks_replies")
        new = sum(1 for o in outcomes if o == "new")
        return f"blocks:{new}/{len(raws)}"

    # -- orphans / sync ------------------------------------------------------------------
    def _add_orphan(self, h: bytes, raw: bytes, parent_hash: bytes, number: int, now_s,
                    author: Optional[bytes] = None) -> None:
        self._orphans[h] = _Orphan(raw, parent_hash, number, author)
        self._orphan_children.setdefault(parent_hash, set()).add(h)
        self._inc("orphans_added")
        mine = [oh for oh, o in self._orphans.items() if o.author == author]
        if len(mine) > self.max_orphans_per_author:
            self._evict_orphan(mine[0])  # over its own share: the author's oldest goes
        while len(self._orphans) > self.max_orphans:
            self._evict_orphan(self._eviction_victim())
        if h in self._orphans:
            self._request_missing(h, now_s, force=False)

    def _eviction_victim(self) -> bytes:
        """Oldest orphan of the author holding the most orphans."""
        per_author: Dict[Optional[bytes], int] = {}
        for o in self._orphans.values():
            per_author[o.author] = per_author.get(o.author, 0) + 1
        most = max(per_author.values())
        return next(oh for oh, o in self._orphans.items() if per_author[o.author] == most)

    def _evict_orphan(self, old_h: bytes) -> None:
        old = self._orphans.pop(old_h)
        kids = self._orphan_children.get(old.parent_hash)
        if kids is not None:
            kids.discard(old_h)
            if not kids:
                del self._orphan_children[old.parent_hash]
        self._inc("orphans_evicted")

    def _missing_root(self, h: bytes) -> Tuple[bytes, int]:
        """(first missing ancestor hash, number of that ancestor) for orphan ``h``."""
        o = self._orphans[h]
        seen = set()
        while o.parent_hash in self._orphans and o.parent_hash not in seen:
            seen.add(o.parent_hash)
            o = self._orphans[o.parent_hash]
        return o.parent_hash, o.number - 1

    def _request_missing(self, h: bytes, now_s, force: bool) -> None:
        root, root_number = self._missing_root(h)
        if self.chain.has_block(root):
            return
        last = self._requested.get(root)
        if last is not None and not force and now_s - last < self.request_retry_s:
            return
        count = max(1, min(self.request_batch, root_number - self.chain.height + 1))
        self._requested[root] = now_s
        self._enqueue(self._q_requests, KIND_GET_BLOCKS, encode_get_blocks(root, count))
        self._inc("requests_sent")

    def _connect_orphans(self, parent_hash: bytes, now_s) -> None:
        stack = [parent_hash]
        while stack:
            p = stack.pop()
            kids = self._orphan_children.pop(p, None)
            if not kids:
                continue
            for kh in sorted(kids, reverse=True):
                o = self._orphans.pop(kh, None)
                if o is None:
                    continue
                try:
                    self.chain.import_block(o.raw, now_s)
                except BlockRejected as exc:
                    if exc.rule not in TRANSIENT_RULES:
                        self._seen_block.add(kh)
                    self._rejected(exc.rule)
                    continue
                self._seen_block.add(kh)
                self._inc("orphans_connected")
                stack.append(kh)

    def _relay_head_if_changed(self) -> None:
        head = self.chain.head_hash
        if head != self._last_relayed_head:
            self._last_relayed_head = head
            raw = self.chain.get_block_rlp(head)
            if raw is not None:
                self._enqueue(self._q_blocks, KIND_BLOCK, raw)

    # -- sending -------------------------------------------------------------------------
    def outgoing(self, now_s) -> List[Tuple[int, bytes]]:
        """At most ``max_msgs_per_step`` packets (and ``max_bytes_per_step`` bytes) to send now."""
        # orphans whose parent arrived by another path (e.g. a block sealed here)
        for parent in sorted(p for p in self._orphan_children if self.chain.has_block(p)):
            self._connect_orphans(parent, now_s)
        self._relay_head_if_changed()
        # re-request missing ancestors of orphans (lossy radio); oldest orphans first
        for h in list(self._orphans)[: self.max_msgs_per_step]:
            if h in self._orphans:
                self._request_missing(h, now_s, force=False)
        for root in [r for r in self._requested if self.chain.has_block(r)]:
            del self._requested[root]
        if self.head_announce_s is not None and self.chain.height > 0:
            if self._last_announce is None or self.announce_due(now_s):
                self._last_announce = now_s
                self.announce_head()
        out: List[Tuple[int, bytes]] = []
        budget = [self.max_bytes_per_step]

        def take(q: Deque) -> bool:
            if not q or len(out) >= self.max_msgs_per_step:
                return False
            kind, payload = q[0]
            if budget[0] is not None and len(payload) > budget[0]:
                return False
            q.popleft()
            self._queued_keys.discard((kind, keccak(payload)))
            out.append((kind, payload))
            if budget[0] is not None:
                budget[0] -= len(payload)
            return True

        while take(self._q_own):
            pass
        others = (self._q_blocks, self._q_requests, self._q_replies, self._q_txs)
        start = self._turn % len(others)
        self._turn += 1
        progress = True
        while progress and len(out) < self.max_msgs_per_step:
            progress = False
            for i in range(len(others)):
                progress = take(others[(start + i) % len(others)]) or progress
        self._inc("sent", len(out))
        return out

    def quiet(self) -> bool:
        """Nothing to send, request or connect: an :meth:`outgoing` call now would only turn
        the queues' round robin (and re-announce the head when :meth:`next_announce_s` is due)."""
        first_announce = (self.head_announce_s is not None and self._last_announce is None
                          and self.chain.height > 0)
        return not (self._orphans or self._orphan_children or self._requested or first_announce
                    or any(self._queues()) or self.chain.head_hash != self._last_relayed_head)

    def next_announce_s(self) -> Optional[float]:
        """About when the periodic head announcement is next due (None: never, or not before
        a head exists; the first one goes out at the first step with a head, see :meth:`quiet`);
        :meth:`announce_due` is the exact test."""
        if self.head_announce_s is None or self._last_announce is None:
            return None
        return self._last_announce + self.head_announce_s

    def announce_due(self, now_s) -> bool:
        return now_s - self._last_announce >= self.head_announce_s

    def skip_quiet_steps(self, count: int) -> None:
        """Account for ``count`` :meth:`outgoing` calls skipped while :meth:`quiet`: each would
        have sent nothing and advanced the round robin by one."""
        self._turn += count

    def _queues(self):
        return (self._q_own, self._q_blocks, self._q_requests, self._q_replies, self._q_txs)

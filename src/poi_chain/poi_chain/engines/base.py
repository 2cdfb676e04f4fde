"""The consensus-engine interface shared by PoI, PoW and Clique-style PoA.

A :class:`ConsensusEngine` is owned by one robot's :class:`~poi_chain.chain.RobotChain`.  It
never touches the database: the chain hands it the parent header, the simulated time and a
:class:`ChainView` (genesis facts, the revocation list and a window of recent headers).

Life of a block::

    tpl = engine.prepare(parent, now_s, view)    # None: not allowed / not my turn yet
    ... chain executes transactions under a header made from tpl ...
    sealed = engine.seal(header, budget)          # None: keep going next tick (PoW)
    author = engine.verify(header, parent, view, now_s)   # receiver; raises BlockRejected

Fork choice is the same for every engine: the chain with the highest total difficulty
(py-evm's score) wins; equal scores are broken by :meth:`ConsensusEngine.tie_break`, a value
no author can choose (PoI, PoA: ``keccak(tag | parent hash | author)``; PoW: the block hash,
which costs a full solution to change), then by the lower block hash, so that every robot
ends on the same head whatever order blocks arrived in.  Each engine encodes its preference
in the header ``difficulty`` (PoI: ``2**20 - (ts - parent.ts)``; PoA: in-turn 2 /
out-of-turn 1; PoW: the constant target difficulty) and :meth:`verify` checks that value.

Timestamps are bounded by the receiver's clock at receipt: ``ts <= now + allowed_drift_s``
(else ``future_timestamp``), and a block with ``ts < now - max_block_age_s`` is *late*
(:meth:`ConsensusEngine.is_timely`): the chain stores it but does not let it take the head
from a head it received in time unless it is higher (see ``HEADER_LAYOUT.md``).
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections import OrderedDict
from dataclasses import dataclass
from typing import Callable, Dict, Optional, Protocol, Sequence, Tuple

from eth.constants import ZERO_HASH32
from eth_utils import keccak

from ..crypto import SEAL_BYTES, VANITY_BYTES, recover_address, seal_hash
from ..errors import BadSeal, BadVanity, FutureTimestamp

__all__ = [
    "HeaderTemplate",
    "ChainView",
    "ConsensusEngine",
    "floor_s",
    "fork_choice_key",
    "author_tie_break",
    "check_vanity",
    "DEFAULT_MAX_BLOCK_AGE_S",
]

#: Default bound on a block's age at receipt (s): well above an honest radio/sync delay of a
#: tip (blocks come every few seconds), small against a run; see ``HEADER_LAYOUT.md``.
DEFAULT_MAX_BLOCK_AGE_S = 30
TIE_BREAK_TAG = b"POI-SWARM/fork-tie/v1"


def floor_s(now_s) -> int:
    """Simulated seconds as the integer used in block timestamps."""
    return int(math.floor(now_s))


def fork_choice_key(score: int, block_hash: bytes, tie_break: Optional[bytes] = None) -> Tuple[int, int, int]:
    """Bigger is better: total difficulty, then the lower tie-break value (the engine's
    :meth:`ConsensusEngine.tie_break`; the block hash when not given), then the lower hash."""
    tie = block_hash if tie_break is None else tie_break
    return (score, -int.from_bytes(tie, "big"), -int.from_bytes(block_hash, "big"))


def author_tie_break(header) -> bytes:
    """``keccak(tag | parent_hash | author)``: fixed once the author picks a parent, so
    grinding free header bytes, the seal's nonce or the transaction set changes nothing.
    ``coinbase`` is the author here: PoI and PoA require it to equal the recovered seal."""
    return keccak(TIE_BREAK_TAG + bytes(header.parent_hash) + bytes(header.coinbase))


def check_vanity(extra_data: bytes, expected: bytes, block_hash: bytes) -> None:
    """The 32 vanity bytes are fixed per engine: no free bytes to grind."""
    if extra_data[:VANITY_BYTES] != expected:
        raise BadVanity(
            f"vanity 0x{bytes(extra_data[:VANITY_BYTES]).hex()} is not the fixed "
            f"{expected.rstrip(bytes(1))!r} (zero-padded to {VANITY_BYTES} bytes)",
            block_hash=block_hash,
        )


@dataclass(frozen=True)
class HeaderTemplate:
    """Consensus fields of a block about to be built (extra_data already has its final size,
    with the seal bytes zeroed)."""

    timestamp: int
    difficulty: int
    coinbase: bytes
    extra_data: bytes
    mix_hash: bytes = ZERO_HASH32
    nonce: bytes = b"\x00" * 8


class ChainView(Protocol):
    """What an engine may read from the chain it validates for."""

    chain_id: int
    #: PoI controller address from the genesis extra data (None if absent)
    controller: Optional[bytes]
    #: PoA signer set from the genesis extra data (ascending)
    signers: Tuple[bytes, ...]
    #: current :class:`poi_chain.revocation.RevocationList` or None
    revocations: object

    def recent_headers(self, header, count: int) -> Sequence:
        """``header`` and its ancestors, newest first, at most ``count``, genesis excluded.

        Every header returned was validated by the engine when imported, so its
        ``coinbase`` is its (seal-recovered) author.
        """


class ConsensusEngine(ABC):
    name: str = "base"

    def __init__(self, *, allowed_drift_s: int = 1,
                 max_block_age_s: Optional[int] = DEFAULT_MAX_BLOCK_AGE_S) -> None:
        if allowed_drift_s < 0:
            raise ValueError("allowed_drift_s must be >= 0")
        if max_block_age_s is not None and max_block_age_s < 0:
            raise ValueError("max_block_age_s must be >= 0 (or None: no bound)")
        self.allowed_drift_s = int(allowed_drift_s)
        self.max_block_age_s = None if max_block_age_s is None else int(max_block_age_s)

    # -- identity ------------------------------------------------------------------------
    @property
    @abstractmethod
    def miner(self) -> Optional[bytes]:
        """Address this engine seals as (None: validate-only)."""

    # -- producing -----------------------------------------------------------------------
    @abstractmethod
    def prepare(self, parent, now_s, view: ChainView) -> Optional[HeaderTemplate]:
        """Consensus fields for a child of ``parent`` sealed at ``now_s``; None when this
        miner may not (yet) seal on ``parent``."""

    @abstractmethod
    def seal(self, header, budget: Optional[int] = None):
        """Return the sealed header, or None if more work is needed (call again)."""

    #: True when :meth:`prepare` returns None whenever ``floor(now) < earliest_time(parent)``:
    #: the chain then skips building on that parent until then (no per-tick prepare)
    slot_is_exact: bool = False

    #: True for an engine whose solutions are drawn before the block exists (PoW, timing
    #: "drawn"): the chain builds the candidate only at the solution's tick
    draws_solutions: bool = False

    def earliest_time(self, parent, view: ChainView) -> Optional[int]:
        """Earliest simulated second at which :meth:`prepare` could succeed (None: never/unknown)."""
        return None

    def reset(self) -> None:
        """Forget resumable sealing state."""

    # -- validating ----------------------------------------------------------------------
    @abstractmethod
    def verify_seal(self, header) -> bytes:
        """Parent-free seal check; returns the author.  Raises :class:`BlockRejected`."""

    @abstractmethod
    def verify(self, header, parent, view: ChainView, now_s) -> bytes:
        """Every consensus rule of ``header`` as a child of ``parent``; returns the author.
        Called before any transaction is executed.  Raises :class:`BlockRejected`."""

    def check_header_standalone(self, header, view: ChainView, now_s) -> bytes:
        """The rules a header alone can be held to (no parent): seal, identity, difficulty
        range, not from the future.  Run before a block whose parent is unknown is kept or
        answered for.  Returns the authenticated author.  Raises :class:`BlockRejected`."""
        self.check_not_future(header, now_s)
        return self.verify_seal(header)

    #: True when the author is authenticated by a signature (PoI, PoA): then two blocks by
    #: one author at one height are an equivocation.  PoW's coinbase is a free field.
    authenticates_author: bool = True

    def author(self, header) -> bytes:
        return self.verify_seal(header)

    def violates_revocations(self, header, revocations) -> bool:
        """Whether a stored header is invalid under a newly installed revocation list
        (only certificate-based engines have anything to revoke)."""
        return False

    # -- shared rules --------------------------------------------------------------------
    def check_not_future(self, header, now_s) -> None:
        limit = floor_s(now_s) + self.allowed_drift_s
        if header.timestamp > limit:
            raise FutureTimestamp(
                f"timestamp {header.timestamp} > now {floor_s(now_s)} + drift {self.allowed_drift_s}",
                block_hash=header.hash,
            )

    def is_timely(self, header, now_s) -> bool:
        """Whether ``header`` is at most ``max_block_age_s`` old by the receiver's (simulated)
        clock.  A late block is still valid; the chain only keeps it from displacing a head it
        received in time at the same or a greater height (``HEADER_LAYOUT.md``)."""
        limit = self.max_block_age_s
        return limit is None or header.timestamp >= floor_s(now_s) - limit

    def tie_break(self, header) -> bytes:
        """Equal total difficulty: the lower value wins.  Default: the block hash (PoW,
        where every candidate hash costs a full solution)."""
        return header.hash

    def describe(self) -> dict:
        return {"engine": self.name, "allowed_drift_s": self.allowed_drift_s,
                "max_block_age_s": self.max_block_age_s}


class SealAuthors:
    """A block's author recovered from its trailing 65-byte seal (Clique-style, PoI and PoA),
    cached by block hash: every robot sees the same header several times (relays, re-orgs).
    Engines share one cache per seal layout (:meth:`shared`): in a composed run every robot
    imports the same blocks, and the author is a pure function of the header."""

    _shared: Dict[Callable, "SealAuthors"] = {}

    def __init__(self, capacity: int = 4096) -> None:
        self.capacity = capacity
        self._cache: "OrderedDict[bytes, bytes]" = OrderedDict()

    @classmethod
    def shared(cls, check_extra: Callable[[bytes, bytes], None]) -> "SealAuthors":
        """The process's cache for headers whose layout ``check_extra`` checks (a hit skips
        the check, so each layout has its own)."""
        cache = cls._shared.get(check_extra)
        if cache is None:
            cache = cls._shared[check_extra] = cls(capacity=16384)
        return cache

    def recover(self, header, check_extra: Callable[[bytes, bytes], None]) -> bytes:
        """``check_extra(extra_data, block_hash)`` raises when the engine's layout is wrong."""
        h = header.hash
        cached = self._cache.get(h)
        if cached is not None:
            return cached
        check_extra(header.extra_data, h)
        author = recover_address(seal_hash(header), header.extra_data[-SEAL_BYTES:])
        if author is None:
            raise BadSeal("seal does not recover to a public key (or has high s / bad v)", block_hash=h)
        self._cache[h] = author
        if len(self._cache) > self.capacity:
            self._cache.popitem(last=False)
        return author

"""Clique-style proof of authority (EIP-225 without signer voting).

* Signers are fixed in the genesis extra data (``genesis.encode_genesis_extra``), ascending.
* ``extra_data = vanity (32 B) | seal (65 B)``; the seal signs
  ``keccak(RLP(header with the seal cut off))``; the author is *recovered* and must be a
  signer and equal ``coinbase``.
* In-turn signer of block ``b`` is ``signers[b % N]``: difficulty 2; anyone else 1.
* Signer limit: a signer may seal at most one of every ``floor(N/2) + 1`` consecutive blocks
  (it must not appear among the authors of the last ``floor(N/2)`` blocks).
* ``timestamp >= parent.timestamp + period_s``; blocks from the future are rejected.
* The vanity is fixed (``bad_vanity``); equal scores break on ``keccak(tag | parent | signer)``.
* Out-of-turn signers wait a deterministic wiggle of ``1 .. floor(N/2)+1`` seconds (seeded by
  signer and parent hash), the integer-second analogue of Clique's random 500 ms slots.
  The wiggle is the sealer's own choice and is not checked by validators (as in Clique).
"""
from __future__ import annotations

from typing import Optional

from eth_keys import keys

from ..crypto import SEAL_BYTES, VANITY_BYTES, address_of, det_int, seal_hash, sign_hash
from ..errors import BadExtraData, NotASigner, SignerLimit, TimestampTooEarly, WrongAuthor, WrongDifficulty
from .base import (
    DEFAULT_MAX_BLOCK_AGE_S,
    ChainView,
    ConsensusEngine,
    HeaderTemplate,
    SealAuthors,
    author_tie_break,
    check_vanity,
    floor_s,
)

__all__ = ["PoAEngine", "POA_VANITY", "DIFF_IN_TURN", "DIFF_NO_TURN"]

POA_VANITY = b"POI-SWARM/poa/v1".ljust(VANITY_BYTES, b"\x00")
DIFF_IN_TURN = 2
DIFF_NO_TURN = 1


class PoAEngine(ConsensusEngine):
    name = "poa"

    def __init__(
        self,
        key: Optional[keys.PrivateKey] = None,
        *,
        period_s: int = 1,
        allowed_drift_s: int = 1,
        max_block_age_s: Optional[int] = DEFAULT_MAX_BLOCK_AGE_S,
        wiggle_seed: bytes = b"",
    ) -> None:
        super().__init__(allowed_drift_s=allowed_drift_s, max_block_age_s=max_block_age_s)
        if period_s < 1:
            raise ValueError("period_s must be >= 1")
        self.key = key
        self._miner = address_of(key) if key is not None else None
        self.period_s = int(period_s)
        self.wiggle_seed = bytes(wiggle_seed)
        self._seal_authors = SealAuthors.shared(_check_poa_extra)

    @property
    def miner(self) -> Optional[bytes]:
        return self._miner

    @staticmethod
    def in_turn_signer(number: int, view: ChainView) -> Optional[bytes]:
        signers = view.signers
        return signers[number % len(signers)] if signers else None

    def expected_difficulty(self, number: int, author: bytes, view: ChainView) -> int:
        return DIFF_IN_TURN if self.in_turn_signer(number, view) == author else DIFF_NO_TURN

    def recently_signed(self, signer: bytes, parent, view: ChainView) -> Optional[int]:
        limit = len(view.signers) // 2
        if limit == 0:
            return None
        for pos, h in enumerate(view.recent_headers(parent, limit), start=1):
            if h.coinbase == signer:
                return pos
        return None

    def wiggle(self, signer: bytes, parent_hash: bytes, n_signers: int) -> int:
        return 1 + det_int(b"poa-wiggle", self.wiggle_seed, signer, parent_hash) % (n_signers // 2 + 1)

    def _ready_at(self, parent, view: ChainView) -> Optional[int]:
        me = self._miner
        if me is None or me not in view.signers:
            return None
        delay = 0
        if self.in_turn_signer(parent.block_number + 1, view) != me:
            delay = self.wiggle(me, parent.hash, len(view.signers))
        return parent.timestamp + self.period_s + delay

    slot_is_exact = True  # prepare() refuses every second before the slot

    def earliest_time(self, parent, view: ChainView) -> Optional[int]:
        return self._ready_at(parent, view)

    def prepare(self, parent, now_s, view: ChainView) -> Optional[HeaderTemplate]:
        ready = self._ready_at(parent, view)
        if ready is None:
            return None
        ts = floor_s(now_s)
        if ts < ready:
            return None
        if self.recently_signed(self._miner, parent, view) is not None:
            return None
        return HeaderTemplate(
            timestamp=ts,
            difficulty=self.expected_difficulty(parent.block_number + 1, self._miner, view),
            coinbase=self._miner,
            extra_data=POA_VANITY + b"\x00" * SEAL_BYTES,
        )

    def seal(self, header, budget: Optional[int] = None):
        if self.key is None:
            raise RuntimeError("validate-only engine cannot seal")
        extra = header.extra_data
        return header.copy(extra_data=extra[:-SEAL_BYTES] + sign_hash(self.key, seal_hash(header)))

    def verify_seal(self, header) -> bytes:
        return self._seal_authors.recover(header, _check_poa_extra)

    def tie_break(self, header) -> bytes:
        return author_tie_break(header)

    def check_header_standalone(self, header, view: ChainView, now_s) -> bytes:
        """A PoA header authenticates itself: seal of a genesis signer, coinbase, and the
        in-turn difficulty (a function of the number alone)."""
        self.check_not_future(header, now_s)
        return self._check_identity(header, view)

    def _check_identity(self, header, view: ChainView) -> bytes:
        h = header.hash
        author = self.verify_seal(header)
        if author not in view.signers:
            raise NotASigner(f"0x{author.hex()} is not in the genesis signer set", block_hash=h)
        if header.coinbase != author:
            raise WrongAuthor(
                f"coinbase 0x{header.coinbase.hex()} is not the sealer 0x{author.hex()}", block_hash=h
            )
        expected = self.expected_difficulty(header.block_number, author, view)
        if header.difficulty != expected:
            raise WrongDifficulty(
                f"difficulty {header.difficulty}, expected {expected} "
                f"({'in' if expected == DIFF_IN_TURN else 'out of'} turn)",
                block_hash=h,
            )
        return author

    def verify(self, header, parent, view: ChainView, now_s) -> bytes:
        h = header.hash
        self.check_not_future(header, now_s)
        author = self._check_identity(header, view)
        if header.timestamp < parent.timestamp + self.period_s:
            raise TimestampTooEarly(
                f"timestamp {header.timestamp} < parent {parent.timestamp} + period {self.period_s}",
                block_hash=h,
            )
        pos = self.recently_signed(author, parent, view)
        if pos is not None:
            n = len(view.signers)
            raise SignerLimit(
                f"0x{author.hex()} sealed block -{pos}; with {n} signers it may seal one of every "
                f"{n // 2 + 1} consecutive blocks",
                block_hash=h,
            )
        return author

    def describe(self) -> dict:
        d = super().describe()
        d.update(period_s=self.period_s)
        return d


def _check_poa_extra(extra: bytes, block_hash: bytes) -> None:
    if len(extra) != VANITY_BYTES + SEAL_BYTES:
        raise BadExtraData(f"extra_data is {len(extra)} bytes; PoA needs vanity(32)+seal(65)",
                           block_hash=block_hash)
    check_vanity(extra, POA_VANITY, block_hash)

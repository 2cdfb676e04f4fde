"""Proof of Identity (PoI): controller-certified miners, seal-bound identity, timestamp priority.

Header layout (details and rationale in ``src/poi_chain/HEADER_LAYOUT.md``)::

    extra_data = vanity (32 B) | certificate (poi_chain.certificate, <= 160 B) | seal (65 B)
    seal       = secp256k1 r|s|v (v in {0,1}, low s) over
                 keccak(RLP(header with the last 65 bytes of extra_data cut off))
    coinbase   = the sealing robot's address (must equal the recovered seal address)
    difficulty = max(1, 2**20 - (timestamp - parent.timestamp))

A block is valid only if the address *recovered* from the seal equals the address in the
certificate (and the coinbase), the certificate verifies under the genesis controller
address for this chain id, is unexpired at the block timestamp and is not revoked.  The
certificate alone is therefore worthless without the robot's private key; copying it (or the
whole extra data) into another header gives a seal that recovers to somebody else.

Timestamp priority (thesis Eq. 6.1 / 6.2, integer-division bug fixed)::

    o   = sum_{i=1..n} (n / i) * [author(block_{-i}) == miner]     # exact Fraction; i=1: parent
    o_f = alpha * o + (1 - alpha) * r,  r = 1 + H(seed, miner, parent) mod n   (r in [1, n])

The thesis code computes ``(1 / i) * n`` in Go *integer* arithmetic, so ``1/i`` is 0 for
every i > 1 and only the parent block counts; here the sum is exact.  A miner may seal on
``parent`` once ``now >= parent.ts + max(min_gap_s, ceil(o_f))`` and stamps the block with
``floor(now)``.  In the thesis the noise ``r`` is the miner's private choice, so a robot
that skips it stamps earlier and wins every "earlier timestamp" fork.  Here ``r`` is a public
function of the swarm-wide ``noise_seed`` (configuration, default empty), the author and the
parent, so validators enforce the whole slot
``timestamp >= parent.ts + max(min_gap_s, ceil(o_f))`` (rule ``timestamp_too_early``) and
reject blocks from the future (``timestamp > now + allowed_drift_s``).  The vanity is fixed
(``bad_vanity``) and equal-difficulty forks break on ``keccak(tag | parent | author)``, so
no free byte of a header steers fork choice.

Signer limit (Clique-style, adapted to a dynamically permissioned swarm): let ``N`` be the
number of distinct authors among the last ``n`` blocks whose timestamp is within
``active_window_s`` of the new block, plus the miner itself.  The miner must not have sealed
any of the last ``floor(N / 2)`` blocks, i.e. it seals at most one of every
``floor(N/2) + 1`` consecutive blocks.  Counting only *recently active* certified signers (not
a configured swarm size) keeps a radio partition live: a group of k robots is limited by
its own k, and robots that went silent drop out of ``N`` after ``active_window_s``.
"""
from __future__ import annotations

import math
from fractions import Fraction
from typing import Callable, Optional, Sequence

from eth_keys import keys

from ..crypto import SEAL_BYTES, VANITY_BYTES, address_of, det_int, seal_hash, sign_hash
from ..errors import (
    BadCertificate,
    BadExtraData,
    ExpiredCertificate,
    NoCertificate,
    RevokedCertificate,
    SignerLimit,
    TimestampTooEarly,
    WrongAuthor,
    WrongDifficulty,
)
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

__all__ = ["PoIEngine", "priority_offset", "thesis_code_offset", "OFFSET_RULES", "PRIORITY_BASE", "POI_VANITY"]

PRIORITY_BASE = 2**20
POI_VANITY = b"POI-SWARM/poi/v1".ljust(VANITY_BYTES, b"\x00")
MIN_EXTRA = VANITY_BYTES + 1 + SEAL_BYTES


def priority_offset(miner: bytes, recent_authors: Sequence[bytes], n: int) -> Fraction:
    """Thesis Eq. 6.1 with exact arithmetic: ``sum_{i=1..n} n/i [c_i == miner]``.

    ``recent_authors[0]`` is the parent's author (i = 1), ``recent_authors[1]`` the
    grandparent's (i = 2), ...
    """
    total = Fraction(0)
    for i, author in enumerate(recent_authors[:n], start=1):
        if author == miner:
            total += Fraction(n, i)
    return total


#: how the slot is computed: "exact" (the thesis text's Eq. 6.1 / 6.2, exact sum, slot rounded
#: up) or "thesis_code" (its Go code, ``calculateTime``: ``(1 / i) * n`` in integer arithmetic,
#: so only the parent counts (o = n if the miner sealed it, else 0); noise r in [0, n - 1];
#: the slot truncated, at least ``min_gap_s``). The code's slots are much shorter: a robot
#: that did not seal the parent may seal 1 s after it, where the exact sum keeps a pair of
#: alternating sealers ~9 s apart.
OFFSET_RULES = ("exact", "thesis_code")


def thesis_code_offset(miner: bytes, recent_authors: Sequence[bytes], n: int) -> Fraction:
    """The thesis code's Eq. 6.1: ``sum (1 / i) * n`` in integers, i.e. n if the miner sealed
    the parent (i = 1), else 0."""
    return Fraction(n) if len(recent_authors) > 0 and recent_authors[0] == miner else Fraction(0)


def poi_difficulty(timestamp: int, parent_timestamp: int) -> int:
    return max(1, PRIORITY_BASE - (timestamp - parent_timestamp))


class PoIEngine(ConsensusEngine):
    name = "poi"

    def __init__(
        self,
        key: Optional[keys.PrivateKey] = None,
        certificate: Optional[bytes] = None,
        *,
        n: int = 10,
        alpha: Fraction = Fraction(4, 5),
        min_gap_s: int = 1,
        active_window_s: int = 60,
        allowed_drift_s: int = 1,
        max_block_age_s: Optional[int] = DEFAULT_MAX_BLOCK_AGE_S,
        noise_seed: bytes = b"",
        cert_verifier: Optional[Callable] = None,
        signer_limit: bool = True,
        offset_rule: str = "exact",
    ) -> None:
        super().__init__(allowed_drift_s=allowed_drift_s, max_block_age_s=max_block_age_s)
        if offset_rule not in OFFSET_RULES:
            raise ValueError(f"offset_rule must be one of {', '.join(OFFSET_RULES)}, got {offset_rule!r}")
        self.offset_rule = offset_rule
        if n < 1:
            raise ValueError("n must be >= 1")
        alpha = Fraction(alpha)
        if not 0 <= alpha <= 1:
            raise ValueError("alpha must be in [0, 1]")
        if min_gap_s < 1:
            raise ValueError("min_gap_s must be >= 1 (py-evm needs strictly increasing timestamps)")
        self.key = key
        self._miner = address_of(key) if key is not None else None
        self.certificate = bytes(certificate) if certificate is not None else None
        self.n = int(n)
        self.alpha = alpha
        self.min_gap_s = int(min_gap_s)
        self.active_window_s = int(active_window_s)
        self.noise_seed = bytes(noise_seed)
        if not isinstance(signer_limit, bool):
            raise ValueError(f"signer_limit must be a bool, got {signer_limit!r}")
        #: False switches the signer limit off (the collusion experiment measures both)
        self.signer_limit = signer_limit
        if cert_verifier is None:
            from ..certificate import verify_certificate as cert_verifier  # noqa: N813
        self._verify_cert = cert_verifier
        try:
            from ..certificate import CertificateExpired as _expired
        except ImportError:  # pragma: no cover - test doubles
            _expired = ()
        self._expired_cls = _expired
        self._seal_authors = SealAuthors.shared(_check_poi_extra)

    # -- identity ------------------------------------------------------------------------
    @property
    def miner(self) -> Optional[bytes]:
        return self._miner

    def set_certificate(self, certificate: Optional[bytes]) -> None:
        self.certificate = bytes(certificate) if certificate is not None else None

    # -- rules shared by miner and validator ---------------------------------------------
    def _authors_of(self, parent, view: ChainView) -> list:
        return [h.coinbase for h in view.recent_headers(parent, self.n)]

    def _offset_of(self, miner: bytes, recent_authors: Sequence[bytes]) -> Fraction:
        if self.offset_rule == "thesis_code":
            return thesis_code_offset(miner, recent_authors, self.n)
        return priority_offset(miner, recent_authors, self.n)

    def offset(self, miner: bytes, parent, view: ChainView) -> Fraction:
        return self._offset_of(miner, self._authors_of(parent, view))

    def _slot(self, value: Fraction) -> int:
        rounded = math.floor(value) if self.offset_rule == "thesis_code" else math.ceil(value)
        return max(self.min_gap_s, rounded)

    def min_gap(self, offset: Fraction) -> int:
        """The offset's part without noise (``alpha * o``), at least ``min_gap_s``."""
        return self._slot(self.alpha * offset)

    def noise(self, miner: bytes, parent_hash: bytes) -> int:
        """r in [1, n], deterministic in (swarm seed, miner, parent): checkable by everyone."""
        return 1 + det_int(b"poi-noise", self.noise_seed, miner, parent_hash) % self.n

    def target_gap(self, miner: bytes, offset: Fraction, parent_hash: bytes) -> int:
        r = self.noise(miner, parent_hash)
        if self.offset_rule == "thesis_code":
            r -= 1  # Go's rand.Int63n(n): [0, n - 1]
        return self._slot(self.alpha * offset + (1 - self.alpha) * r)

    def signer_limit_violation(self, miner: bytes, timestamp: int, recent) -> Optional[str]:
        if not self.signer_limit:
            return None
        active = {h.coinbase for h in recent if h.timestamp > timestamp - self.active_window_s}
        active.add(miner)
        k = len(active) // 2
        last_k = [h.coinbase for h in recent[:k]]
        if miner in last_k:
            pos = last_k.index(miner) + 1
            return (
                f"0x{miner.hex()} sealed block -{pos}; with {len(active)} active signers it may "
                f"seal one of every {k + 1} consecutive blocks"
            )
        return None

    # -- producing -----------------------------------------------------------------------
    def _own_cert_ok(self, view: ChainView, timestamp: int) -> bool:
        if self.certificate is None or self.key is None or view.controller is None:
            return False
        try:
            c = self._verify_cert(self.certificate, view.controller, view.chain_id, timestamp)
        except Exception:
            return False
        if c.robot_address != self._miner:
            return False
        rl = view.revocations
        return not (rl is not None and rl.is_revoked(c.robot_address, c.serial, at_s=timestamp))

    slot_is_exact = True  # prepare() refuses every second before the slot

    def earliest_time(self, parent, view: ChainView) -> Optional[int]:
        if self._miner is None:
            return None
        o = self.offset(self._miner, parent, view)
        return parent.timestamp + self.target_gap(self._miner, o, parent.hash)

    def prepare(self, parent, now_s, view: ChainView) -> Optional[HeaderTemplate]:
        if self._miner is None or self.certificate is None:
            return None
        ts = floor_s(now_s)
        recent = view.recent_headers(parent, self.n)
        o = self._offset_of(self._miner, [h.coinbase for h in recent])
        if ts < parent.timestamp + self.target_gap(self._miner, o, parent.hash):
            return None
        if self.signer_limit_violation(self._miner, ts, recent) is not None:
            return None
        if not self._own_cert_ok(view, ts):
            return None
        return HeaderTemplate(
            timestamp=ts,
            difficulty=poi_difficulty(ts, parent.timestamp),
            coinbase=self._miner,
            extra_data=POI_VANITY + self.certificate + b"\x00" * SEAL_BYTES,
        )

    def seal(self, header, budget: Optional[int] = None):
        if self.key is None:
            raise RuntimeError("validate-only engine cannot seal")
        extra = header.extra_data
        if len(extra) < MIN_EXTRA:
            raise ValueError("header was not prepared by this engine")
        signature = sign_hash(self.key, seal_hash(header))
        return header.copy(extra_data=extra[:-SEAL_BYTES] + signature)

    # -- validating ----------------------------------------------------------------------
    def verify_seal(self, header) -> bytes:
        return self._seal_authors.recover(header, _check_poi_extra)

    def _check_identity(self, header, view: ChainView) -> bytes:
        """Seal, certificate (controller, chain id, expiry at the block's timestamp), author
        and revocation: everything that needs no parent.  Returns the author."""
        h = header.hash
        author = self.verify_seal(header)
        if view.controller is None:
            raise BadCertificate("genesis names no PoI controller", block_hash=h)
        cert_bytes = header.extra_data[VANITY_BYTES:-SEAL_BYTES]
        try:
            cert = self._verify_cert(cert_bytes, view.controller, view.chain_id, header.timestamp)
        except Exception as exc:  # CertificateError and subclasses
            reason = type(exc).__name__
            if (self._expired_cls and isinstance(exc, self._expired_cls)) or "Expired" in reason:
                raise ExpiredCertificate(f"{reason}: {exc}", block_hash=h) from None
            raise BadCertificate(f"{reason}: {exc}", block_hash=h) from None
        if cert.robot_address != author:
            raise WrongAuthor(
                f"block sealed by 0x{author.hex()} but certificate is for 0x{cert.robot_address.hex()}",
                field="extra_data",
                block_hash=h,
            )
        if header.coinbase != author:
            raise WrongAuthor(
                f"coinbase 0x{header.coinbase.hex()} is not the sealer 0x{author.hex()}", block_hash=h
            )
        rl = view.revocations
        if rl is not None and rl.is_revoked(cert.robot_address, cert.serial, at_s=header.timestamp):
            raise RevokedCertificate(
                f"certificate serial {cert.serial} of 0x{author.hex()} is revoked from "
                f"{rl.revoked_from(cert.robot_address, cert.serial)} s (list v{rl.version}); "
                f"block stamped {header.timestamp}",
                block_hash=h,
            )
        return author

    def check_header_standalone(self, header, view: ChainView, now_s) -> bytes:
        """A PoI header authenticates itself (seal + certificate); run before a block whose
        parent is unknown is kept, so only a certified robot can fill the orphan pool."""
        self.check_not_future(header, now_s)
        if not 1 <= header.difficulty < PRIORITY_BASE:
            raise WrongDifficulty(
                f"difficulty {header.difficulty} outside the PoI priority range [1, {PRIORITY_BASE})",
                block_hash=header.hash,
            )
        return self._check_identity(header, view)

    def verify(self, header, parent, view: ChainView, now_s) -> bytes:
        h = header.hash
        self.check_not_future(header, now_s)
        expected = poi_difficulty(header.timestamp, parent.timestamp)
        if header.difficulty != expected:
            raise WrongDifficulty(
                f"difficulty {header.difficulty}, PoI priority encoding needs {expected}", block_hash=h
            )
        author = self._check_identity(header, view)
        recent = view.recent_headers(parent, self.n)
        o = self._offset_of(author, [x.coinbase for x in recent])
        # The whole Eq. 6.2 slot, noise included: r follows from (swarm seed, author, parent),
        # none of which the author can pick, so stamping earlier than the slot (and winning
        # "earlier timestamp" forks for it) is refused, not just trusted away.
        lower = parent.timestamp + self.target_gap(author, o, parent.hash)
        if header.timestamp < lower:
            raise TimestampTooEarly(
                f"timestamp {header.timestamp} < parent {parent.timestamp} + "
                f"the {self.offset_rule} slot of o={o}, r={self.noise(author, parent.hash)} = {lower}",
                block_hash=h,
            )
        why = self.signer_limit_violation(author, header.timestamp, recent)
        if why is not None:
            raise SignerLimit(why, block_hash=h)
        return author

    def tie_break(self, header) -> bytes:
        return author_tie_break(header)

    def violates_revocations(self, header, revocations) -> bool:
        """True if ``header`` (validated earlier) was sealed under a certificate that
        ``revocations`` revokes from a time at or before its timestamp."""
        from ..certificate import CertificateMalformed, decode_certificate

        try:
            _v, _chain, robot, serial, _expiry, _sig = decode_certificate(
                header.extra_data[VANITY_BYTES:-SEAL_BYTES])
        except CertificateMalformed:
            return False  # not a PoI header: nothing this list can say about it
        return revocations.is_revoked(robot, serial, at_s=header.timestamp)

    def describe(self) -> dict:
        d = super().describe()
        d.update(
            n=self.n,
            alpha=str(self.alpha),
            min_gap_s=self.min_gap_s,
            active_window_s=self.active_window_s,
            priority_base=PRIORITY_BASE,
            offset_rule=self.offset_rule,
        )
        return d


def _check_poi_extra(extra: bytes, block_hash: bytes) -> None:
    if len(extra) < MIN_EXTRA:
        if len(extra) == MIN_EXTRA - 1:
            raise NoCertificate("extra_data holds vanity and seal but no certificate", block_hash=block_hash)
        raise BadExtraData(f"extra_data is {len(extra)} bytes; PoI needs vanity(32)+certificate+seal(65)",
                           block_hash=block_hash)
    check_vanity(extra, POI_VANITY, block_hash)

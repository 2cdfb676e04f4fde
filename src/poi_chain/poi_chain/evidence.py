"""Equivocation evidence: two headers sealed by one signer at one height.

A robot that rejects a second block by the same authenticated signer at the same height
(rule ``equivocation``) keeps both headers as an :class:`EquivocationEvidence` and hands it to
the swarm controller, which checks it with :func:`verify_poi_equivocation` (no chain needed:
the two seals and certificates prove it) and can revoke the signer.

The evidence travels as the two raw header RLPs.  Those bytes come from a topic, so they are
bounded in size and checked to be one flat RLP list of byte strings (a header's shape) by an
iterative scan before pyrlp decodes them: nesting cannot recurse.
"""
from __future__ import annotations

from dataclasses import dataclass

import rlp
from eth.vm.forks.london.blocks import LondonBlockHeader
from rlp.codec import consume_length_prefix

from .crypto import SEAL_BYTES, VANITY_BYTES, recover_address, seal_hash
from .errors import ChainError

__all__ = [
    "EquivocationEvidence",
    "EquivocationProof",
    "InvalidEvidence",
    "MAX_EVIDENCE_HEADER_BYTES",
    "decode_evidence_header",
    "verify_poi_equivocation",
]

#: a PoI header is ~540 B of London fields + 32 + certificate (<= 160) + 65 of extra data
MAX_EVIDENCE_HEADER_BYTES = 2048


class InvalidEvidence(ChainError):
    """Equivocation evidence that does not prove anything; ``reason`` says which check failed."""

    def __init__(self, reason: str, detail: str = "") -> None:
        self.reason = reason
        super().__init__(f"invalid equivocation evidence [reason={reason}]: {detail}")


@dataclass(frozen=True)
class EquivocationEvidence:
    """Kept by a chain: the first block of ``signer`` at ``number`` and the second one."""

    signer: bytes
    number: int
    header_a: bytes  # RLP of the header stored first
    header_b: bytes  # RLP of the rejected header


@dataclass(frozen=True)
class EquivocationProof:
    """What :func:`verify_poi_equivocation` established."""

    signer: bytes
    number: int
    serials: tuple
    block_hashes: tuple


def _check_flat_list(raw: bytes, what: str) -> None:
    """``raw`` is exactly one RLP list whose items are all byte strings (no nesting)."""
    try:
        _prefix, typ, length, pos = consume_length_prefix(raw, 0)
    except Exception as exc:
        raise InvalidEvidence("malformed_header", f"{what}: {type(exc).__name__}") from None
    if typ is not list or pos + length != len(raw):
        raise InvalidEvidence("malformed_header", f"{what}: not one RLP list")
    while pos < len(raw):
        try:
            _prefix, typ, length, pos = consume_length_prefix(raw, pos)
        except Exception as exc:
            raise InvalidEvidence("malformed_header", f"{what}: {type(exc).__name__}") from None
        if typ is not bytes:
            raise InvalidEvidence("malformed_header", f"{what}: a header field is a list")
        pos += length
    if pos != len(raw):
        raise InvalidEvidence("malformed_header", f"{what}: truncated field")


def decode_evidence_header(raw, what: str = "header"):
    """Bounded, shape-checked, strict decode of a London header."""
    if not isinstance(raw, (bytes, bytearray, memoryview)):
        raise InvalidEvidence("malformed_header", f"{what} must be bytes")
    raw = bytes(raw)
    if not raw or len(raw) > MAX_EVIDENCE_HEADER_BYTES:
        raise InvalidEvidence("malformed_header", f"{what} is {len(raw)} bytes (1..{MAX_EVIDENCE_HEADER_BYTES})")
    _check_flat_list(raw, what)
    try:
        return rlp.decode(raw, sedes=LondonBlockHeader, strict=True)
    except Exception as exc:
        raise InvalidEvidence("malformed_header", f"{what}: {type(exc).__name__}: {exc}") from None


def _certified_signer(header, controller: bytes, chain_id: int, what: str):
    from .certificate import verify_certificate

    extra = header.extra_data
    if len(extra) <= VANITY_BYTES + SEAL_BYTES:
        raise InvalidEvidence("no_certificate", f"{what}: extra_data holds no certificate")
    author = recover_address(seal_hash(header), extra[-SEAL_BYTES:])
    if author is None:
        raise InvalidEvidence("bad_seal", f"{what}: seal does not recover")
    try:
        # at the block's own timestamp: an expired certificate was valid when it sealed
        cert = verify_certificate(extra[VANITY_BYTES:-SEAL_BYTES], controller, chain_id, header.timestamp)
    except Exception as exc:
        raise InvalidEvidence("bad_certificate", f"{what}: {type(exc).__name__}: {exc}") from None
    if cert.robot_address != author:
        raise InvalidEvidence("wrong_author", f"{what}: sealed by 0x{author.hex()}, certificate names "
                                              f"0x{cert.robot_address.hex()}")
    return author, cert


def verify_poi_equivocation(header_a, header_b, controller: bytes, chain_id: int) -> EquivocationProof:
    """Both headers are sealed by the same robot certified by ``controller`` for
    ``chain_id``, at the same height, and differ.  Raises :class:`InvalidEvidence`."""
    a = decode_evidence_header(header_a, "header_a")
    b = decode_evidence_header(header_b, "header_b")
    if a.block_number != b.block_number:
        raise InvalidEvidence("different_heights", f"#{a.block_number} != #{b.block_number}")
    if a.hash == b.hash:
        raise InvalidEvidence("same_block", "the two headers are the same block")
    signer_a, cert_a = _certified_signer(a, controller, chain_id, "header_a")
    signer_b, cert_b = _certified_signer(b, controller, chain_id, "header_b")
    if signer_a != signer_b:
        raise InvalidEvidence("different_signers", f"0x{signer_a.hex()} != 0x{signer_b.hex()}")
    return EquivocationProof(
        signer=signer_a,
        number=a.block_number,
        serials=(cert_a.serial, cert_b.serial),
        block_hashes=(a.hash, b.hash),
    )

"""Proof-of-Identity certificates issued by the swarm controller.

A certificate says: *the controller with address ``issuer`` vouches that the robot key with
address ``robot_address`` may seal blocks on chain ``chain_id`` until ``expiry_s``*.

It fixes the hole of the thesis prototype, whose controller signed a static
SHA-256(coinbase) for anyone who asked: that credential was not bound to a key the miner had
to prove possession of, so anyone who saw one block could seal as that miner.  Here the
certificate only names a robot *address*; it is worth nothing without the matching private
key.  The chain engine MUST therefore also check, for every block, that the address
*recovered* from the block seal equals ``Certificate.robot_address`` (and that the
certificate is not revoked, see :mod:`poi_chain.revocation`).

Wire format (fixed, compact, canonical RLP, at most :data:`MAX_CERTIFICATE_BYTES` bytes)::

    certificate = RLP([
        version,        # int, == 1
        domain,         # bytes, == b"POI-SWARM/certificate/v1"
        chain_id,       # int, 0 <= chain_id < 2**64
        robot_address,  # 20 bytes
        serial,         # int, 1 <= serial < 2**64 (per controller, monotonic)
        expiry_s,       # int, 0 <= expiry_s < 2**64 (controller clock, sim seconds in runs)
        signature,      # 65 bytes r|s|v, v in {0, 1}, low-s (s <= n/2)
    ])

    signing digest = keccak256(RLP([domain, version, chain_id, robot_address, serial, expiry_s]))

The domain tag is the first element of the signed payload, so a certificate signature can
never be confused with the controller's revocation-list signature (``POI-SWARM/revocations/v2``)
or with a robot's enrollment signature (``POI-SWARM/enroll/v2``).  Signatures are RFC 6979
deterministic ECDSA (eth-keys on coincurve), so issuing the same fields twice gives the same
bytes.  Decoding is strict: integers must be minimal, byte strings of the exact length, no
trailing bytes, and the input must re-encode to itself, so each certificate has exactly one
valid encoding.

A certificate is valid while ``now_s < expiry_s``.

Usage::

    cert = issue_certificate(controller_key, robot_addr, serial=1, expiry_s=3600, chain_id=7)
    c = verify_certificate(cert, controller_addr, chain_id=7, now_s=12)   # -> Certificate
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import rlp
from eth_keys import keys
from eth_keys.exceptions import BadSignature, ValidationError
from eth_utils import keccak
from rlp.sedes import Binary, List, big_endian_int

from .errors import MalformedPayload
from .wire import BYTES, Fields, check_shape

__all__ = [
    "CERTIFICATE_DOMAIN",
    "CERTIFICATE_VERSION",
    "MAX_CERTIFICATE_BYTES",
    "Certificate",
    "CertificateError",
    "CertificateMalformed",
    "CertificateBadSignature",
    "CertificateExpired",
    "CertificateWrongChain",
    "issue_certificate",
    "verify_certificate",
    "decode_certificate",
    "certificate_signing_digest",
    "recover_signer",
]

CERTIFICATE_DOMAIN = b"POI-SWARM/certificate/v1"
CERTIFICATE_VERSION = 1
#: Upper bound of an encoded certificate (the largest possible one is 143 bytes).
MAX_CERTIFICATE_BYTES = 160

UINT64_LIMIT = 2**64
SECP256K1_N = 0xFFFFFFFFFFFFFFFFFFFFFFFFFFFFFFFEBAAEDCE6AF48A03BBFD25E8CD0364141
_HALF_N = SECP256K1_N // 2

_CERT_SEDES = List(
    [
        big_endian_int,  # version
        Binary.fixed_length(len(CERTIFICATE_DOMAIN)),  # domain
        big_endian_int,  # chain_id
        Binary.fixed_length(20),  # robot_address
        big_endian_int,  # serial
        big_endian_int,  # expiry_s
        Binary.fixed_length(65),  # signature
    ],
    strict=True,
)
#: the same seven fields, for the shape guard that runs before rlp decodes anything
CERTIFICATE_SHAPE = Fields("certificate", *([BYTES] * 7))


class CertificateError(Exception):
    """Base class of every certificate rejection; ``reason`` is a short machine-readable tag."""

    reason = "certificate invalid"


class CertificateMalformed(CertificateError):
    reason = "malformed certificate"


class CertificateBadSignature(CertificateError):
    reason = "bad certificate signature"


class CertificateExpired(CertificateError):
    reason = "certificate expired"


class CertificateWrongChain(CertificateError):
    reason = "certificate for another chain"


@dataclass(frozen=True)
class Certificate:
    """A verified certificate (only :func:`verify_certificate` should build these)."""

    robot_address: bytes
    serial: int
    expiry_s: int
    chain_id: int
    issuer: bytes


def _check_uint64(name: str, value: int, minimum: int = 0) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise TypeError(f"{name} must be an int, got {type(value).__name__}")
    if not minimum <= value < UINT64_LIMIT:
        raise ValueError(f"{name} must be in [{minimum}, 2**64), got {value}")


def _check_address(name: str, value: bytes) -> None:
    if not isinstance(value, (bytes, bytearray)) or len(value) != 20:
        raise ValueError(f"{name} must be 20 bytes")


def certificate_signing_digest(
    robot_address: bytes, serial: int, expiry_s: int, chain_id: int
) -> bytes:
    """keccak256 of the domain-separated RLP of the unsigned fields."""
    payload = rlp.encode(
        [CERTIFICATE_DOMAIN, CERTIFICATE_VERSION, chain_id, bytes(robot_address), serial, expiry_s]
    )
    return keccak(payload)


def issue_certificate(
    controller_key: keys.PrivateKey,
    robot_address: bytes,
    serial: int,
    expiry_s: int,
    chain_id: int,
) -> bytes:
    """Sign a certificate for ``robot_address``; returns its canonical encoding."""
    if not isinstance(controller_key, keys.PrivateKey):
        raise TypeError("controller_key must be an eth_keys PrivateKey")
    _check_address("robot_address", robot_address)
    _check_uint64("serial", serial, minimum=1)
    _check_uint64("expiry_s", expiry_s)
    _check_uint64("chain_id", chain_id)
    digest = certificate_signing_digest(robot_address, serial, expiry_s, chain_id)
    signature = controller_key.sign_msg_hash(digest).to_bytes()
    encoded = rlp.encode(
        [
            CERTIFICATE_VERSION,
            CERTIFICATE_DOMAIN,
            chain_id,
            bytes(robot_address),
            serial,
            expiry_s,
            signature,
        ]
    )
    assert len(encoded) <= MAX_CERTIFICATE_BYTES
    return encoded


def decode_certificate(cert: bytes) -> tuple[int, int, bytes, int, int, bytes]:
    """Strictly decode ``cert`` WITHOUT checking its signature.

    Returns ``(version, chain_id, robot_address, serial, expiry_s, signature)``; raises
    :class:`CertificateMalformed`.  Use :func:`verify_certificate` to trust a certificate.
    """
    if not isinstance(cert, (bytes, bytearray, memoryview)):
        raise CertificateMalformed("certificate must be bytes")
    cert = bytes(cert)
    if not cert:
        raise CertificateMalformed("empty certificate")
    if len(cert) > MAX_CERTIFICATE_BYTES:
        raise CertificateMalformed(
            f"certificate too long ({len(cert)} > {MAX_CERTIFICATE_BYTES} bytes)"
        )
    try:
        check_shape(cert, CERTIFICATE_SHAPE, what="certificate", max_bytes=MAX_CERTIFICATE_BYTES)
        fields = rlp.decode(cert, sedes=_CERT_SEDES, strict=True)
    except MalformedPayload as exc:
        raise CertificateMalformed(str(exc)) from None
    except (rlp.DecodingError, rlp.DeserializationError) as exc:
        raise CertificateMalformed(f"certificate is not valid RLP: {exc}") from None
    version, domain, chain_id, robot_address, serial, expiry_s, signature = fields
    if version != CERTIFICATE_VERSION:
        raise CertificateMalformed(f"unsupported certificate version {version}")
    if domain != CERTIFICATE_DOMAIN:
        raise CertificateMalformed("wrong certificate domain tag")
    for name, value, minimum in (
        ("chain_id", chain_id, 0),
        ("serial", serial, 1),
        ("expiry_s", expiry_s, 0),
    ):
        if not minimum <= value < UINT64_LIMIT:
            raise CertificateMalformed(f"certificate {name} out of range")
    if rlp.encode(fields) != cert:  # belt and braces: one encoding per certificate
        raise CertificateMalformed("non-canonical certificate encoding")
    return version, chain_id, robot_address, serial, expiry_s, signature


@lru_cache(maxsize=4096)
def _recover_signer(digest: bytes, signature: bytes) -> bytes | None:
    """Address recovered from a 65-byte r|s|v signature; None if it does not recover."""
    r = int.from_bytes(signature[0:32], "big")
    s = int.from_bytes(signature[32:64], "big")
    v = signature[64]
    if v not in (0, 1) or not 0 < r < SECP256K1_N or not 0 < s <= _HALF_N:
        return None
    try:
        sig = keys.Signature(vrs=(v, r, s))
        return sig.recover_public_key_from_msg_hash(digest).to_canonical_address()
    except (BadSignature, ValidationError, ValueError):
        return None


def recover_signer(digest: bytes, signature: bytes) -> bytes | None:
    """Public helper: canonical (20-byte) address that produced ``signature`` over ``digest``.

    Enforces v in {0, 1}, 0 < r < n and low s (0 < s <= n/2); returns None otherwise.
    Results are memoised (pure function), which makes re-verifying the same certificate in
    every block cheap.
    """
    if len(signature) != 65 or len(digest) != 32:
        return None
    return _recover_signer(bytes(digest), bytes(signature))


def verify_certificate(
    cert: bytes, controller_address: bytes, chain_id: int, now_s: int
) -> Certificate:
    """Verify ``cert`` against the controller's address, the chain id and the clock.

    Checks, in order: strict decoding (:class:`CertificateMalformed`), chain id
    (:class:`CertificateWrongChain`), the signature recovers ``controller_address``
    (:class:`CertificateBadSignature`), ``now_s < expiry_s`` (:class:`CertificateExpired`).
    Revocation is a separate check (:meth:`poi_chain.revocation.RevocationList.is_revoked`).
    """
    _check_address("controller_address", controller_address)
    if isinstance(cert, (bytes, bytearray, memoryview)) and isinstance(chain_id, int):
        verified = _verify_signed_memo(bytes(cert), bytes(controller_address), chain_id)
    else:
        verified = _verify_signed(cert, controller_address, chain_id)  # raises the typed error
    if now_s >= verified.expiry_s:
        raise CertificateExpired(f"certificate expired at {verified.expiry_s} (now {now_s})")
    return verified


# A robot checks the sealer's certificate in every block it imports, and in one process every
# robot imports the same blocks: memoised (a pure function of its arguments; no failure kept).
@lru_cache(maxsize=1024)
def _verify_signed_memo(cert: bytes, controller_address: bytes, chain_id: int) -> Certificate:
    return _verify_signed(cert, controller_address, chain_id)


def _verify_signed(cert, controller_address: bytes, chain_id: int) -> Certificate:
    """Every check of :func:`verify_certificate` but the clock."""
    _version, cert_chain, robot_address, serial, expiry_s, signature = decode_certificate(cert)
    if cert_chain != chain_id:
        raise CertificateWrongChain(
            f"certificate is for chain {cert_chain}, this chain is {chain_id}"
        )
    digest = certificate_signing_digest(robot_address, serial, expiry_s, cert_chain)
    issuer = recover_signer(digest, signature)
    if issuer is None:
        raise CertificateBadSignature("certificate signature does not recover")
    if issuer != bytes(controller_address):
        raise CertificateBadSignature(
            f"certificate signed by 0x{issuer.hex()}, not by the controller "
            f"0x{bytes(controller_address).hex()}"
        )
    return Certificate(
        robot_address=robot_address,
        serial=serial,
        expiry_s=expiry_s,
        chain_id=cert_chain,
        issuer=issuer,
    )

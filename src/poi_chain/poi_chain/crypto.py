"""Small secp256k1 / keccak helpers shared by the engines (coincurve backend via eth-keys)."""
from __future__ import annotations

from typing import Optional

import rlp
import sha3
from eth_keys import keys
from eth_keys.exceptions import BadSignature, ValidationError as KeysValidationError
from eth_utils import keccak

SEAL_BYTES = 65
VANITY_BYTES = 32
SECP256K1_N = 0xFFFFFFFFFFFFFFFFFFFFFFFFFFFFFFFEBAAEDCE6AF48A03BBFD25E8CD0364141
_HALF_N = SECP256K1_N // 2
ZERO_ADDRESS = b"\x00" * 20


def _require_coincurve() -> None:
    backend = type(keys.backend).__name__
    if "CoinCurve" not in backend:  # pragma: no cover - platform guard
        raise RuntimeError(
            f"eth-keys is using {backend}; install coincurve (pure-Python backend is 40-90x slower)"
        )


_require_coincurve()


def seal_hash(header, seal_len: int = SEAL_BYTES) -> bytes:
    """keccak(RLP(header with the last ``seal_len`` bytes of extra_data cut off)) (as Clique)."""
    extra = header.extra_data
    return keccak(rlp.encode(header.copy(extra_data=extra[: len(extra) - seal_len])))


def sign_hash(key: keys.PrivateKey, digest: bytes) -> bytes:
    """65-byte r|s|v (v in {0,1}) RFC 6979 deterministic, low-s signature."""
    return key.sign_msg_hash(digest).to_bytes()


def recover_address(digest: bytes, signature: bytes) -> Optional[bytes]:
    """Address that produced ``signature`` over ``digest``; None if malformed/high-s/unrecoverable."""
    if len(signature) != SEAL_BYTES or len(digest) != 32:
        return None
    r = int.from_bytes(signature[0:32], "big")
    s = int.from_bytes(signature[32:64], "big")
    v = signature[64]
    if v not in (0, 1) or not 0 < r < SECP256K1_N or not 0 < s <= _HALF_N:
        return None
    try:
        sig = keys.Signature(vrs=(v, r, s))
        return sig.recover_public_key_from_msg_hash(digest).to_canonical_address()
    except (BadSignature, KeysValidationError, ValueError):
        return None


def address_of(key: keys.PrivateKey) -> bytes:
    return key.public_key.to_canonical_address()


def det_int(*parts: bytes) -> int:
    """Deterministic 256-bit integer from the concatenated, length-prefixed parts."""
    material = b"".join(len(p).to_bytes(4, "big") + p for p in parts)
    return int.from_bytes(keccak(material), "big")


def keccak_bytes(data: bytes) -> bytes:
    """keccak-256 of ``bytes`` without eth_utils' argument dispatch (3 us a call instead of 23):
    gossip hashes every packet it hears, many times each in a dense swarm."""
    return sha3.keccak_256(data).digest()

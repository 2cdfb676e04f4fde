"""Keys of a simulated swarm, derived from a secret (never from the public run seed).

The run seed is printed in ``results.csv``; a key that followed from it would let anyone
holding the results sign as any robot or as the controller.  Every key therefore comes from
a 32-byte *secret* that never leaves the machine that ran the sweep (see
:mod:`experiment_manager.run.secret`: ``DIR/secret.key``, mode 0600)::

    key = HMAC-SHA256(secret, b"POI-SWARM/key/v1|" + purpose | seed | id | counter)

with the counter raised in the (negligible) case the result is not a valid secp256k1 scalar.
The same secret and seed give the same keys, so a run stays a pure function of its
configuration, seed and secret.
"""
from __future__ import annotations

import hashlib
import hmac

from eth_keys import keys

__all__ = ["SECRET_BYTES", "derive_key", "robot_key", "controller_key", "address_of"]

SECRET_BYTES = 32
_DOMAIN = b"POI-SWARM/key/v1"
_SECP256K1_N = 0xFFFFFFFFFFFFFFFFFFFFFFFFFFFFFFFEBAAEDCE6AF48A03BBFD25E8CD0364141


def _check_secret(secret: bytes) -> bytes:
    if not isinstance(secret, (bytes, bytearray)) or len(secret) != SECRET_BYTES:
        raise ValueError(f"the key secret must be {SECRET_BYTES} bytes")
    return bytes(secret)


def derive_key(secret: bytes, purpose: str, *parts) -> keys.PrivateKey:
    """The key for ``purpose`` (e.g. "robot") and ``parts`` (e.g. seed, robot id)."""
    secret = _check_secret(secret)
    label = b"|".join([_DOMAIN, purpose.encode()] + [str(p).encode() for p in parts])
    counter = 0
    while True:
        material = hmac.new(secret, label + b"|" + counter.to_bytes(4, "big"), hashlib.sha256).digest()
        if 0 < int.from_bytes(material, "big") < _SECP256K1_N:
            return keys.PrivateKey(material)
        counter += 1  # pragma: no cover - probability ~2**-128


def robot_key(secret: bytes, seed: int, robot_id: int) -> keys.PrivateKey:
    return derive_key(secret, "robot", int(seed), int(robot_id))


def controller_key(secret: bytes, seed: int) -> keys.PrivateKey:
    return derive_key(secret, "controller", int(seed))


def address_of(key: keys.PrivateKey) -> bytes:
    return key.public_key.to_canonical_address()

"""Enrollment requests, built the same way by the robot node, the CLI and the tests.

A robot proves possession of its key by signing the domain-separated enrollment message::

    digest = keccak256(RLP([b"POI-SWARM/enroll/v2", chain_id, robot_address (20 bytes),
                            timestamp, nonce (ASCII bytes), token_id (32 bytes or empty)]))
    signature = secp256k1_sign(robot_key, digest)        # 65 bytes r|s|v, RFC 6979

The controller *recovers* the address from the signature and compares it with the claimed
one.  The fields map one to one onto ``poi_interfaces/srv/Sign`` (request part).

An enrollment token never travels in clear: the ``enrollment_token`` field carries
``token_id:proof`` (hex), where ``token_id = sha256(b"POI-SWARM/enroll-token/v1\0" + token)``
names the token and ``proof = HMAC-SHA256(sha256(b"POI-SWARM/enroll-token-mac/v1\0" + token),
digest)`` shows that the sender knows the token *and* binds it to this robot address, chain,
time and nonce.  An eavesdropper who sees a request can neither reuse the token with its own
key (it cannot compute the proof for its own address) nor move the proof to another request
(the robot's signature covers the token id).
"""
from __future__ import annotations

import hashlib
import hmac
import re
from dataclasses import asdict, dataclass

import rlp
from eth_keys import keys
from eth_utils import keccak

__all__ = [
    "ENROLL_DOMAIN",
    "NONCE_PATTERN",
    "SignRequestData",
    "enrollment_digest",
    "token_id_of",
    "token_mac_key",
    "token_proof",
    "format_token_proof",
    "make_sign_request",
    "parse_address",
    "format_address",
]

ENROLL_DOMAIN = b"POI-SWARM/enroll/v2"
_TOKEN_ID_DOMAIN = b"POI-SWARM/enroll-token/v1\x00"
_TOKEN_MAC_DOMAIN = b"POI-SWARM/enroll-token-mac/v1\x00"
#: Nonces are 1-64 characters of [A-Za-z0-9._:-] (fits a ROS string, a YAML scalar, a log).
NONCE_PATTERN = re.compile(r"[A-Za-z0-9._:\-]{1,64}")
_ADDRESS_PATTERN = re.compile(r"0x[0-9a-fA-F]{40}")


def parse_address(text: str) -> bytes:
    """``"0x" + 40 hex digits`` (any case) -> 20 bytes; ValueError otherwise."""
    if not isinstance(text, str) or not _ADDRESS_PATTERN.fullmatch(text.strip()):
        raise ValueError(f"not a 0x-prefixed 20-byte hex address: {text!r}")
    return bytes.fromhex(text.strip()[2:])


def format_address(address: bytes) -> str:
    """20 bytes -> lower-case ``0x`` hex (the form used on the wire and in logs)."""
    if len(address) != 20:
        raise ValueError("address must be 20 bytes")
    return "0x" + bytes(address).hex()


def enrollment_digest(chain_id: int, robot_address: bytes, timestamp: int, nonce: str,
                      token_id: bytes = b"") -> bytes:
    """The 32-byte digest a robot signs to enroll (``token_id``: 32 bytes, or empty)."""
    if not NONCE_PATTERN.fullmatch(nonce):
        raise ValueError("nonce must be 1-64 characters of [A-Za-z0-9._:-]")
    if len(token_id) not in (0, 32):
        raise ValueError("token_id must be 32 bytes or empty")
    return keccak(
        rlp.encode([ENROLL_DOMAIN, chain_id, bytes(robot_address), timestamp, nonce.encode("ascii"),
                    bytes(token_id)])
    )


def token_id_of(token: str) -> bytes:
    """The public name of a token (what the controller stores and the request carries)."""
    return hashlib.sha256(_TOKEN_ID_DOMAIN + token.encode("utf-8")).digest()


def token_mac_key(token: str) -> bytes:
    """The key of the token proof; the controller stores it, the wire never carries it."""
    return hashlib.sha256(_TOKEN_MAC_DOMAIN + token.encode("utf-8")).digest()


def token_proof(mac_key: bytes, digest: bytes) -> bytes:
    return hmac.new(mac_key, digest, hashlib.sha256).digest()


def format_token_proof(token_id: bytes, proof: bytes) -> str:
    return f"{token_id.hex()}:{proof.hex()}"


@dataclass(frozen=True)
class SignRequestData:
    """The request fields of ``poi_interfaces/srv/Sign``."""

    robot_address: str
    chain_id: int
    timestamp: int
    nonce: str
    signature: bytes
    enrollment_token: str = ""

    def to_dict(self) -> dict:
        """Plain types, as ``ros2 service call`` expects them (``uint8[]`` = list of ints)."""
        d = asdict(self)
        d["signature"] = list(self.signature)
        return d

    def to_yaml(self) -> str:
        """One-line YAML flow mapping, safe inside double quotes on a shell command line."""
        import yaml

        return yaml.safe_dump(
            self.to_dict(), default_flow_style=True, sort_keys=False, width=1 << 20
        ).strip()


def make_sign_request(
    robot_key: keys.PrivateKey,
    chain_id: int,
    timestamp: int,
    nonce: str,
    token: str = "",
) -> SignRequestData:
    """Build and sign an enrollment request for ``robot_key``.

    ``timestamp`` is on the controller's clock (simulated seconds in runs); ``nonce`` must be
    fresh per request (robots draw it from their seeded generator, the CLI from the OS).
    """
    if not isinstance(robot_key, keys.PrivateKey):
        raise TypeError("robot_key must be an eth_keys PrivateKey")
    address = robot_key.public_key.to_canonical_address()
    tid = token_id_of(token) if token else b""
    digest = enrollment_digest(int(chain_id), address, int(timestamp), nonce, tid)
    signature = robot_key.sign_msg_hash(digest).to_bytes()
    wire_token = format_token_proof(tid, token_proof(token_mac_key(token), digest)) if token else ""
    return SignRequestData(
        robot_address=format_address(address),
        chain_id=int(chain_id),
        timestamp=int(timestamp),
        nonce=nonce,
        signature=signature,
        enrollment_token=wire_token,
    )

"""Authenticated enrollment: who may obtain a certificate, and why a request is refused.

A request (:class:`swarm_controller.request.SignRequestData`) is accepted only if, in order:

1. it is well formed (``malformed request``): 0x + 40-hex address, 65-byte signature,
   1-64 character nonce of ``[A-Za-z0-9._:-]``, 64-bit integers, token field empty or
   ``token_id:proof`` (64 + 64 lower-case hex digits, see :mod:`swarm_controller.request`);
2. it is for this chain (``wrong chain``);
3. its signature over ``keccak(RLP([b"POI-SWARM/enroll/v2", chain_id, address, timestamp,
   nonce, token_id]))`` recovers a key (``bad signature``) whose address equals the claimed
   address (``address mismatch``) — the robot proves it holds the key the certificate will
   name, and the token id is covered by that signature;
4. ``|timestamp - now| <= max_clock_skew_s`` on the controller's clock (``stale timestamp``);
   a controller whose simulated clock has not been set yet (restarted mid-run, no ``/clock``
   heard) cannot tell a robot ahead of it from itself behind the run, so it refuses a request
   stamped after its clock as ``clock not ready`` — retryable, and no state is kept;
5. the (address, nonce) pair was not used by an approved request (``replayed nonce``);
6. the robot is not revoked as a whole (``revoked robot``);
7. it carries a credential — unless the robot already holds a certificate it may keep (see
   ``holds_certificate``; the controller then answers with that certificate again): a token
   must exist (``unknown token``), have uses left (``token used``), when bound to an address
   be bound to this one (``token bound to another address``) and come with a proof computed
   from the token for *this* request (``bad token proof``): an eavesdropper who saw the
   request cannot use the token with its own key.  Without a token the robot must be on the
   allow-list (``not on allow-list``), unless open enrollment was explicitly configured.  A
   robot one of whose certificates was revoked is
   not re-admitted by the allow-list or open enrollment (``revoked certificate``): it needs a
   token bound to its address, an explicit decision of the operator.

Only an approved request burns its nonce (written to the replay cache): refused requests,
from unknown keys above all, leave no state behind, so they cannot grow the cache.

Every refusal is an :class:`EnrollmentError` subclass with a stable ``code`` (snake case)
and a message ``"<reason>: <detail>"``.

Tokens are stored hashed (the token id, and the key of the proof — never the token text) in
an append-only log ``<state_dir>/tokens.jsonl`` that the enroll CLI may append to while the
controller runs; the store re-reads the log on every lookup.  The nonce cache is
``<state_dir>/nonces.jsonl``.
"""
from __future__ import annotations

import fcntl
import hmac
import re
import secrets
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

from poi_chain.certificate import UINT64_LIMIT, recover_signer

from .request import (
    NONCE_PATTERN,
    SignRequestData,
    enrollment_digest,
    format_address,
    parse_address,
    token_id_of,
    token_mac_key,
    token_proof,
)
from .storage import append_jsonl, read_jsonl

__all__ = [
    "EnrollmentError",
    "MalformedRequest",
    "WrongChain",
    "BadSignature",
    "AddressMismatch",
    "StaleTimestamp",
    "ClockNotReady",
    "ReplayedNonce",
    "RevokedRobot",
    "UnknownToken",
    "TokenUsed",
    "TokenAddressMismatch",
    "NotOnAllowList",
    "BadTokenProof",
    "RevokedCertificateHolder",
    "EnrollmentPolicy",
    "Approval",
    "NonceCache",
    "TokenStore",
    "TokenInfo",
    "check_request",
    "REISSUE",
    "hash_token",
]

TOKENS_FILE = "tokens.jsonl"
NONCES_FILE = "nonces.jsonl"
_TOKEN_PATTERN = re.compile(r"[\x21-\x7e]{1,128}")
_TOKEN_PROOF_PATTERN = re.compile(r"([0-9a-f]{64}):([0-9a-f]{64})")


# ---- refusals ----------------------------------------------------------------------------

class EnrollmentError(Exception):
    code = "enrollment_refused"
    reason = "enrollment refused"

    def __init__(self, detail: str = "") -> None:
        self.detail = detail
        super().__init__(f"{self.reason}: {detail}" if detail else self.reason)


class MalformedRequest(EnrollmentError):
    code, reason = "malformed_request", "malformed request"


class WrongChain(EnrollmentError):
    code, reason = "wrong_chain", "wrong chain"


class BadSignature(EnrollmentError):
    code, reason = "bad_signature", "bad signature"


class AddressMismatch(EnrollmentError):
    code, reason = "address_mismatch", "address mismatch"


class StaleTimestamp(EnrollmentError):
    code, reason = "stale_timestamp", "stale timestamp"


class ClockNotReady(EnrollmentError):
    """Retryable: the controller has not heard the simulated clock since it started."""
    code, reason = "clock_not_ready", "clock not ready"


class ReplayedNonce(EnrollmentError):
    code, reason = "replayed_nonce", "replayed nonce"


class RevokedRobot(EnrollmentError):
    code, reason = "revoked_robot", "revoked robot"


class UnknownToken(EnrollmentError):
    code, reason = "unknown_token", "unknown token"


class TokenUsed(EnrollmentError):
    code, reason = "token_used", "token used"


class TokenAddressMismatch(EnrollmentError):
    code, reason = "token_address_mismatch", "token bound to another address"


class NotOnAllowList(EnrollmentError):
    code, reason = "not_on_allow_list", "not on allow-list"


class BadTokenProof(EnrollmentError):
    code, reason = "bad_token_proof", "bad token proof"


class RevokedCertificateHolder(EnrollmentError):
    code, reason = "revoked_certificate", "revoked certificate"


# ---- replay cache ------------------------------------------------------------------------

class NonceCache:
    """Persisted set of (robot address, nonce) pairs already used."""

    def __init__(self, state_dir: str | Path, *, fsync: bool = True) -> None:
        self.path = Path(state_dir) / NONCES_FILE
        self._fsync = fsync
        self._seen: set[tuple[bytes, str]] = set()
        for record in read_jsonl(self.path, repair=True):
            self._seen.add((parse_address(record["robot"]), str(record["nonce"])))

    def __contains__(self, key: tuple[bytes, str]) -> bool:
        return (bytes(key[0]), key[1]) in self._seen

    def __len__(self) -> int:
        return len(self._seen)

    def add(self, robot_address: bytes, nonce: str, timestamp: int) -> None:
        key = (bytes(robot_address), nonce)
        if key in self._seen:
            raise ReplayedNonce(f"nonce {nonce!r} already used by {format_address(robot_address)}")
        append_jsonl(
            self.path,
            {"robot": format_address(robot_address), "nonce": nonce, "timestamp": int(timestamp)},
            fsync=self._fsync,
        )
        self._seen.add(key)


# ---- enrollment tokens -------------------------------------------------------------------

def hash_token(token: str) -> str:
    """Hex token id (see :func:`swarm_controller.request.token_id_of`)."""
    return token_id_of(token).hex()


@dataclass(frozen=True)
class TokenInfo:
    token_id: str  # sha256 hex of the token; the token itself is never stored
    uses: int
    used: int
    address: bytes | None
    label: str
    #: key of the token proof (None for a token logged before proofs existed: unusable)
    mac_key: bytes | None = None

    @property
    def uses_left(self) -> int:
        return max(0, self.uses - self.used)


class TokenStore:
    """Hashed, N-use enrollment tokens in an append-only log, safe to share with the CLI."""

    def __init__(self, state_dir: str | Path, *, fsync: bool = True) -> None:
        self.path = Path(state_dir) / TOKENS_FILE
        self._lock_path = Path(state_dir) / (TOKENS_FILE + ".lock")
        self._fsync = fsync
        read_jsonl(self.path, repair=True)

    @contextmanager
    def _locked(self):
        fd = open(self._lock_path, "a+b")
        try:
            fcntl.flock(fd.fileno(), fcntl.LOCK_EX)
            yield
        finally:
            fcntl.flock(fd.fileno(), fcntl.LOCK_UN)
            fd.close()

    def tokens(self) -> dict[str, TokenInfo]:
        out: dict[str, TokenInfo] = {}
        for record in read_jsonl(self.path):
            tid = record.get("id")
            if record.get("type") == "token" and tid not in out:
                address = record.get("address")
                mac_key = record.get("mac_key")
                out[tid] = TokenInfo(
                    token_id=tid,
                    uses=int(record["uses"]),
                    used=0,
                    address=parse_address(address) if address else None,
                    label=str(record.get("label", "")),
                    mac_key=bytes.fromhex(mac_key) if mac_key else None,
                )
            elif record.get("type") == "use" and tid in out:
                info = out[tid]
                out[tid] = TokenInfo(info.token_id, info.uses, info.used + 1, info.address, info.label,
                                     info.mac_key)
        return out

    def issue(self, uses: int = 1, address: bytes | None = None, token: str | None = None,
              label: str = "", issued_at: int = 0) -> str:
        """Create a token with ``uses`` uses, optionally bound to ``address``; returns it."""
        if isinstance(uses, bool) or not isinstance(uses, int) or uses < 1:
            raise ValueError("uses must be a positive integer")
        if token is None:
            token = "poi-" + secrets.token_urlsafe(24)
        if not _TOKEN_PATTERN.fullmatch(token):
            raise ValueError("token must be 1-128 printable ASCII characters without spaces")
        if address is not None and len(address) != 20:
            raise ValueError("address must be 20 bytes")
        tid = hash_token(token)
        with self._locked():
            if tid in self.tokens():
                raise ValueError("token already exists")
            append_jsonl(
                self.path,
                {
                    "type": "token",
                    "id": tid,
                    "uses": uses,
                    "address": format_address(address) if address is not None else None,
                    "label": label,
                    "issued_at": int(issued_at),
                    "mac_key": token_mac_key(token).hex(),
                },
                fsync=self._fsync,
            )
        return token

    def check(self, token_id: str, robot_address: bytes) -> TokenInfo:
        """Raise the refusal the token (by hex id) would cause for ``robot_address``, else
        its info.  The proof is checked by :func:`check_request`."""
        info = self.tokens().get(token_id)
        if info is None:
            raise UnknownToken("the enrollment token was never issued by this controller")
        if info.uses_left <= 0:
            raise TokenUsed(f"the enrollment token has no uses left (used {info.used}/{info.uses})")
        if info.address is not None and info.address != bytes(robot_address):
            raise TokenAddressMismatch(
                f"the enrollment token is bound to {format_address(info.address)}"
            )
        return info

    def consume(self, token_id: str, robot_address: bytes, at: int = 0) -> TokenInfo:
        with self._locked():
            info = self.check(token_id, robot_address)
            append_jsonl(
                self.path,
                {"type": "use", "id": info.token_id, "robot": format_address(robot_address),
                 "at": int(at)},
                fsync=self._fsync,
            )
        return TokenInfo(info.token_id, info.uses, info.used + 1, info.address, info.label,
                         info.mac_key)


# ---- policy and the checks ---------------------------------------------------------------

@dataclass(frozen=True)
class EnrollmentPolicy:
    chain_id: int
    max_clock_skew_s: int = 30
    allow_list: frozenset = frozenset()
    open_enrollment: bool = False

    @staticmethod
    def parse_allow_list(addresses: Iterable) -> frozenset:
        out = set()
        for a in addresses:
            if isinstance(a, (bytes, bytearray)) and len(a) == 20:
                out.add(bytes(a))
            elif isinstance(a, str) and a.strip():
                out.add(parse_address(a))
            elif isinstance(a, str):
                continue  # ROS string arrays cannot be empty: [''] means none
            else:
                raise ValueError(f"bad allow-list entry {a!r}")
        return frozenset(out)


@dataclass(frozen=True)
class Approval:
    robot_address: bytes
    credential: str  # "token:<id prefix>", "allow-list", "open" or REISSUE
    token: str = ""  # hex token id to consume ("" without a token)


#: Approval.credential of a robot that already holds a certificate it may keep (check 7 skipped)
REISSUE = "reissue"


def _is_uint64(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and 0 <= value < UINT64_LIMIT


def parse_request(request: SignRequestData) -> tuple[bytes, bytes, bytes, bytes]:
    """Structural checks; returns ``(claimed_address, signature, token_id, token_proof)``
    (the last two empty without a token) or MalformedRequest."""
    try:
        claimed = parse_address(request.robot_address)
    except (ValueError, AttributeError):
        raise MalformedRequest(f"robot_address {getattr(request, 'robot_address', None)!r} "
                               "is not 0x + 40 hex digits") from None
    if not _is_uint64(request.chain_id):
        raise MalformedRequest("chain_id is not a 64-bit unsigned integer")
    if not _is_uint64(request.timestamp):
        raise MalformedRequest("timestamp is not a 64-bit unsigned integer")
    if not isinstance(request.nonce, str) or not NONCE_PATTERN.fullmatch(request.nonce):
        raise MalformedRequest("nonce must be 1-64 characters of [A-Za-z0-9._:-]")
    try:
        signature = bytes(request.signature)
    except (TypeError, ValueError):
        raise MalformedRequest("signature is not a byte array") from None
    if len(signature) != 65:
        raise MalformedRequest(f"signature must be 65 bytes (r|s|v), got {len(signature)}")
    token = request.enrollment_token
    if not isinstance(token, str):
        raise MalformedRequest("enrollment_token must be a string")
    if not token:
        return claimed, signature, b"", b""
    match = _TOKEN_PROOF_PATTERN.fullmatch(token)
    if match is None:
        raise MalformedRequest("enrollment_token must be empty or token_id:proof "
                               "(64 + 64 lower-case hex digits; the token itself is never sent)")
    return claimed, signature, bytes.fromhex(match.group(1)), bytes.fromhex(match.group(2))


def check_request(
    request: SignRequestData,
    now_s: int,
    policy: EnrollmentPolicy,
    nonces: NonceCache,
    tokens: TokenStore,
    is_robot_revoked,
    has_revoked_certificate=lambda address: False,
    clock_ready: bool = True,
    holds_certificate=lambda address: False,
) -> Approval:
    """Run checks 1-7 (see module docstring).  Burns the nonce only when the request is
    approved; does NOT consume the token (the controller does, right before issuing).
    ``clock_ready=False``: ``now_s`` is a clock that has not been set yet (see check 4).
    ``holds_certificate(address)``: True when the controller would answer with the robot's
    current certificate again (no new authority is granted, so no credential is needed)."""
    claimed, signature, token_id, proof = parse_request(request)
    if request.chain_id != policy.chain_id:
        raise WrongChain(f"request is for chain {request.chain_id}, controller serves {policy.chain_id}")
    digest = enrollment_digest(request.chain_id, claimed, request.timestamp, request.nonce, token_id)
    recovered = recover_signer(digest, signature)
    if recovered is None:
        raise BadSignature("the signature does not recover a public key (invalid r, s or v)")
    if recovered != claimed:
        raise AddressMismatch(
            f"signature is by {format_address(recovered)}, request claims {format_address(claimed)}"
        )
    skew = request.timestamp - int(now_s)
    if not clock_ready and skew > 0:
        raise ClockNotReady(
            f"timestamp {request.timestamp} is after the controller clock {int(now_s)}, which "
            "has not been set since the controller started; ask again")
    if abs(skew) > policy.max_clock_skew_s:
        raise StaleTimestamp(
            f"timestamp {request.timestamp} is {abs(skew)} s {'ahead of' if skew > 0 else 'behind'} "
            f"the controller clock {int(now_s)} (max skew {policy.max_clock_skew_s} s)"
        )
    if (claimed, request.nonce) in nonces:
        raise ReplayedNonce(f"nonce {request.nonce!r} was already used by {format_address(claimed)}")
    if is_robot_revoked(claimed):
        raise RevokedRobot(f"{format_address(claimed)} has been revoked by the controller")
    if holds_certificate(claimed):
        approval = Approval(claimed, REISSUE)
    else:
        approval = _credential(claimed, token_id, proof, digest, policy, tokens, has_revoked_certificate)
    nonces.add(claimed, request.nonce, request.timestamp)
    return approval


def _credential(claimed, token_id, proof, digest, policy, tokens, has_revoked_certificate) -> Approval:
    revoked_before = has_revoked_certificate(claimed)
    if token_id:
        info = tokens.check(token_id.hex(), claimed)
        if info.mac_key is None:
            raise UnknownToken("the enrollment token was logged before token proofs existed; "
                               "issue a new one")
        if not hmac.compare_digest(token_proof(info.mac_key, digest), proof):
            raise BadTokenProof("the proof was not computed from this token for this request")
        if revoked_before and info.address != claimed:
            raise RevokedCertificateHolder(
                f"a certificate of {format_address(claimed)} was revoked; re-enrollment needs a "
                "token bound to its address")
        return Approval(claimed, f"token:{info.token_id[:16]}", info.token_id)
    if revoked_before and (claimed in policy.allow_list or policy.open_enrollment):
        raise RevokedCertificateHolder(
            f"a certificate of {format_address(claimed)} was revoked; the allow-list does not "
            "re-admit it (issue a token bound to its address)")
    if claimed in policy.allow_list:
        return Approval(claimed, "allow-list")
    if policy.open_enrollment:
        return Approval(claimed, "open")
    raise NotOnAllowList(
        f"{format_address(claimed)} sent no enrollment token and is not on the allow-list "
        "(open enrollment is off)"
    )

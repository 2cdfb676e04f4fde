"""The swarm controller: the identity authority of one chain (pure Python, no rclpy).

It enrolls robots (see :mod:`swarm_controller.enrollment`), issues
:mod:`poi_chain.certificate` certificates with monotonic persisted serials and expiry
``now + validity_s``, revokes them, and publishes a signed
:class:`poi_chain.revocation.RevocationList`.

A robot that asks again while its newest certificate is unrevoked and has at least half its
validity left gets that certificate again (same serial, same bytes), not a new one: a
service answer lost on the way or a robot restarted mid-run then changes nothing on chain,
so a simulated run stays a pure function of its configuration and seed.

Everything durable lives in ``state_dir`` (mode 0700)::

    ledger.jsonl   issued certificates and revocations (append-only, fsync)
    tokens.jsonl   enrollment tokens (hashed) and their uses (append-only, fsync)
    nonces.jsonl   replay cache of (robot, nonce) pairs (append-only, fsync)

and the key in ``key_file`` (mode 0600, created on first start, reused afterwards).

Given the same state dir, key and sequence of ``(request, now)`` inputs, the outputs are the
same bytes: certificates and revocation lists are signed with RFC 6979 deterministic ECDSA
and nothing reads the wall clock ("now" is passed in: the node's clock, sim time in runs).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

from poi_chain.certificate import UINT64_LIMIT, Certificate, issue_certificate, verify_certificate
from poi_chain.revocation import ALL_SERIALS, RevocationList

from .enrollment import (
    REISSUE,
    EnrollmentError,
    EnrollmentPolicy,
    NonceCache,
    TokenStore,
    check_request,
)
from .keystore import load_or_create_key
from .ledger import IssuedCertificate, Ledger
from .request import SignRequestData, format_address
from .storage import ensure_private_dir

__all__ = ["SignResult", "RevokeResult", "EvidenceResult", "SwarmController"]


@dataclass(frozen=True)
class SignResult:
    """Outcome of :meth:`SwarmController.sign`; mirrors the response of ``srv/Sign``."""

    ok: bool
    error: str = ""
    certificate: bytes = b""
    controller_address: str = ""
    expiry: int = 0
    serial: int = 0
    code: str = ""  # machine-readable refusal code ("" when ok)


@dataclass(frozen=True)
class RevokeResult:
    """Outcome of :meth:`SwarmController.try_revoke`; mirrors the response of ``srv/Revoke``."""

    ok: bool
    error: str = ""
    version: int = 0
    revocation_list: bytes = b""
    changed: bool = False


@dataclass(frozen=True)
class EvidenceResult:
    """Outcome of :meth:`SwarmController.handle_equivocation`."""

    ok: bool
    error: str = ""
    reason: str = ""  # InvalidEvidence reason code ("" when ok)
    signer: bytes = b""
    number: int = 0
    version: int = 0
    revocation_list: bytes = b""
    changed: bool = False


class SwarmController:
    def __init__(
        self,
        state_dir: str | Path,
        key_file: str | Path,
        chain_id: int,
        validity_s: int = 3600,
        allow_list: Iterable = (),
        open_enrollment: bool = False,
        max_clock_skew_s: int = 30,
        *,
        key_seed: str | bytes | None = None,
        fsync: bool = True,
    ) -> None:
        if isinstance(chain_id, bool) or not isinstance(chain_id, int) or not 0 <= chain_id < UINT64_LIMIT:
            raise ValueError(f"chain_id must be a 64-bit unsigned integer, got {chain_id!r}")
        if isinstance(validity_s, bool) or not isinstance(validity_s, int) or validity_s <= 0:
            raise ValueError(f"validity_s must be a positive integer, got {validity_s!r}")
        if isinstance(max_clock_skew_s, bool) or not isinstance(max_clock_skew_s, int) or max_clock_skew_s < 0:
            raise ValueError(f"max_clock_skew_s must be a non-negative integer, got {max_clock_skew_s!r}")
        self.state_dir = ensure_private_dir(state_dir)
        self.key_file = Path(key_file)
        self._key, self.key_created = load_or_create_key(self.key_file, seed=key_seed or None)
        self.address: bytes = self._key.public_key.to_canonical_address()
        self.chain_id = chain_id
        self.validity_s = validity_s
        self.policy = EnrollmentPolicy(
            chain_id=chain_id,
            max_clock_skew_s=max_clock_skew_s,
            allow_list=EnrollmentPolicy.parse_allow_list(allow_list),
            open_enrollment=bool(open_enrollment),
        )
        self.ledger = Ledger(self.state_dir, self.address, chain_id, fsync=fsync)
        self.tokens = TokenStore(self.state_dir, fsync=fsync)
        self.nonces = NonceCache(self.state_dir, fsync=fsync)
        self._revocation_bytes: bytes | None = None

    # -- identity --------------------------------------------------------------------------
    def public_key(self) -> bytes:
        """64-byte uncompressed secp256k1 public key (no 0x04 prefix)."""
        return self._key.public_key.to_bytes()

    @property
    def address_hex(self) -> str:
        return format_address(self.address)

    # -- enrollment ------------------------------------------------------------------------
    def sign(self, request: SignRequestData, now_s: int, *, clock_ready: bool = True) -> SignResult:
        """Enroll: check ``request`` and issue a certificate, or explain the refusal.

        Never raises for a bad request: refusals come back as ``ok=False`` with ``error``
        ("<reason>: <detail>") and ``code``.  ``clock_ready=False`` when ``now_s`` comes from a
        simulated clock not set since start (a request stamped later is then ``clock_not_ready``).
        """
        now_s = int(now_s)
        try:
            approval = check_request(
                request, now_s, self.policy, self.nonces, self.tokens,
                self.ledger.revocations.is_robot_revoked,
                self.ledger.revocations.has_revocation_for,
                clock_ready=clock_ready,
                holds_certificate=lambda robot: self.keepable_certificate(robot, now_s) is not None,
            )
            if approval.credential == REISSUE:
                kept = self.keepable_certificate(approval.robot_address, now_s)
                return SignResult(ok=True, certificate=kept.certificate, controller_address=self.address_hex,
                                  expiry=kept.expiry, serial=kept.serial)
            expiry = now_s + self.validity_s
            if not 0 <= expiry < UINT64_LIMIT:
                raise EnrollmentError("expiry out of range")
            if approval.token:
                self.tokens.consume(approval.token, approval.robot_address, at=now_s)
            serial = self.ledger.next_serial_for(approval.robot_address)
            cert = issue_certificate(self._key, approval.robot_address, serial, expiry, self.chain_id)
            self.ledger.record_issue(
                serial=serial, robot_address=approval.robot_address, issued_at=now_s,
                expiry=expiry, credential=approval.credential, nonce=request.nonce,
                certificate=cert,
            )
        except EnrollmentError as exc:
            return SignResult(ok=False, error=str(exc), controller_address=self.address_hex,
                              code=exc.code)
        return SignResult(ok=True, certificate=cert, controller_address=self.address_hex,
                          expiry=expiry, serial=serial)

    def keepable_certificate(self, robot_address: bytes, now_s: int) -> IssuedCertificate | None:
        """The robot's newest certificate if it is unrevoked and at least half its validity is
        left (what a robot asking again gets back), else None (it needs a new one)."""
        issued = self.ledger.certificates_of(robot_address)
        if not issued:
            return None
        newest = issued[-1]
        if self.ledger.revocations.is_revoked(newest.robot_address, newest.serial):
            return None
        if 2 * (newest.expiry - int(now_s)) < self.validity_s:
            return None
        return newest

    def issue_token(self, uses: int = 1, address: bytes | str | None = None,
                    token: str | None = None, label: str = "", now_s: int = 0) -> str:
        """Create an enrollment token (stored hashed); returns the token text."""
        if isinstance(address, str):
            from .request import parse_address

            address = parse_address(address) if address else None
        return self.tokens.issue(uses=uses, address=address, token=token, label=label,
                                 issued_at=now_s)

    def verify(self, certificate: bytes, now_s: int) -> Certificate:
        """Verify a certificate of this controller, including revocation (raises)."""
        from poi_chain.certificate import CertificateError

        cert = verify_certificate(certificate, self.address, self.chain_id, now_s)
        if self.ledger.revocations.is_revoked(cert.robot_address, cert.serial):
            raise CertificateError(f"certificate {cert.serial} has been revoked")
        return cert

    @property
    def issued(self) -> dict[tuple, IssuedCertificate]:
        """Every certificate issued, keyed by (robot address, serial)."""
        return dict(self.ledger.issued)

    # -- revocation ------------------------------------------------------------------------
    @property
    def revocation_list(self) -> RevocationList:
        return self.ledger.revocations

    def revocation_list_bytes(self) -> bytes:
        """The current list, signed (cached; deterministic)."""
        if self._revocation_bytes is None:
            self._revocation_bytes = self.ledger.revocations.to_bytes(self._key, self.chain_id)
        return self._revocation_bytes

    def revoke(self, robot_address: bytes | str, serial: int | None = ALL_SERIALS,
               reason: str = "", now_s: int = 0) -> bytes:
        """Revoke certificate ``serial`` of the robot (``None``/0 = all of them).

        Returns the new signed revocation list.  The revocation takes effect on chain from
        ``now_s`` (the entry's ``effective_s``): blocks the certificate sealed before stay
        valid, so every robot agrees on the chain whenever it receives the list.  Revoking
        what is already revoked changes nothing (same version, same bytes).  Raises
        ValueError for a bad address or time, or a serial not issued to that robot.
        """
        if isinstance(now_s, bool) or not isinstance(now_s, int) or not 0 <= now_s < UINT64_LIMIT:
            raise ValueError(f"now_s must be a 64-bit unsigned integer, got {now_s!r}")
        if isinstance(robot_address, str):
            from .request import parse_address

            robot_address = parse_address(robot_address)
        robot_address = bytes(robot_address)
        if len(robot_address) != 20:
            raise ValueError("robot_address must be 20 bytes")
        serial = ALL_SERIALS if serial is None else int(serial)
        if serial != ALL_SERIALS:
            issued = self.ledger.issued.get((robot_address, serial))
            if issued is None or issued.robot_address != robot_address:
                raise ValueError(
                    f"certificate serial {serial} was not issued to {format_address(robot_address)}"
                )
        current = self.ledger.revocations
        already = (current.is_robot_revoked(robot_address) if serial == ALL_SERIALS
                   else current.is_revoked(robot_address, serial))
        if not already:
            self.ledger.record_revoke(robot_address=robot_address, serial=serial,
                                      reason=str(reason), at=int(now_s))
            self._revocation_bytes = None
        return self.revocation_list_bytes()

    def handle_equivocation(self, header_a: bytes, header_b: bytes, now_s: int) -> EvidenceResult:
        """Check equivocation evidence and revoke the signer (every serial) when it holds.

        Both headers must decode (bounded, shape-checked), be at one height, differ, and carry
        seals that recover the robot named by a certificate of this controller for this chain
        (valid at the block's own timestamp).  Never raises for bad evidence: it comes from a
        topic.  Revoking an already revoked robot changes nothing.
        """
        from poi_chain.evidence import InvalidEvidence, verify_poi_equivocation

        before = self.ledger.revocations.version
        try:
            proof = verify_poi_equivocation(header_a, header_b, self.address, self.chain_id)
        except InvalidEvidence as exc:
            return EvidenceResult(ok=False, error=str(exc), reason=exc.reason, version=before)
        reason = (f"equivocation at #{proof.number}: 0x{proof.block_hashes[0].hex()} and "
                  f"0x{proof.block_hashes[1].hex()}")
        data = self.revoke(proof.signer, ALL_SERIALS, reason=reason, now_s=int(now_s))
        version = self.ledger.revocations.version
        return EvidenceResult(ok=True, signer=proof.signer, number=proof.number, version=version,
                              revocation_list=data, changed=version != before)

    def try_revoke(self, robot_address, serial=ALL_SERIALS, reason: str = "",
                   now_s: int = 0) -> RevokeResult:
        """:meth:`revoke` that reports errors instead of raising (for the service)."""
        before = self.ledger.revocations.version
        try:
            data = self.revoke(robot_address, serial, reason, now_s)
        except ValueError as exc:
            return RevokeResult(ok=False, error=f"bad revocation request: {exc}",
                                version=before)
        version = self.ledger.revocations.version
        return RevokeResult(ok=True, version=version, revocation_list=data,
                            changed=version != before)

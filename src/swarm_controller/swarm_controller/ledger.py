"""Durable, append-only record of every certificate issued and every revocation.

``<state_dir>/ledger.jsonl`` holds one JSON object per line, each appended with fsync:

* ``{"type": "header", "format": 1, "controller": "0x..", "chain_id": N}`` — first line; a
  state dir is bound to one controller key and one chain (reusing it with another key or chain
  id is refused).
* ``{"type": "issue", "serial": S, "robot": "0x..", "issued_at": T, "expiry": E,
  "credential": "...", "nonce": "...", "certificate": "<hex>"}``
* ``{"type": "revoke", "robot": "0x..", "serial": S, "reason": "...", "at": T, "version": V}``
  (``serial`` 0 = every certificate of the robot; ``version`` = the revocation list version
  that this entry produced; ``at`` = the controller's clock, from which the revocation takes
  effect on chain: it is the entry's ``effective_s`` in the signed list).

Serials count per robot (a robot's first certificate is serial 1, its renewal 2, ...), so a
certificate does not depend on the order in which robots happened to enroll: a simulated run
stays a pure function of its seed, and ``(robot, serial)`` is what revocation lists name.
On start the ledger is replayed: a robot's next serial is 1 + its highest serial issued
(monotonic across restarts) and the :class:`poi_chain.revocation.RevocationList` is rebuilt by
applying the revocations in order, so it comes back with the same version and entries — and,
since signing is deterministic, the same signed bytes.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from poi_chain.certificate import CertificateMalformed, decode_certificate
from poi_chain.revocation import ALL_SERIALS, RevocationList

from .request import format_address, parse_address
from .storage import StorageError, append_jsonl, read_jsonl

__all__ = ["IssuedCertificate", "Ledger", "LEDGER_FILE"]

LEDGER_FILE = "ledger.jsonl"
LEDGER_FORMAT = 1


@dataclass(frozen=True)
class IssuedCertificate:
    serial: int
    robot_address: bytes
    issued_at: int
    expiry: int
    credential: str
    certificate: bytes


class Ledger:
    def __init__(self, state_dir: str | Path, controller_address: bytes, chain_id: int,
                 *, fsync: bool = True) -> None:
        self.path = Path(state_dir) / LEDGER_FILE
        self.controller_address = bytes(controller_address)
        self.chain_id = int(chain_id)
        self._fsync = fsync
        self.issued: dict[int, IssuedCertificate] = {}
        self.by_robot: dict[bytes, list[int]] = {}
        self.revocations = RevocationList()
        self.revocation_log: list[dict] = []
        self._load()

    # -- replay ----------------------------------------------------------------------------
    def _load(self) -> None:
        records = read_jsonl(self.path, repair=True)
        if not records:
            append_jsonl(
                self.path,
                {
                    "type": "header",
                    "format": LEDGER_FORMAT,
                    "controller": format_address(self.controller_address),
                    "chain_id": self.chain_id,
                },
                fsync=self._fsync,
            )
            return
        header = records[0]
        if header.get("type") != "header" or header.get("format") != LEDGER_FORMAT:
            raise StorageError(f"{self.path}: missing or unsupported ledger header")
        if header.get("controller") != format_address(self.controller_address):
            raise StorageError(
                f"{self.path}: state dir belongs to controller {header.get('controller')}, "
                f"not {format_address(self.controller_address)} (wrong key_file?)"
            )
        if header.get("chain_id") != self.chain_id:
            raise StorageError(
                f"{self.path}: state dir belongs to chain {header.get('chain_id')}, "
                f"not {self.chain_id}"
            )
        for number, record in enumerate(records[1:], start=2):
            try:
                kind = record["type"]
                if kind == "issue":
                    self._apply_issue(record)
                elif kind == "revoke":
                    self._apply_revoke(record)
                else:
                    raise ValueError(f"unknown record type {kind!r}")
            except (KeyError, ValueError, TypeError, CertificateMalformed) as exc:
                raise StorageError(f"{self.path}: record {number} invalid: {exc}") from None

    def _apply_issue(self, record: dict) -> IssuedCertificate:
        cert = bytes.fromhex(record["certificate"])
        _v, chain, robot, serial, expiry, _sig = decode_certificate(cert)
        entry = IssuedCertificate(
            serial=int(record["serial"]),
            robot_address=parse_address(record["robot"]),
            issued_at=int(record["issued_at"]),
            expiry=int(record["expiry"]),
            credential=str(record.get("credential", "")),
            certificate=cert,
        )
        if (chain, robot, serial, expiry) != (
            self.chain_id, entry.robot_address, entry.serial, entry.expiry
        ):
            raise ValueError("certificate bytes do not match the record")
        if entry.serial != self.next_serial_for(entry.robot_address):
            raise ValueError(f"serial {entry.serial} is not the robot's next serial "
                             f"{self.next_serial_for(entry.robot_address)}")
        self.issued[(entry.robot_address, entry.serial)] = entry
        self.by_robot.setdefault(entry.robot_address, []).append(entry.serial)
        return entry

    def _apply_revoke(self, record: dict) -> RevocationList:
        robot = parse_address(record["robot"])
        serial = int(record["serial"])
        new = self.revocations.revoke(robot, serial, effective_s=int(record["at"]))
        if int(record["version"]) != new.version:
            raise ValueError(
                f"revocation version {record['version']} out of sequence (expected {new.version})"
            )
        self.revocations = new
        self.revocation_log.append(dict(record))
        return new

    # -- queries ---------------------------------------------------------------------------
    def next_serial_for(self, robot_address: bytes) -> int:
        return 1 + max(self.by_robot.get(bytes(robot_address), [0]))

    def certificates_of(self, robot_address: bytes) -> list[IssuedCertificate]:
        robot = bytes(robot_address)
        return [self.issued[(robot, s)] for s in self.by_robot.get(robot, [])]

    # -- appends ---------------------------------------------------------------------------
    def record_issue(self, *, serial: int, robot_address: bytes, issued_at: int, expiry: int,
                     credential: str, nonce: str, certificate: bytes) -> IssuedCertificate:
        record = {
            "type": "issue",
            "serial": int(serial),
            "robot": format_address(robot_address),
            "issued_at": int(issued_at),
            "expiry": int(expiry),
            "credential": credential,
            "nonce": nonce,
            "certificate": bytes(certificate).hex(),
        }
        # validate against the in-memory state before it becomes durable
        entry = IssuedCertificate(int(serial), bytes(robot_address), int(issued_at), int(expiry),
                                  credential, bytes(certificate))
        if entry.serial != self.next_serial_for(entry.robot_address):
            raise ValueError(f"serial {serial} is not the robot's next serial "
                             f"{self.next_serial_for(entry.robot_address)}")
        append_jsonl(self.path, record, fsync=self._fsync)
        self.issued[(entry.robot_address, entry.serial)] = entry
        self.by_robot.setdefault(entry.robot_address, []).append(entry.serial)
        return entry

    def record_revoke(self, *, robot_address: bytes, serial: int, reason: str,
                      at: int) -> RevocationList:
        """Append a revocation and return the new list (version + 1).

        Callers should skip revocations the current list already covers
        (:meth:`RevocationList.is_revoked`) so versions only move on real changes.
        """
        if serial != ALL_SERIALS and (bytes(robot_address), serial) not in self.issued:
            raise ValueError(f"serial {serial} was never issued")
        new = self.revocations.revoke(robot_address, serial, effective_s=int(at))
        record = {
            "type": "revoke",
            "robot": format_address(robot_address),
            "serial": int(serial),
            "reason": reason,
            "at": int(at),
            "version": new.version,
        }
        append_jsonl(self.path, record, fsync=self._fsync)
        self.revocations = new
        self.revocation_log.append(record)
        return new

"""The swarm controller's signed certificate revocation list.

A :class:`RevocationList` is a version number and a sorted tuple of ``(robot_address,
serial, effective_s)`` entries.  ``serial == 0`` (:data:`ALL_SERIALS`) revokes *every*
certificate of that robot (certificate serials start at 1), which is how a robot is ejected
from the swarm.  Versions are monotonic: a node keeps the list with the highest version it
has verified (:meth:`RevocationList.newer_than`) and ignores older ones, so replaying an old
list cannot un-revoke anybody.

``effective_s`` is the controller's clock (simulated seconds in runs) when it revoked: a
revoked certificate may not seal a block whose timestamp is ``>= effective_s``; blocks it
sealed before stay valid.  A robot revoked as a whole is also out as a voter: a block
stamped ``>= effective_s`` may not carry its transactions (chain rule ``revoked_sender``).
The point is carried in the signed list, so every robot applies
a revocation from the same place whether it received the list before or after the blocks:
a robot that syncs late ends on the same head as one that had the blocks first
(:meth:`poi_chain.chain.RobotChain.apply_revocation_list` drops stored blocks the list
invalidates).

Wire format (canonical RLP, at most :data:`MAX_REVOCATION_BYTES` bytes)::

    revocation_list = RLP([
        domain,        # bytes, == b"POI-SWARM/revocations/v2"
        chain_id,      # int < 2**64
        version,       # int < 2**64
        entries,       # list of [robot_address (20 bytes), serial (int < 2**64),
                       #   effective_s (int < 2**64)], strictly ascending by
                       #   (address, serial), at most MAX_ENTRIES
        signature,     # 65 bytes r|s|v, v in {0, 1}, low-s, by the controller key
    ])

    signing digest = keccak256(RLP([domain, chain_id, version, entries]))

The domain tag separates these signatures from certificates (``POI-SWARM/certificate/v1``)
and enrollment requests (``POI-SWARM/enroll/v2``); the chain id binds a list to one chain.
Decoding is strict (minimal integers, exact lengths, sorted unique entries, re-encodes to
the same bytes).  Signing is RFC 6979 deterministic: the same list gives the same bytes.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Optional

import rlp
from eth_keys import keys
from eth_utils import keccak
from rlp.sedes import Binary, CountableList, List, big_endian_int

from .certificate import UINT64_LIMIT, recover_signer
from .errors import MalformedPayload
from .wire import BYTES, Fields, ListOf, check_shape

__all__ = [
    "ALL_SERIALS",
    "MAX_ENTRIES",
    "MAX_REVOCATION_BYTES",
    "REVOCATION_DOMAIN",
    "RevocationError",
    "RevocationList",
    "revocation_signing_digest",
]

REVOCATION_DOMAIN = b"POI-SWARM/revocations/v2"
#: Serial number meaning "every certificate of this robot".
ALL_SERIALS = 0
MAX_ENTRIES = 4096
#: Each entry is at most 41 bytes; plus header and signature.
MAX_REVOCATION_BYTES = MAX_ENTRIES * 41 + 256

_ENTRY_SEDES = List([Binary.fixed_length(20), big_endian_int, big_endian_int], strict=True)
_LIST_SEDES = List(
    [
        Binary.fixed_length(len(REVOCATION_DOMAIN)),
        big_endian_int,
        big_endian_int,
        CountableList(_ENTRY_SEDES, max_length=MAX_ENTRIES),
        Binary.fixed_length(65),
    ],
    strict=True,
)
#: the same structure for the shape guard that runs before rlp decodes anything
REVOCATION_SHAPE = Fields(
    "revocation list",
    BYTES,
    BYTES,
    BYTES,
    ListOf("revocation entries", Fields("revocation entry", BYTES, BYTES, BYTES), max_len=MAX_ENTRIES),
    BYTES,
)
#: 5 fields, the entries list, and 4 items per entry (the entry and its 3 fields)
MAX_REVOCATION_ITEMS = 6 + 4 * MAX_ENTRIES


class RevocationError(Exception):
    """A revocation list failed to decode or verify."""


def _uint64(value) -> bool:
    return not isinstance(value, bool) and isinstance(value, int) and 0 <= value < UINT64_LIMIT


def _normalise_entries(entries: Iterable) -> tuple[tuple[bytes, int, int], ...]:
    """Sorted ``(address, serial, effective_s)``; a 2-tuple means effective from genesis (0);
    the same (address, serial) twice keeps the earlier point."""
    out: dict[tuple[bytes, int], int] = {}
    for entry in entries:
        try:
            address, serial, *rest = entry
        except (TypeError, ValueError):
            raise ValueError(f"revocation entry must be (address, serial[, effective_s]), got {entry!r}") from None
        if len(rest) > 1:
            raise ValueError(f"revocation entry has {2 + len(rest)} fields, at most 3: {entry!r}")
        effective_s = rest[0] if rest else 0
        if not isinstance(address, (bytes, bytearray)) or len(address) != 20:
            raise ValueError("revocation entry address must be 20 bytes")
        if not _uint64(serial):
            raise ValueError(f"revocation entry serial out of range: {serial!r}")
        if not _uint64(effective_s):
            raise ValueError(f"revocation entry effective_s out of range: {effective_s!r}")
        key = (bytes(address), serial)
        out[key] = min(effective_s, out.get(key, effective_s))
    if len(out) > MAX_ENTRIES:
        raise ValueError(f"too many revocation entries ({len(out)} > {MAX_ENTRIES})")
    return tuple((a, s, e) for (a, s), e in sorted(out.items()))


def revocation_signing_digest(chain_id: int, version: int, entries) -> bytes:
    return keccak(
        rlp.encode([REVOCATION_DOMAIN, chain_id, version, [[a, s, e] for a, s, e in entries]])
    )


@dataclass(frozen=True)
class RevocationList:
    """An immutable revocation list. ``entries`` is normalised to a sorted, unique tuple of
    ``(address, serial, effective_s)``."""

    version: int = 0
    entries: tuple = ()
    _from: dict = field(default_factory=dict, init=False, repr=False, compare=False)
    _robots: frozenset = field(default=frozenset(), init=False, repr=False, compare=False)
    _ejects: bool = field(default=False, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if isinstance(self.version, bool) or not isinstance(self.version, int):
            raise TypeError("version must be an int")
        if not 0 <= self.version < UINT64_LIMIT:
            raise ValueError("version out of range")
        entries = _normalise_entries(self.entries)
        object.__setattr__(self, "entries", entries)
        object.__setattr__(self, "_from", {(a, s): e for a, s, e in entries})
        object.__setattr__(self, "_robots", frozenset(a for a, _s, _e in entries))
        object.__setattr__(self, "_ejects", any(s == ALL_SERIALS for _a, s, _e in entries))

    # -- queries -------------------------------------------------------------------------
    def revoked_from(self, robot_address: bytes, serial: int) -> Optional[int]:
        """First timestamp at which certificate ``serial`` may no longer seal (None: never)."""
        robot_address = bytes(robot_address)
        points = [p for p in (self._from.get((robot_address, ALL_SERIALS)),
                              self._from.get((robot_address, serial))) if p is not None]
        return min(points) if points else None

    def is_revoked(self, robot_address: bytes, serial: int, at_s: Optional[int] = None) -> bool:
        """True if certificate ``serial`` of ``robot_address`` (or all of them) is revoked;
        with ``at_s``: revoked for a block stamped ``at_s`` (``at_s >= effective_s``)."""
        point = self.revoked_from(robot_address, serial)
        return point is not None and (at_s is None or at_s >= point)

    def is_robot_revoked(self, robot_address: bytes) -> bool:
        """True if every certificate of the robot is revoked (serial 0 entry)."""
        return (bytes(robot_address), ALL_SERIALS) in self._from

    @property
    def ejects_anyone(self) -> bool:
        """True if some robot is revoked as a whole (so transaction senders need a look)."""
        return self._ejects

    def has_revocation_for(self, robot_address: bytes) -> bool:
        """True if any certificate of the robot (or all of them) was revoked."""
        return bytes(robot_address) in self._robots

    def newer_than(self, other: "RevocationList | None") -> bool:
        return other is None or self.version > other.version

    def __len__(self) -> int:
        return len(self.entries)

    # -- updates (return a new list with version + 1) ------------------------------------
    def with_entries(self, new_entries: Iterable) -> "RevocationList":
        return RevocationList(self.version + 1, tuple(self.entries) + tuple(new_entries))

    def revoke(self, robot_address: bytes, serial: int = ALL_SERIALS,
               effective_s: int = 0) -> "RevocationList":
        """Revoke from ``effective_s`` on (the controller's "now" when it revokes)."""
        return self.with_entries([(bytes(robot_address), serial, effective_s)])

    # -- wire format ---------------------------------------------------------------------
    def signing_digest(self, chain_id: int) -> bytes:
        return revocation_signing_digest(chain_id, self.version, self.entries)

    def to_bytes(self, controller_key: keys.PrivateKey, chain_id: int) -> bytes:
        if not isinstance(controller_key, keys.PrivateKey):
            raise TypeError("controller_key must be an eth_keys PrivateKey")
        if isinstance(chain_id, bool) or not isinstance(chain_id, int) or not 0 <= chain_id < UINT64_LIMIT:
            raise ValueError("chain_id out of range")
        signature = controller_key.sign_msg_hash(self.signing_digest(chain_id)).to_bytes()
        return rlp.encode(
            [
                REVOCATION_DOMAIN,
                chain_id,
                self.version,
                [[a, s, e] for a, s, e in self.entries],
                signature,
            ]
        )

    @classmethod
    def from_bytes(
        cls, data: bytes, controller_address: bytes, chain_id: int
    ) -> "RevocationList":
        """Decode and verify a signed list; raises :class:`RevocationError`."""
        if not isinstance(data, (bytes, bytearray, memoryview)):
            raise RevocationError("revocation list must be bytes")
        data = bytes(data)
        if len(data) > MAX_REVOCATION_BYTES:
            raise RevocationError(f"revocation list too long ({len(data)} bytes)")
        if len(controller_address) != 20:
            raise RevocationError("controller address must be 20 bytes")
        try:
            check_shape(data, REVOCATION_SHAPE, what="revocation list",
                        max_bytes=MAX_REVOCATION_BYTES, max_items=MAX_REVOCATION_ITEMS)
            fields = rlp.decode(data, sedes=_LIST_SEDES, strict=True)
        except MalformedPayload as exc:
            raise RevocationError(str(exc)) from None
        except (rlp.DecodingError, rlp.DeserializationError) as exc:
            raise RevocationError(f"revocation list is not valid RLP: {exc}") from None
        domain, list_chain, version, raw_entries, signature = fields
        if domain != REVOCATION_DOMAIN:
            raise RevocationError("wrong revocation list domain tag")
        if list_chain != chain_id:
            raise RevocationError(
                f"revocation list is for chain {list_chain}, this chain is {chain_id}"
            )
        if not 0 <= version < UINT64_LIMIT:
            raise RevocationError("revocation list version out of range")
        entries = tuple((a, s, e) for a, s, e in raw_entries)
        try:
            normalised = _normalise_entries(entries)
        except ValueError as exc:
            raise RevocationError(f"bad revocation entry: {exc}") from None
        if normalised != entries:
            raise RevocationError("revocation entries not strictly sorted")
        if rlp.encode(fields) != data:
            raise RevocationError("non-canonical revocation list encoding")
        signer = recover_signer(revocation_signing_digest(list_chain, version, entries), signature)
        if signer is None:
            raise RevocationError("revocation list signature does not recover")
        if signer != bytes(controller_address):
            raise RevocationError(
                f"revocation list signed by 0x{signer.hex()}, not by the controller"
            )
        return cls(version, entries)

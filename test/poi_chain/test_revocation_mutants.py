"""RevocationList's rules that mutation testing (tools/mutation.py) showed unchecked: the wire
format as documented (domain tag, size bound, entry bound, the shape guard's messages), the
entry and version checks with their messages, revocation from genesis, the per-robot index,
and the record being immutable, hashable and built only from version and entries.

Domain logic only: no ROS graph, real eth-keys signatures and real RLP.
"""
import dataclasses
import inspect

import pytest
import rlp
from eth_keys import keys
from eth_utils import keccak

from poi_chain.revocation import RevocationError, RevocationList

KEY = keys.PrivateKey(b"\x07" * 32)
CONTROLLER = KEY.public_key.to_canonical_address()
CHAIN = 4242
# the documented wire format, spelled out here so a change to the code's constants shows
DOMAIN = b"POI-SWARM/revocations/v2"
ENTRY_BOUND = 4096
BYTE_BOUND = ENTRY_BOUND * 41 + 256
U64_MAX = 2**64 - 1


def addr(i: int) -> bytes:
    return i.to_bytes(20, "big")


def _refused(data) -> str:
    with pytest.raises(RevocationError) as info:
        RevocationList.from_bytes(data, CONTROLLER, CHAIN)
    return str(info.value)


def test_a_list_built_by_hand_from_the_documented_format_verifies():
    """Domain tag, field order and signing digest are the documented ones; signing is
    deterministic, so the library's own bytes are the hand-built bytes."""
    entries = [[addr(3), 0, 17], [addr(5), 2, 0]]
    digest = keccak(rlp.encode([DOMAIN, CHAIN, 9, entries]))
    data = rlp.encode([DOMAIN, CHAIN, 9, entries, KEY.sign_msg_hash(digest).to_bytes()])
    got = RevocationList.from_bytes(data, CONTROLLER, CHAIN)
    assert got == RevocationList(9, [(addr(3), 0, 17), (addr(5), 2, 0)])
    assert got.signing_digest(CHAIN) == digest
    assert got.to_bytes(KEY, CHAIN) == data


def test_the_largest_list_round_trips_within_the_byte_bound():
    """4096 entries with the largest serial and time: accepted, signed, verified."""
    big = RevocationList(U64_MAX, [(addr(i), U64_MAX, U64_MAX) for i in range(ENTRY_BOUND)])
    assert len(big) == ENTRY_BOUND
    data = big.to_bytes(KEY, U64_MAX)
    assert len(data) <= BYTE_BOUND
    assert RevocationList.from_bytes(data, CONTROLLER, U64_MAX) == big


def test_the_byte_bound_is_checked_before_any_parsing():
    too_long = b"\x00" * (BYTE_BOUND + 1)
    assert _refused(too_long) == f"revocation list too long ({BYTE_BOUND + 1} bytes)"
    # at the bound the size is fine: the bytes are refused for their shape instead
    assert "too long" not in _refused(b"\x00" * BYTE_BOUND)


def test_more_entries_than_the_bound_are_refused_in_memory_and_on_the_wire():
    with pytest.raises(ValueError) as info:
        RevocationList(1, [(addr(i), 1) for i in range(ENTRY_BOUND + 1)])
    assert str(info.value) == f"too many revocation entries ({ENTRY_BOUND + 1} > {ENTRY_BOUND})"
    wire = rlp.encode([DOMAIN, CHAIN, 1, [[b"", b"", b""]] * (ENTRY_BOUND + 1), b"\x00" * 65])
    assert _refused(wire).endswith(f": revocation entries has more than {ENTRY_BOUND} items")


@pytest.mark.parametrize("fields, reason", [
    ([DOMAIN, CHAIN, 1, []], "revocation list has 4 items, expected 5"),
    ([DOMAIN, CHAIN, 1, [[addr(1), 1]], b"\x00" * 65], "revocation entry has 2 items, expected 3"),
])
def test_the_shape_guard_names_the_part_of_the_list_that_is_wrong(fields, reason):
    message = _refused(rlp.encode(fields))
    assert message.startswith("malformed revocation list at byte ") and message.endswith(": " + reason), message


@pytest.mark.parametrize("entry, message", [
    (5, "revocation entry must be (address, serial[, effective_s]), got 5"),
    ((addr(1),), "revocation entry must be (address, serial[, effective_s]), got"),
    ((addr(1), 1, 0, 9), "revocation entry has 4 fields, at most 3: "),
    ((addr(1)[:19], 1), "revocation entry address must be 20 bytes"),
    (("a" * 20, 1), "revocation entry address must be 20 bytes"),
    ((addr(1), -1), "revocation entry serial out of range: -1"),
    ((addr(1), 2**64), f"revocation entry serial out of range: {2**64}"),
    ((addr(1), True), "revocation entry serial out of range: True"),
    ((addr(1), "1"), "revocation entry serial out of range: '1'"),
    ((addr(1), 1, -1), "revocation entry effective_s out of range: -1"),
    ((addr(1), 1, 2**64), f"revocation entry effective_s out of range: {2**64}"),
])
def test_a_bad_entry_is_refused_naming_what_is_wrong(entry, message):
    with pytest.raises(ValueError) as info:
        RevocationList(1, [entry])
    assert str(info.value).startswith(message), str(info.value)


def test_the_largest_serial_and_time_are_accepted():
    rl = RevocationList(1, [(addr(1), U64_MAX, U64_MAX)])
    assert rl.revoked_from(addr(1), U64_MAX) == U64_MAX


@pytest.mark.parametrize("version, error, message", [
    (True, TypeError, "version must be an int"),
    (1.0, TypeError, "version must be an int"),
    ("1", TypeError, "version must be an int"),
    (-1, ValueError, "version out of range"),
    (2**64, ValueError, "version out of range"),
])
def test_a_bad_version_is_refused(version, error, message):
    with pytest.raises(error) as info:
        RevocationList(version)
    assert type(info.value) is error and str(info.value) == message


def test_the_largest_version_is_accepted():
    assert RevocationList(U64_MAX).version == U64_MAX


def test_an_entry_without_a_time_revokes_from_genesis():
    rl = RevocationList(1, [(addr(1), 2)])
    assert rl.entries == ((addr(1), 2, 0),)
    assert rl.revoked_from(addr(1), 2) == 0
    assert rl.is_revoked(addr(1), 2, at_s=0)


def test_the_per_robot_index_knows_every_revoked_robot():
    rl = RevocationList().revoke(addr(1), 3, effective_s=10).revoke(addr(2))
    assert rl.has_revocation_for(addr(1)) and rl.has_revocation_for(addr(2))
    assert not rl.has_revocation_for(addr(3))
    assert rl.ejects_anyone and rl.is_robot_revoked(addr(2)) and not rl.is_robot_revoked(addr(1))
    assert not RevocationList(1, [(addr(1), 3)]).ejects_anyone


def test_a_list_cannot_be_changed_after_it_is_verified():
    rl = RevocationList.from_bytes(RevocationList().revoke(addr(1)).to_bytes(KEY, CHAIN), CONTROLLER, CHAIN)
    with pytest.raises(dataclasses.FrozenInstanceError):
        rl.version = 0
    with pytest.raises(dataclasses.FrozenInstanceError):
        rl.entries = ()
    assert rl.version == 1 and rl.is_robot_revoked(addr(1))


def test_only_version_and_entries_are_given_the_indexes_are_derived():
    assert list(inspect.signature(RevocationList).parameters) == ["version", "entries"]
    for name in ("_from", "_robots", "_ejects"):
        with pytest.raises(TypeError):
            RevocationList(1, (), **{name: None})


def test_equal_lists_hash_alike_and_repr_shows_version_and_entries():
    a = RevocationList(2, [(addr(1), 0, 5)])
    b = RevocationList().revoke(addr(9)).with_entries([])  # another version 2 list
    same = RevocationList(2, [(addr(1), 0, 5)])
    assert a == same and hash(a) == hash(same) and len({a, same}) == 1
    assert a != b and {a: "x"}[same] == "x"
    assert repr(a) == f"RevocationList(version=2, entries=(({addr(1)!r}, 0, 5),))"

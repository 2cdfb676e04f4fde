"""The RLP shape guard's refusals word for word (the kind, the reason, the byte) and its
default budgets at their exact bounds: what a mutation of poi_chain/wire.py got past the
guard's security tests, which match a part of the reason."""
import dataclasses

import pytest
import rlp

from poi_chain import wire
from poi_chain.errors import MalformedPayload
from rlp_attacks import nested_lists

BIG = 2 * 1024 * 1024
HEADER = [b""] * 16


def refusal(check, payload, **kw):
    with pytest.raises(MalformedPayload) as info:
        check(payload, **kw)
    return info.value.what, info.value.reason, info.value.offset


@pytest.mark.parametrize("payload, reason", [
    (rlp.encode([HEADER, []]), "block has 2 items, expected 3"),
    (rlp.encode([HEADER, [], [], []]), "block has more than 3 items"),
    (rlp.encode([HEADER, [[b""] * 8], []]), "legacy transaction has 8 items, expected 9"),
    (rlp.encode([[b""] * 14, [], []]), "header has 14 items, expected at least 15"),
    (rlp.encode([[b""] * 17, [], []]), "header has more than 16 items"),
    (rlp.encode([HEADER, [], [HEADER] * 3]), "uncles has more than 2 items"),
    (rlp.encode([HEADER, [], []]) + b"\x00", "trailing bytes after the payload"),
    (rlp.encode([HEADER, [b"\x02"], []]), "payload has 0 items, expected 1"),
    (rlp.encode([HEADER, [b"\x02" + rlp.encode([b""] * 8 + [[[b"\x00" * 19, []]]] + [b""] * 3)], []]),
     "address is 19 bytes, expected 20"),
])
def test_a_block_refusal_names_the_part_and_the_count(payload, reason):
    what, got, _offset = refusal(wire.check_block, payload, max_bytes=BIG)
    assert (what, got) == ("block", reason)


def test_the_offset_is_the_first_byte_of_the_item_that_is_wrong():
    good = rlp.encode([HEADER, [], []])
    assert refusal(wire.check_block, good + b"\x00", max_bytes=BIG) == \
        ("block", "trailing bytes after the payload", len(good))
    # the header list is 17 bytes (prefix + 16 empty strings): the 17th item starts at byte 1 + 1 + 16
    assert refusal(wire.check_block, rlp.encode([[b""] * 17, [], []]), max_bytes=BIG) == \
        ("block", "header has more than 16 items", 18)


def test_a_typed_transaction_of_only_its_type_byte_holds_no_payload():
    assert refusal(wire.check_transaction, b"\x02", max_bytes=BIG) == \
        ("transaction", "payload has 0 items, expected 1", 1)


def test_the_default_item_budget_is_exactly_32768_items():
    shape = wire.ListOf("flat", wire.BYTES, max_len=10**6)
    fits = rlp.encode([b"a"] * (wire.DEFAULT_MAX_ITEMS - 1))   # the list itself is one item
    assert wire.check_shape(fits, shape, what="flat", max_bytes=BIG) == fits
    over = rlp.encode([b"a"] * wire.DEFAULT_MAX_ITEMS)
    what, reason, _ = refusal(wire.check_shape, over, shape=shape, what="flat", max_bytes=BIG)
    assert reason == "more than 32768 RLP items"
    assert wire.DEFAULT_MAX_ITEMS == 32768


def test_the_default_depth_budget_is_exactly_8_lists():
    tower = wire.ListOf("tower", wire.BYTES, max_len=1)
    tower.item = tower  # a self-similar shape: only the depth budget stops it
    wire.check_shape(nested_lists(8), tower, what="tower", max_bytes=100)
    _, reason, _ = refusal(wire.check_shape, nested_lists(9), shape=tower, what="tower", max_bytes=100)
    assert reason == "nested deeper than 8 lists"


def test_a_byte_string_shape_cannot_be_changed():
    with pytest.raises(dataclasses.FrozenInstanceError):
        wire.BYTES.length = 1


GOOD = rlp.encode([HEADER, [], []])


@pytest.mark.parametrize("payload, reason", [
    (b"", "empty payload"),
    (GOOD[:-1], f"item of {len(GOOD) - 1} bytes overruns its container"),
    (b"\xc3\x81\x05\xc0", "single byte encoded as a string"),
    (b"\xf8\x03\xc0\xc0\xc0", "long-form prefix for a short item"),
    (b"\xf9\x00\x40" + b"\x80" * 64, "length prefix starts with a zero byte"),
    (b"\xb9\x01", "truncated length prefix"),
    (rlp.encode([b"x", [], []]), "block item 0 must be a list, got a byte string"),
    (rlp.encode([HEADER, [], [b"x"]]), "uncles item 0 must be a list, got a byte string"),
    (rlp.encode([[[]] + [b""] * 15, [], []]), "header item 0 must be a byte string, got a list"),
    (rlp.encode([HEADER, [b"\x05junk"], []]), "unknown transaction type 5"),
    (rlp.encode([HEADER, [b""], []]), "empty typed transaction"),
])
def test_every_prefix_and_shape_refusal_word_for_word(payload, reason):
    assert refusal(wire.check_block, payload, max_bytes=BIG)[:2] == ("block", reason)


def test_the_header_span_refusals_word_for_word():
    start, end = wire.block_header_span(GOOD)
    assert GOOD[start:end] == rlp.encode(HEADER)
    for payload, reason in ((b"", "empty payload"), (b"\x80", "block must be a list, got a byte string"),
                            (GOOD + b"\x00", "1 bytes after the block"),
                            (rlp.encode([b"x", [], []]), "block item 0 must be a list, got a byte string"),
                            (rlp.encode([[b""] * 14, [], []]), "header has 14 items, expected at least 15")):
        assert refusal(wire.block_header_span, payload)[:2] == ("block", reason), payload


def test_the_size_and_type_refusals_word_for_word():
    assert refusal(wire.check_transaction, b"\xc0" * 11, max_bytes=10)[:2] == ("transaction", "11 bytes > limit 10")
    assert refusal(wire.check_transaction, b"", max_bytes=10) == ("transaction", "empty payload", 0)
    assert refusal(wire.check_block, GOOD, max_bytes=len(GOOD) - 1)[:2] == \
        ("block", f"{len(GOOD)} bytes > limit {len(GOOD) - 1}")
    assert refusal(wire.check_shape, "text", shape=wire.BYTES, what="x", max_bytes=10)[:2] == \
        ("x", "payload must be bytes, got str")


def test_prefixes_at_the_very_end_of_the_bytes_are_refused_not_read_past():
    # an empty block list: the header item would start exactly at the end
    assert refusal(wire.block_header_span, b"\xc0") == ("block", "truncated item", 1)
    # a one-byte string prefix with no byte after it
    assert refusal(wire.check_block, b"\x81", max_bytes=BIG) == ("block", "single byte encoded as a string", 0)


def test_the_single_byte_0x80_is_a_canonical_one_byte_string():
    assert wire.check_shape(b"\x81\x80", wire.BYTES, what="x", max_bytes=10) == b"\x81\x80"
    assert refusal(wire.check_shape, b"\x81\x7f", shape=wire.BYTES, what="x", max_bytes=10) == \
        ("x", "single byte encoded as a string", 0)

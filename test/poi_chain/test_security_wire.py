"""Issue 9 finding 1: the RLP shape guard (poi_chain.wire) and its use at every entry point.

The nested-list attack itself (which kills the process before the fix) runs in a
subprocess in test_security_fuzz.py; here the guard's rules, one by one, in-process and
with payloads the guard rejects before anything recursive runs."""
import functools
import sys

import pytest
import rlp

from poi_chain import wire
from poi_chain.certificate import CertificateMalformed, decode_certificate
from poi_chain.chain import block_hash_of, decode_block
from poi_chain.errors import MalformedPayload, MalformedRLP, MalformedTransaction
from poi_chain.gossip import (
    KIND_BLOCK,
    KIND_BLOCKS,
    KIND_GET_BLOCKS,
    KIND_TX,
    Gossip,
    GossipError,
    decode_blocks,
    decode_get_blocks,
    encode_blocks,
    encode_get_blocks,
)
from poi_chain.revocation import RevocationError, RevocationList
from poi_chain.testing import make_swarm, sign_tx
from rlp_attacks import EMPTY, as_list, attack_payloads, nested_lists

BIG = 2 * 1024 * 1024


@functools.lru_cache(maxsize=None)
def cached_attacks(depth, header_rlp):
    return attack_payloads(depth, header_rlp)


@pytest.fixture(scope="module")
def world():
    s = make_swarm("poi", 3, seed="wire", chain_params={"max_block_bytes": BIG, "max_tx_bytes": BIG})
    a = s.chains[0]
    a.add_transaction(sign_tx(s.keys[0], nonce=0, to=s.addresses[1], value=1, chain_id=a.chain_id))
    a.add_transaction(sign_tx(s.keys[0], nonce=1, to=s.addresses[1], value=1, legacy=True,
                              chain_id=a.chain_id))
    s.block = a.mine(10)
    s.header_rlp = rlp.encode(rlp.decode(s.block)[0])
    return s


def test_valid_messages_pass_the_guard(world):
    c = world.chains[0]
    assert wire.check_block(world.block, max_bytes=len(world.block)) == world.block
    assert len(rlp.decode(world.block)[1]) == 2  # a typed and a legacy transaction inside
    for legacy in (False, True):
        raw = sign_tx(world.keys[1], nonce=0, to=world.addresses[0], legacy=legacy, chain_id=c.chain_id)
        assert wire.check_transaction(raw, max_bytes=len(raw)) == raw
    decode_certificate(world.certificates[world.addresses[0]])
    rl = RevocationList().revoke(world.addresses[2]).to_bytes(world.controller_key, c.chain_id)
    assert RevocationList.from_bytes(rl, c.controller, c.chain_id).is_robot_revoked(
        world.addresses[2])
    assert decode_get_blocks(encode_get_blocks(c.head_hash, 3)) == (c.head_hash, 3)
    assert decode_blocks(encode_blocks([world.block])) == [world.block]


def test_transactions_with_access_lists_pass_and_decode(world):
    """The exact lengths the guard asks of access lists are the ones py-evm encodes."""
    from eth.vm.forks.london.blocks import LondonBlock

    builder = LondonBlock.get_transaction_builder()
    c, key = world.chains[0], world.keys[1]
    access = ((world.addresses[0], (0, 1, 2**256 - 1)), (world.addresses[2], ()))
    common = dict(chain_id=c.chain_id, nonce=0, gas=100_000, to=world.addresses[0], value=1,
                  data=b"", access_list=access)
    txs = [
        builder.new_unsigned_access_list_transaction(gas_price=10**11, **common),
        builder.new_unsigned_dynamic_fee_transaction(max_priority_fee_per_gas=1,
                                                     max_fee_per_gas=10**11, **common),
    ]
    for unsigned in txs:
        raw = unsigned.as_signed_transaction(key).encode()
        assert wire.check_transaction(raw, max_bytes=len(raw)) == raw
        assert c.decode_transaction(raw).access_list[0][0] == world.addresses[0]
        in_block = as_list(world.header_rlp, as_list(rlp.encode(raw)), b"\xc0")  # embedded form
        assert wire.check_block(in_block, max_bytes=len(in_block)) == in_block


@pytest.mark.security(
    finding="1",
    attack="nested lists at each position of each message",
    engine="all",
    outcome="typed `malformed_payload` from the shape guard, before anything recursive runs",
)
def test_nested_lists_rejected_at_the_first_misplaced_list(world):
    payload = attack_payloads(6000, world.header_rlp)["block_as_header"][1]
    with pytest.raises(MalformedPayload) as info:
        wire.check_block(payload, max_bytes=len(payload))
    err = info.value
    assert err.what == "block" and err.offset == 6  # after the block's and the header's prefixes
    assert err.reason == "header item 0 must be a byte string, got a list"
    assert err.rule == "malformed_payload"


@pytest.mark.parametrize("name", sorted(attack_payloads(1, b"\xc0")))
@pytest.mark.parametrize("depth", [1, 2, 100000])
@pytest.mark.security(
    finding="1",
    attack="nested lists at each position of each message",
    engine="all",
    outcome="typed `malformed_payload` from the shape guard, before anything recursive runs",
)
def test_every_attack_position_rejected(world, name, depth):
    target, payload = cached_attacks(depth, world.header_rlp)[name]
    shapes = {
        "block": lambda p: wire.check_block(p, max_bytes=BIG),
        "tx": lambda p: wire.check_transaction(p, max_bytes=BIG),
        "blocks": lambda p: wire.check_shape(p, wire.BLOCKS_SHAPE, what="blocks", max_bytes=BIG),
        "get_blocks": lambda p: wire.check_shape(p, wire.GET_BLOCKS_SHAPE, what="get", max_bytes=BIG),
        "certificate": lambda p: wire.check_shape(p, wire.Fields("certificate", *[wire.BYTES] * 7),
                                                  what="certificate", max_bytes=BIG),
        "revocation": lambda p: wire.check_shape(
            p, wire.Fields("rl", wire.BYTES, wire.BYTES, wire.BYTES,
                           wire.ListOf("entries", wire.Fields("entry", wire.BYTES, wire.BYTES, wire.BYTES),
                                       max_len=10), wire.BYTES), what="rl", max_bytes=BIG),
    }
    with pytest.raises(MalformedPayload):
        shapes[target](payload)


@pytest.mark.parametrize("payload, reason", [
    (b"", "empty payload"),
    (rlp.encode([[b""] * 16, [], []]) + b"\x00", "trailing bytes after the payload"),
    (rlp.encode([[b""] * 16, [], []])[:-1], "overruns"),  # truncated
    (rlp.encode([[b""] * 17, [], []]), "more than 16 items"),
    (rlp.encode([[b""] * 14, [], []]), "expected at least 15"),
    (rlp.encode([[b""] * 16, []]), "expected 3"),
    (rlp.encode([[b""] * 16, [b"\x05junk"], []]), "unknown transaction type 5"),
    (rlp.encode([[b""] * 16, [b""], []]), "empty typed transaction"),
    (rlp.encode([[b""] * 16, [[b""] * 8], []]), "expected 9"),
    (rlp.encode([[b""] * 16, [], [[b""] * 16] * 3]), "uncles has more than 2"),
    (rlp.encode([b"x", [], []]), "must be a list"),
    (rlp.encode([[b""] * 16, [[b"\x01"] * 9] * 1025, []]), "transactions has more than 1024 items"),
    (rlp.encode([[b""] * 16, [b"\x02" + rlp.encode([b""] * 8 + [[[b"\x00" * 19, []]]] + [b""] * 3)], []]),
     "address is 19 bytes, expected 20"),
    (rlp.encode([[b""] * 16, [b"\x01" + rlp.encode([b""] * 7 + [[[b"\x00" * 20, [b"k"]]]] + [b""] * 3)], []]),
     "storage key is 1 bytes, expected 32"),
    (b"\xc3\x81\x05\xc0", "single byte encoded as a string"),
    (b"\xf8\x03\xc0\xc0\xc0", "long-form prefix for a short item"),
    (b"\xf9\x00\x40" + b"\x80" * 64, "zero byte"),
])
@pytest.mark.security(
    finding="1",
    attack=("malformed block shapes (17 kinds: empty, truncated, trailing bytes, non-canonical, wrong counts, "
            "unknown tx type, bad lengths)"),
    engine="all",
    outcome="typed `malformed_payload` naming what was wrong",
)
def test_block_shape_rules(payload, reason):
    with pytest.raises(MalformedPayload, match=reason):
        wire.check_block(payload, max_bytes=BIG)


@pytest.mark.security(
    finding="1",
    attack="blocks reply with more blocks than a robot asks for",
    engine="all",
    outcome="typed `GossipError` (more than 64 items)",
)
def test_blocks_reply_is_bounded_by_what_a_robot_asks_for():
    wire.check_shape(rlp.encode([b"\x01"] * 64), wire.BLOCKS_SHAPE, what="blocks", max_bytes=BIG)
    with pytest.raises(GossipError, match="blocks reply has more than 64 items"):
        decode_blocks(rlp.encode([b"\x01"] * 65))


@pytest.mark.security(
    finding="1",
    attack="oversized, item-heavy or deeply nested payloads (200000 levels)",
    engine="all",
    outcome="typed `malformed_payload` from the byte, item and depth budgets; the check does not recurse",
)
def test_size_item_and_depth_budgets():
    flat = rlp.encode([b"a"] * 100)
    shape = wire.ListOf("flat", wire.BYTES, max_len=1000)
    wire.check_shape(flat, shape, what="flat", max_bytes=len(flat), max_items=101)
    with pytest.raises(MalformedPayload, match="more than 100 RLP items"):
        wire.check_shape(flat, shape, what="flat", max_bytes=len(flat), max_items=100)
    with pytest.raises(MalformedPayload, match="bytes > limit"):
        wire.check_shape(flat, shape, what="flat", max_bytes=len(flat) - 1)
    with pytest.raises(MalformedPayload, match="payload must be bytes"):
        wire.check_shape("text", shape, what="flat", max_bytes=10)
    deep = nested_lists(10)
    tower = wire.ListOf("tower", wire.BYTES, max_len=1)
    tower.item = tower  # a self-similar shape: only the depth budget stops it
    wire.check_shape(deep, tower, what="tower", max_bytes=100, max_depth=10)
    with pytest.raises(MalformedPayload, match="nested deeper than 9"):
        wire.check_shape(deep, tower, what="tower", max_bytes=100, max_depth=9)


@pytest.mark.security(
    finding="1",
    attack="oversized, item-heavy or deeply nested payloads (200000 levels)",
    engine="all",
    outcome="typed `malformed_payload` from the byte, item and depth budgets; the check does not recurse",
)
def test_walk_is_iterative_not_recursive():
    """200000 nested lists under a recursion limit of 200: the walk uses no call stack."""
    deep = nested_lists(200000)
    tower = wire.ListOf("tower", wire.BYTES, max_len=1)
    tower.item = tower
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(200)
    try:
        wire.check_shape(deep, tower, what="tower", max_bytes=len(deep), max_depth=10**6,
                         max_items=10**6)
    finally:
        sys.setrecursionlimit(old)


@pytest.mark.security(
    finding="1",
    attack="6000-deep nested RLP lists at every decoder (block, tx, blocks, get-blocks, certificate, revocation list)",
    engine="all",
    outcome="typed rejection at each entry point, counted by rule; chain and mempool unchanged",
)
def test_entry_points_raise_their_own_typed_errors(world):
    c = world.chains[1]
    attacks = attack_payloads(6000, world.header_rlp)
    before = (c.head_hash, c.height, c.status().mempool_size, dict(c.stats.rejected_by_rule))
    with pytest.raises(MalformedRLP, match="malformed block"):
        decode_block(attacks["block_tx_list"][1], max_bytes=BIG)
    with pytest.raises(MalformedRLP, match="malformed block"):
        block_hash_of(attacks["block_as_header"][1])
    with pytest.raises(MalformedRLP):
        c.import_block(attacks["block_uncles"][1], 20)
    with pytest.raises(MalformedTransaction, match="malformed transaction"):
        c.add_transaction(attacks["tx_typed_access_list"][1])
    with pytest.raises(GossipError) as e:
        decode_blocks(attacks["blocks_reply"][1])
    assert e.value.rule == "malformed_blocks"
    with pytest.raises(GossipError) as e:
        decode_get_blocks(as_list(EMPTY, EMPTY, EMPTY))
    assert e.value.rule == "malformed_get_blocks"
    with pytest.raises(CertificateMalformed, match="malformed certificate"):
        decode_certificate(as_list(nested_lists(40), *[EMPTY] * 6))
    with pytest.raises(RevocationError, match="malformed revocation list"):
        c.apply_revocation_list(attacks["revocation"][1])
    after = (c.head_hash, c.height, c.status().mempool_size)
    assert after == before[:3]
    assert c.stats.rejected_by_rule["malformed_rlp"] == before[3].get("malformed_rlp", 0) + 1


@pytest.mark.security(
    finding="1",
    attack="6000-deep nested RLP lists at every decoder (block, tx, blocks, get-blocks, certificate, revocation list)",
    engine="all",
    outcome="typed rejection at each entry point, counted by rule; chain and mempool unchanged",
)
def test_gossip_counts_the_attack_by_rule(world):
    g = Gossip(world.chains[2], max_payload_bytes=BIG)
    attacks = attack_payloads(6000, world.header_rlp)
    kinds = {"block": KIND_BLOCK, "tx": KIND_TX, "blocks": KIND_BLOCKS, "get_blocks": KIND_GET_BLOCKS}
    outs = sorted(g.on_packet(kinds[t], p, 20) for t, p in attacks.values() if t in kinds)
    assert outs == (["rejected:malformed_blocks", "rejected:malformed_get_blocks"]
                    + ["rejected:malformed_rlp"] * 6 + ["rejected:malformed_tx"] * 2)
    assert g.counters.get("internal_error", 0) == 0

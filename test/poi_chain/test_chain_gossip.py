"""Gossip over a simulated lossy, range-limited broadcast radio (no ROS)."""

import pytest
import rlp

from gossip_radio import full, line, run
from poi_chain.genesis import DECISION_CONTRACT_ADDRESS
from poi_chain.gossip import (
    KIND_BLOCK,
    KIND_BLOCKS,
    KIND_GET_BLOCKS,
    KIND_TX,
    Gossip,
    decode_blocks,
    encode_get_blocks,
)
from poi_chain.testing import make_swarm, sign_tx


def test_line_topology_converges_with_relay():
    s, gs, radio = run("poi", 4, line(4), 0.0, 60)
    heads = {g.chain.head_hash for g in gs}
    assert len(heads) == 1 and gs[0].chain.height >= 5
    # robot 3 only hears robot 2, yet has robot 0's blocks
    c3 = gs[3].chain
    authors = {c3.get_header(c3.canonical_hash(i)).coinbase for i in range(1, c3.height + 1)}
    assert s.addresses[0] in authors


def test_lossy_radio_all_engines_converge_and_include_txs():
    for engine in ("poi", "poa", "pow"):
        s, gs, radio = run(engine, 5, full(5), 0.3, 70, seed=7, tx_every=6)
        heads = {g.chain.head_hash for g in gs}
        assert len(heads) == 1, engine
        c = gs[0].chain
        votes = int.from_bytes(c.view_call(DECISION_CONTRACT_ADDRESS, b""), "big")
        assert votes > 5, engine
        assert all(g.chain.status().rejected_by_rule.get("future_timestamp", 0) == 0 for g in gs)


def test_orphan_triggers_ancestor_fetch():
    s = make_swarm("poi", 3, seed="orphan")
    a, b, c = s.chains
    ga, gc = Gossip(a), Gossip(c, request_batch=4)
    raws = []
    t = 0
    while len(raws) < 6:
        t += 1
        for miner in (a, b):
            raw = miner.mine(t)
            if raw:
                raws.append(raw)
                other = b if miner is a else a
                other.import_block(raw, t)
    # c hears only the newest block: orphan -> GET_BLOCKS for its missing parent
    assert gc.on_packet(KIND_BLOCK, raws[-1], t) == "orphan"
    out = gc.outgoing(t)
    assert [k for k, _ in out] == [KIND_GET_BLOCKS]
    # a answers with up to 4 blocks (newest first), c imports them oldest first
    assert ga.on_packet(KIND_GET_BLOCKS, out[0][1], t) == "served"
    reply = [p for k, p in ga.outgoing(t) if k == KIND_BLOCKS]
    assert len(reply) == 1 and len(decode_blocks(reply[0])) == 4
    gc.on_packet(KIND_BLOCKS, reply[0], t)
    assert c.height == 0  # still missing block 1: asks again for it
    out = gc.outgoing(t + 5)
    req = [p for k, p in out if k == KIND_GET_BLOCKS]
    assert req
    ga.on_packet(KIND_GET_BLOCKS, req[0], t + 5)
    for k, p in ga.outgoing(t + 5):
        if k == KIND_BLOCKS:
            gc.on_packet(k, p, t + 5)
    assert c.head_hash == a.head_hash and gc.orphan_count == 0
    assert gc.counters["orphans_connected"] >= 1
    # the newly synced head is relayed once
    relayed = [p for k, p in gc.outgoing(t + 5) if k == KIND_BLOCK]
    assert relayed == [a.get_block_rlp(a.head_hash)]


def test_dedup_relays_once_and_bounds_output():
    s = make_swarm("poi", 2, seed="dedup")
    a, b = s.chains
    gb = Gossip(b, max_msgs_per_step=2)
    raw_tx = sign_tx(s.keys[0], nonce=0, to=s.addresses[1], value=1)
    assert gb.on_packet(KIND_TX, raw_tx, 0) == "new"
    assert gb.on_packet(KIND_TX, raw_tx, 0) == "known"
    raw = a.mine(10)
    assert gb.on_packet(KIND_BLOCK, raw, 10) == "new"
    assert gb.on_packet(KIND_BLOCK, raw, 10) == "known"
    out = gb.outgoing(10)
    assert out == [(KIND_BLOCK, raw), (KIND_TX, raw_tx)]
    assert gb.outgoing(11) == []
    for i in range(5):
        gb.on_packet(KIND_TX, sign_tx(s.keys[1], nonce=i, to=s.addresses[0], value=1), 12)
    assert len(gb.outgoing(12)) == 2 and len(gb.outgoing(12)) == 2 and len(gb.outgoing(12)) == 1


@pytest.mark.security(
    finding="identity",
    attack="malformed radio packets (junk RLP, unknown kind, oversized)",
    engine="all",
    outcome=("counted by rule (`malformed_rlp`, `malformed_tx`, `malformed_get_blocks`, `malformed_blocks`, "
             "`unknown_kind`, `oversized_packet`), never raised"),
)
def test_malformed_packets_are_counted_never_raised():
    s = make_swarm("poi", 2, seed="junk")
    g = Gossip(s.chains[0], max_payload_bytes=1000)
    assert g.on_packet(KIND_BLOCK, b"\xff\x00junk", 0) == "rejected:malformed_rlp"
    assert g.on_packet(KIND_BLOCK, rlp.encode([[b"x"], [], []]), 0) == "rejected:malformed_rlp"
    assert g.on_packet(KIND_TX, b"\x02garbage", 0) == "rejected:malformed_tx"
    assert g.on_packet(KIND_GET_BLOCKS, b"\x01", 0) == "rejected:malformed_get_blocks"
    assert g.on_packet(KIND_GET_BLOCKS, rlp.encode([b"\x00" * 31, 1]), 0) == "rejected:malformed_get_blocks"
    assert g.on_packet(KIND_BLOCKS, b"\x05", 0) == "rejected:malformed_blocks"
    assert g.on_packet(KIND_BLOCKS, rlp.encode([b"junk"]), 0).startswith("blocks:0/1")
    assert g.on_packet(99, b"", 0) == "rejected:unknown_kind"
    assert g.on_packet(KIND_BLOCK, b"\x00" * 2000, 0) == "rejected:oversized_packet"
    assert g.on_packet(KIND_GET_BLOCKS, encode_get_blocks(b"\x01" * 32, 3), 0) == "unknown"
    st = g.stats()
    assert st["rejected_by_rule"]["malformed_rlp"] == 3
    assert s.chains[0].status().rejected_by_rule["malformed_rlp"] >= 2


def test_gossip_is_deterministic():
    r1 = run("poi", 4, full(4), 0.25, 40, seed=3, tx_every=5)
    r2 = run("poi", 4, full(4), 0.25, 40, seed=3, tx_every=5)
    assert [g.chain.head_hash for g in r1[1]] == [g.chain.head_hash for g in r2[1]]
    assert [g.stats() for g in r1[1]] == [g.stats() for g in r2[1]]


def test_orphan_connects_when_parent_arrives_another_way():
    s = make_swarm("poi", 3, seed="orphan2")
    a, b, c = s.chains
    raw1 = a.mine(10)
    b.import_block(raw1, 10)
    raw2 = None
    t = 10
    while raw2 is None:
        t += 1
        raw2 = b.mine(t)
    gc = Gossip(c)
    assert gc.on_packet(KIND_BLOCK, raw2, t) == "orphan"
    c.import_block(raw1, t)            # e.g. delivered to the chain directly
    out = gc.outgoing(t)
    assert c.head_hash == b.head_hash and gc.orphan_count == 0
    assert (KIND_BLOCK, raw2) in out


def test_pow_pending_block_survives_unexecutable_mempool_entries():
    s = make_swarm("pow", 2, seed="powpend", engine_params={"difficulty": 2**12, "hash_budget": 10})
    a = s.chains[0]
    # nonce 3 with nothing before it: pooled (within the nonce window) but not executable
    a.add_transaction(sign_tx(s.keys[1], nonce=3, to=s.addresses[0], value=1))
    assert a.mine(1) is None
    mh = a._pending.block.header.mining_hash
    assert a.mine(1) is None
    assert a._pending.block.header.mining_hash == mh  # search resumed, not restarted


def test_a_seen_transaction_the_pool_dropped_is_taken_again_a_bad_one_is_not():
    """A nonce gap refuses a transaction (its predecessor is still on the way); once the gap
    is filled the same bytes, sent again, must get in. Bytes refused for good (another
    chain's) stay refused without a second signature check."""
    s = make_swarm("poi", 2, seed="dedup-again")
    g = Gossip(s.chains[1])
    first = sign_tx(s.keys[0], nonce=0, to=s.addresses[1], value=1)
    far = sign_tx(s.keys[0], nonce=64, to=s.addresses[1], value=1)  # beyond the nonce window
    assert g.on_packet(KIND_TX, far, 0) == "rejected:nonce_gap"
    assert g.on_packet(KIND_TX, first, 0) == "new"
    for n in range(1, 64):
        assert g.on_packet(KIND_TX, sign_tx(s.keys[0], nonce=n, to=s.addresses[1], value=1), 0) == "new"
    s.chains[1].mine(20)  # nonces 0..63 mined: 64 fits now
    assert s.chains[1].nonce_of(s.addresses[0]) == 64
    assert g.on_packet(KIND_TX, far, 21) == "new"
    assert g.on_packet(KIND_TX, far, 21) == "known"  # pooled now
    assert g.on_packet(KIND_TX, first, 21) == "rejected:stale_nonce"  # mined: one check ...
    assert g.on_packet(KIND_TX, first, 21) == "known"  # ... then known until a re-org
    bad = sign_tx(s.keys[0], nonce=65, to=s.addresses[1], value=1, chain_id=999)  # another chain's
    assert g.on_packet(KIND_TX, bad, 22) == "rejected:bad_chain_id_tx"
    assert g.on_packet(KIND_TX, bad, 22) == "known"


# -- decoders: hostile bytes are the packet's fault, a bug of ours is not --------------------
#: truncated prefix, a string not a list, trailing bytes, a lone byte, a list nested in the list
HOSTILE_BLOCKS = [b"\xf8", b"\x83abc", b"\xc2\x81a\x00", b"\x00", b"\xc2\xc1\xc0"]
HOSTILE_GET_BLOCKS = [b"", b"\xc0", b"\xc2\x80\x01", rlp.encode([b"\x11" * 31, 2]),
                      rlp.encode([b"\x11" * 32, 0]), rlp.encode([b"\x11" * 32, 1]) + b"\x00"]


@pytest.mark.parametrize("payload", HOSTILE_BLOCKS)
def test_hostile_blocks_reply_is_a_typed_malformed_error(payload):
    from poi_chain.gossip import GossipError

    with pytest.raises(GossipError) as info:
        decode_blocks(payload)
    assert info.value.rule == "malformed_blocks"


@pytest.mark.parametrize("payload", HOSTILE_GET_BLOCKS)
def test_hostile_get_blocks_request_is_a_typed_malformed_error(payload):
    from poi_chain.gossip import GossipError, decode_get_blocks

    with pytest.raises(GossipError) as info:
        decode_get_blocks(payload)
    assert info.value.rule == "malformed_get_blocks"


@pytest.mark.parametrize("bug", [TypeError, AttributeError, KeyError, NameError])
@pytest.mark.parametrize("decoder", ["decode_blocks", "decode_get_blocks"])
def test_a_bug_in_our_own_decode_step_is_not_reported_as_a_hostile_packet(monkeypatch, decoder, bug):
    """The shape walk is our code: if it breaks, the decoder must not call the packet
    malformed (that would hide the bug as an attack); on the radio path it is counted as an
    internal error, apart from the malformed packets."""
    import poi_chain.gossip as gossip_mod

    valid = {"decode_blocks": gossip_mod.encode_blocks([b"\xc0"]),
             "decode_get_blocks": encode_get_blocks(b"\x11" * 32, 2)}[decoder]
    getattr(gossip_mod, decoder)(valid)  # decodes with the real shape walk

    def broken_walk(*_a, **_k):
        raise bug("injected bug in the shape walk")

    monkeypatch.setattr(gossip_mod.wire, "check_shape", broken_walk)
    with pytest.raises(bug, match="injected bug"):
        getattr(gossip_mod, decoder)(valid)

    s = make_swarm("poi", 2, seed="decoder-bug")
    g = Gossip(s.chains[0], head_announce_s=None)
    kind = KIND_BLOCKS if decoder == "decode_blocks" else KIND_GET_BLOCKS
    outcome = g.on_packet(kind, valid, 1.0, sender=1)
    assert outcome == f"rejected:internal_error:{bug.__name__}"
    assert g.counters.get("internal_error") == 1
    assert g.rejected_by_rule == {f"internal_error:{bug.__name__}": 1}

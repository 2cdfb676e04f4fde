"""Issue 9, finding 2: orphans and block requests are authenticated, budgeted and fair.

Every attack goes through the public entry point a radio packet reaches,
:meth:`Gossip.on_packet`, with blocks forged and sealed for real.
"""
import pytest

from poi_chain.chain import block_hash_of
from poi_chain.genesis import DECISION_CONTRACT_ADDRESS
from poi_chain.gossip import KIND_BLOCK, KIND_BLOCKS, KIND_GET_BLOCKS, KIND_TX, Gossip, encode_get_blocks
from poi_chain.testing import (
    COUNTER_RUNTIME,
    address,
    forge_poa_block,
    forge_poi_block,
    forge_pow_block,
    key_from_seed,
    make_swarm,
    sign_tx,
)

POW = {"difficulty": 64}
NOW = 40
ATTACKER = 99  # radio id of the attacking transmitter


def _swarm(engine, n=3, **kw):
    return make_swarm(engine, n, seed=f"sec-gossip-{engine}", contract_code=COUNTER_RUNTIME,
                      engine_params=POW if engine == "pow" else None, **kw)


def _honest_pair(s):
    """Robot 1 seals b1, robot 2 seals b2 on it (signer limits allow no run of two)."""
    raws = []
    for sealer in (s.chains[1], s.chains[2]):
        for raw in raws:
            sealer.import_block(raw, NOW)
        raw = None
        for t in range(21 + 10 * len(raws), NOW):
            raw = sealer.mine(t, budget=10**6)
            if raw is not None:
                break
        assert raw is not None, "no honest block within the test's time"
        raws.append(raw)
    return raws


def _junk_orphan(engine, s, x, i):
    """A block with an unknown parent that no certified robot / signer / work stands behind."""
    fake_parent = x.head.copy(block_number=5 + i, timestamp=10 + i % 20)
    outsider = key_from_seed("sec-gossip", "outsider", i)
    if engine == "poi":  # a victim's certificate copied into a header sealed with another key
        victim = s.addresses[0]
        return forge_poi_block(x, fake_parent, key=outsider, certificate=s.certificates[victim])
    if engine == "poa":
        return forge_poa_block(x, fake_parent, key=outsider)
    return forge_pow_block(x, fake_parent, coinbase=address(outsider), difficulty=POW["difficulty"], solve=False)


@pytest.mark.parametrize("engine", ["poi", "poa", "pow"])
@pytest.mark.security(
    finding="2",
    attack="64 junk orphans (unknown parent, no valid author or work) against an honest orphan",
    outcome={
        "poi": "rejected before storing: rule `wrong_author`; the honest orphan stays",
        "poa": "rejected before storing: rule `not_a_signer`; the honest orphan stays",
        "pow": "rejected before storing: rule `pow_target`; the honest orphan stays",
    },
)
def test_junk_orphans_are_rejected_and_cannot_evict_an_honest_orphan(engine):
    s = _swarm(engine)
    x = Gossip(s.chains[0])
    b1, b2 = _honest_pair(s)
    assert x.on_packet(KIND_BLOCK, b2, NOW, sender=1) == "orphan"
    outcomes = [x.on_packet(KIND_BLOCK, _junk_orphan(engine, s, x.chain, i), NOW, sender=ATTACKER)
                for i in range(64)]
    expected = {"poi": "wrong_author", "poa": "not_a_signer", "pow": "pow_target"}[engine]
    assert set(outcomes) == {"rejected:" + expected}
    st = x.chain.status()
    assert st.rejected_by_rule == {expected: 64} and st.deferred_by_rule == {"unknown_parent": 1}
    assert x.orphan_count == 1 and x.counters.get("orphans_evicted", 0) == 0
    # the honest orphan connects when its parent arrives
    assert x.on_packet(KIND_BLOCK, b1, NOW, sender=1) == "new"
    assert x.chain.head_hash == block_hash_of(b2) and x.orphan_count == 0


@pytest.mark.security(
    finding="2",
    attack="orphan with a copied honest header and a junk body",
    engine="poi",
    outcome="rejected: rule `bad_tx_root`; the honest block still imports",
)
def test_orphan_with_copied_header_and_junk_body_is_refused():
    """Without the body check a copied header with another body squats the honest hash."""
    s = _swarm("poi")
    x = Gossip(s.chains[0])
    b1, b2 = _honest_pair(s)
    import rlp

    header, _txs, _uncles = rlp.decode(b2)
    tx = sign_tx(s.keys[2], nonce=0, to=DECISION_CONTRACT_ADDRESS, data=b"\x01" * 32, gas=100_000)
    squat = rlp.encode([header, [tx], []])
    assert block_hash_of(squat) == block_hash_of(b2)
    assert x.on_packet(KIND_BLOCK, squat, NOW, sender=ATTACKER) == "rejected:bad_tx_root"
    assert x.on_packet(KIND_BLOCK, b1, NOW, sender=1) == "new"
    assert x.on_packet(KIND_BLOCK, b2, NOW, sender=1) == "new"


@pytest.mark.parametrize("junk", ["typed tx of an unknown type", "tx list nested 6000 deep"])
@pytest.mark.security(
    finding="2",
    attack="block with a copied honest header and a body that does not decode, sent first",
    engine="poi",
    outcome="rejected: rule `malformed_rlp`, not remembered; the honest block still imports",
)
def test_copied_header_with_an_undecodable_body_does_not_bar_the_honest_block(junk):
    """The block hash is read from the header bytes alone, so junk after a copied header
    carries the honest hash: refusing it must not mark that hash as a bad block."""
    s = _swarm("poi")
    x = Gossip(s.chains[0])
    b1, b2 = _honest_pair(s)
    import rlp

    header = rlp.encode(rlp.decode(b2)[0])
    if junk.startswith("typed"):
        body = rlp.encode([b"\x05" + rlp.encode([b"\x01"] * 8)]) + rlp.encode([])
    else:
        body = b"\xf8" * 6000 + rlp.encode([])  # unclosed list prefixes, then uncles
    payload = header + body
    squat = (bytes([0xf9]) + len(payload).to_bytes(2, "big") + payload if len(payload) < 65536
             else bytes([0xfa]) + len(payload).to_bytes(3, "big") + payload)
    assert block_hash_of(squat) == block_hash_of(b2)
    assert x.on_packet(KIND_BLOCK, squat, NOW, sender=ATTACKER) == "rejected:malformed_rlp"
    assert x.on_packet(KIND_BLOCK, b1, NOW, sender=1) == "new"
    assert x.on_packet(KIND_BLOCK, b2, NOW, sender=1) == "new"
    assert x.chain.head_hash == block_hash_of(b2)


@pytest.mark.security(
    finding="2",
    attack="certified robot floods 200 orphans",
    engine="poi",
    outcome="held to `max_orphans_per_author`; the honest orphan stays",
)
def test_certified_flood_evicts_only_its_own_orphans():
    """A certified robot may send orphans (its header authenticates), but it gets a share."""
    s = _swarm("poi", n=4)
    x = Gossip(s.chains[0])
    b1, b2 = _honest_pair(s)
    x.on_packet(KIND_BLOCK, b2, NOW, sender=1)
    flooder = s.keys[3]
    cert = s.certificates[address(flooder)]
    for i in range(200):
        fake_parent = x.chain.head.copy(block_number=5 + i, timestamp=10 + i % 20)
        raw = forge_poi_block(x.chain, fake_parent, key=flooder, certificate=cert, timestamp=NOW)
        x.on_packet(KIND_BLOCK, raw, NOW, sender=ATTACKER)
    assert block_hash_of(b2) in x._orphans
    authors = [o.author for o in x._orphans.values()]
    assert authors.count(address(flooder)) == x.max_orphans_per_author
    assert x.on_packet(KIND_BLOCK, b1, NOW, sender=1) == "new"
    assert x.chain.head_hash == block_hash_of(b2)


def _chain_of(engine, blocks):
    """One robot alone seals ``blocks`` blocks (so a request can draw a full reply)."""
    s = make_swarm(engine, 1, seed=f"sec-req-{engine}", contract_code=COUNTER_RUNTIME)
    g = Gossip(s.chains[0])
    t = 0
    while g.chain.height < blocks:
        t += 1
        g.chain.mine(t)
    g.outgoing(t)  # drain the start-up announce
    return s, g, t


@pytest.mark.security(
    finding="2",
    attack="block-request flood (4 radios every tick)",
    engine="all",
    outcome="the robot's own transactions still go out every tick",
)
def test_request_flood_does_not_starve_own_transactions():
    """4 junk packets a step (requests from 4 radios) used to outrank the robot's own votes."""
    s, g, t = _chain_of("poi", 20)
    sent_own = []
    for step in range(10):
        now = t + step
        raw = sign_tx(s.keys[0], nonce=step, to=DECISION_CONTRACT_ADDRESS, data=bytes([step + 1]) * 32,
                      gas=100_000)
        g.publish_tx(raw, now)
        for j in range(4):
            g.on_packet(KIND_GET_BLOCKS, encode_get_blocks(g.chain.head_hash, 1 + (step * 4 + j) % 16), now,
                        sender=ATTACKER + j)
        out = g.outgoing(now)
        sent_own += [p for k, p in out if k == KIND_TX]
        assert raw in sent_own
    assert len(sent_own) == 10


@pytest.mark.security(
    finding="2",
    attack="block-request amplification (40 requests a second from one radio)",
    engine="all",
    outcome=("replies per sender bounded to burst + 64 KB/s (`get_blocks_throttled` / `get_blocks_trimmed`); other "
             "radios served in full"),
)
def test_block_request_amplification_is_bounded():
    s, g, t = _chain_of("poi", 20)
    request_bytes = reply_bytes = 0
    seconds = 10
    rate = g._reply_budget.rate
    for step in range(seconds * 10):  # 40 distinct requests a second from one radio
        now = t + step / 10
        for j in range(4):
            req = encode_get_blocks(g.chain.head_hash, 1 + (4 * step + j) % 16)
            request_bytes += len(req)
            g.on_packet(KIND_GET_BLOCKS, req, now, sender=ATTACKER)
        reply_bytes += sum(len(p) for k, p in g.outgoing(now) if k == KIND_BLOCKS)
    # one sender draws at most its burst plus its rate over the time, not ~500 B per byte asked
    assert reply_bytes <= g.max_payload_bytes + rate * seconds
    assert g.counters.get("get_blocks_throttled", 0) + g.counters.get("get_blocks_trimmed", 0) > 0
    # another radio is still answered in full meanwhile
    now = t + seconds
    assert g.on_packet(KIND_GET_BLOCKS, encode_get_blocks(g.chain.head_hash, 16), now, sender=1) == "served"
    honest = [p for k, p in g.outgoing(now) if k == KIND_BLOCKS]
    assert honest and len(honest[-1]) > 8192

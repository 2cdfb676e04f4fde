"""Issue 9, finding 3: a certified robot gains nothing by choosing its timestamp or grinding
free header bytes.

Built for real with RobotChains of one swarm and blocks sealed by enrolled robots' keys:

* a back-dated sibling (timestamp = parent + 1) published late (received at now = 500) does
  not orphan the honest tip a robot holds; the same block published in time does win, and a
  late block with a timely descendant still joins the chain;
* a robot that syncs every block late, in any order, ends on the swarm's head;
* skipping the priority noise (stamping before the Eq. 6.2 slot) is refused;
* the vanity bytes are fixed (``bad_vanity``), and grinding any other free header field
  (here the gas limit, 16 tries) no longer wins an equal-difficulty tie.
"""
import random

import pytest
import rlp
from eth.vm.forks.london.blocks import LondonBlock

from chain_assertions import rejects
from poi_chain.chain import RobotChain
from poi_chain.crypto import SEAL_BYTES, VANITY_BYTES
from poi_chain.engines import make_engine
from poi_chain.engines.base import DEFAULT_MAX_BLOCK_AGE_S, author_tie_break
from poi_chain.engines.poa import POA_VANITY
from poi_chain.engines.poi import POI_VANITY, poi_difficulty
from poi_chain.engines.pow import PoWEngine
from poi_chain.errors import BlockRejected, UnknownParent
from poi_chain.testing import (
    address,
    block_rlp,
    forge_header,
    forge_poa_block,
    forge_poi_block,
    import_all,
    make_swarm,
    reseal,
)

N = 5
LATE = 500  # receiver's clock when the withheld block finally arrives


def poi_swarm(seed="forkchoice"):
    return make_swarm("poi", N, seed=seed, engine_params={"n": N})


def header_of(raw):
    return rlp.decode(raw, sedes=LondonBlock).header


def slot(chain, index, swarm, parent):
    """Eq. 6.2 gap of robot ``index`` on ``parent`` (validators enforce it in full)."""
    eng = chain.engine
    miner = swarm.addresses[index]
    return eng.target_gap(miner, eng.offset(miner, parent, chain.view), parent.hash)


def poi_block(chain, swarm, index, parent, ts, **header_fields):
    """Empty PoI block by robot ``index`` with its real certificate and seal."""
    extra = header_fields.pop("extra_data", None)
    if extra is None:
        extra = POI_VANITY + swarm.certificates[swarm.addresses[index]] + b"\x00" * SEAL_BYTES
    header = forge_header(chain, parent, timestamp=ts, difficulty=poi_difficulty(ts, parent.timestamp),
                          coinbase=swarm.addresses[index], extra_data=extra, **header_fields)
    return block_rlp(reseal(header, swarm.keys[index]))


# ------------------------------------------------------------------ late, back-dated blocks
def _attacker_with_slot_one(x, swarm):
    for i in range(N):
        if slot(x, i, swarm, x.head) == 1:
            return i
    raise AssertionError("no robot with a 1 s slot on genesis for this seed")


@pytest.mark.security(
    finding="3",
    attack="back-dated sibling (parent + 1) withheld, published late (now = 500)",
    engine="poi",
    outcome="stored but not made head (`late_heads_refused`); the honest tip stays",
)
def test_backdated_sibling_published_late_does_not_orphan_the_honest_tip():
    s = poi_swarm()
    x = s.chains[N - 1]
    genesis = x.head
    attacker = _attacker_with_slot_one(x, s)
    honest = next(i for i in range(N - 1) if i != attacker)
    tip = s.chains[honest].mine(5)                     # honest tip stamped 5, sent at once
    assert x.import_block(tip, 5).head_changed
    # certified attacker: timestamp = parent + 1 (its slot), withheld, published at 500;
    # by "earlier timestamp wins" alone it is the better block (difficulty 2**20 - 1)
    late = poi_block(x, s, attacker, genesis, 1)
    assert header_of(late).difficulty > header_of(tip).difficulty
    res = x.import_block(late, LATE)
    assert res.late and not res.head_changed
    assert x.head_hash == header_of(tip).hash            # the honest tip stays
    assert x.has_block(header_of(late).hash)             # stored (valid), just not the head
    st = x.status()
    assert st.late_blocks == 1 and st.late_heads_refused == 1 and st.reorgs == 0
    assert st.rejected_by_rule == {}

    # the same block in time is simply the better block: lateness is what is refused
    y = s.chains[N - 2] if attacker != N - 2 else s.chains[0]
    y.import_block(tip, 5)
    assert y.import_block(late, 5).reorg and y.head_hash == header_of(late).hash

    # old blocks with (timely) descendants are fine: a child of the late block sealed now
    child_author = next(i for i in range(N) if i not in (attacker,))
    parent = x.get_header(header_of(late).hash)
    child = poi_block(x, s, child_author, parent, LATE)
    res = x.import_block(child, LATE)
    assert res.reorg and x.head_hash == header_of(child).hash
    assert x.canonical_hash(1) == header_of(late).hash


def test_late_block_arriving_within_the_bound_still_competes():
    s = poi_swarm()
    x = s.chains[N - 1]
    attacker = _attacker_with_slot_one(x, s)
    honest = next(i for i in range(N - 1) if i != attacker)
    tip = s.chains[honest].mine(5)
    x.import_block(tip, 5)
    late = poi_block(x, s, attacker, x.get_header(x.genesis_hash), 1)
    edge = 1 + DEFAULT_MAX_BLOCK_AGE_S     # exactly max_block_age_s old: still timely
    assert not x.import_block(late, edge).late
    assert x.head_hash == header_of(late).hash


@pytest.mark.security(
    finding="3",
    attack="back-dated sibling (parent + 1) withheld, published late (now = 500)",
    engine="poa",
    outcome="stored but not made head (`late_heads_refused`); the honest tip stays",
)
def test_late_inturn_poa_block_does_not_orphan_an_out_of_turn_tip():
    s = make_swarm("poa", 3, seed="forkchoice-poa")
    x = s.chains[0]
    signers = x.signers
    by = {address(k): k for k in s.keys}
    in_turn, out_turn = by[signers[1]], by[signers[2]]
    tip = forge_poa_block(x, x.head, key=out_turn, timestamp=5)
    x.import_block(tip, 5)
    late = forge_poa_block(x, x.get_header(x.genesis_hash), key=in_turn, timestamp=1)
    assert header_of(late).difficulty == 2 and header_of(tip).difficulty == 1
    res = x.import_block(late, LATE)
    assert res.late and x.head_hash == header_of(tip).hash
    z = RobotChain(s.genesis, make_engine("poa"))
    z.import_block(tip, 5)
    assert z.import_block(late, 6).reorg               # in time, in-turn wins as in Clique


# ------------------------------------------------------------------ honest late sync
def _honest_history(seed):
    """Every robot tries to seal every second; blocks reach the others at the end of the
    second, so robots sealing in the same second make sibling forks."""
    s = poi_swarm(seed)
    produced = []
    for t in range(1, 41):
        fresh = [raw for c in s.chains if (raw := c.mine(t)) is not None]
        for raw in fresh:
            for c in s.chains:
                if not c.has_block(header_of(raw).hash):
                    c.import_block(raw, t)
        produced.extend(fresh)
    heads = {c.head_hash for c in s.chains}
    assert len(heads) == 1
    assert max(c.status().forks_seen for c in s.chains) >= 1  # the history has forks
    return s, produced, heads.pop()


@pytest.mark.parametrize("seed", ["sync-a", "sync-b"])
@pytest.mark.security(
    finding="3",
    attack="robot syncs a forked history late, in any order",
    engine="poi",
    outcome="reaches the swarm's head",
)
def test_honest_late_sync_reaches_the_swarm_head_in_any_order(seed):
    s, produced, swarm_head = _honest_history(seed)
    by_hash = {header_of(r).hash: r for r in produced}
    losers = [r for h, r in by_hash.items() if h not in _canonical(s.chains[0])]
    assert losers, "expected orphaned siblings in the history"
    winners = [r for r in produced if r not in losers]
    orders = {
        "chronological": produced,
        "newest first": list(reversed(produced)),
        "losing siblings first": losers + winners,
        "shuffled": random.Random(seed).sample(produced, len(produced)),
    }
    for name, order in orders.items():
        z = RobotChain(s.genesis, make_engine("poi", n=N))
        import_all(z, order, 40 + LATE)
        assert z.head_hash == swarm_head, name
        assert z.status().late_blocks == len(by_hash)
    # a robot that kept up for the first half, then slept and syncs the rest late
    z = RobotChain(s.genesis, make_engine("poi", n=N))
    half = len(produced) // 2
    for raw in produced[:half]:
        z.import_block(raw, header_of(raw).timestamp)
    import_all(z, produced[half:], 40 + LATE)
    assert z.head_hash == swarm_head


def _canonical(chain):
    return {chain.canonical_hash(i) for i in range(chain.height + 1)}


# ------------------------------------------------------------------ timestamp choice
@pytest.mark.security(
    finding="3",
    attack="stamping before the priority slot by skipping the noise r",
    engine="poi",
    outcome="rejected: rule `timestamp_too_early`",
)
def test_stamping_before_the_priority_slot_is_refused():
    """The thesis enforces only alpha*o: a robot skipping its noise r stamps earlier and
    wins every 'earlier timestamp' fork.  The whole slot is enforced now."""
    s = make_swarm("poi", N, seed="forkchoice", engine_params={"n": 10})
    x = s.chains[N - 1]
    genesis = x.head
    # n = 10: r in 1..10, o = 0 on genesis, slot ceil(r / 5) = 2 for r >= 6 (alpha*o alone: 1)
    slow = next(i for i in range(N) if slot(x, i, s, genesis) == 2)
    exc = rejects(x, poi_block(x, s, slow, genesis, 1), 1, "timestamp_too_early")
    assert "r=" in exc.detail
    x.import_block(poi_block(x, s, slow, genesis, 2), 2)


# ------------------------------------------------------------------ free bytes
@pytest.mark.security(
    finding="3",
    attack="choosing the 32 vanity bytes",
    engine=('poi', 'pow', 'poa'),
    outcome="rejected: rule `bad_vanity`",
)
def test_vanity_other_than_the_fixed_value_is_rejected_by_every_engine():
    s = poi_swarm()
    x = s.chains[N - 1]
    cert = s.certificates[s.addresses[0]]
    for vanity in (b"\x01" * VANITY_BYTES, POI_VANITY[:-1] + b"\x07", b"\x00" * VANITY_BYTES):
        raw = poi_block(x, s, 0, x.head, 5, extra_data=vanity + cert + b"\x00" * SEAL_BYTES)
        exc = rejects(x, raw, 5, "bad_vanity")
        assert exc.field == "extra_data"
    x.import_block(poi_block(x, s, 0, x.head, 5), 5)

    p = make_swarm("poa", 3, seed="vanity-poa")
    y = p.chains[0]
    header = forge_header(y, y.head, timestamp=1, difficulty=1, coinbase=address(p.keys[0]),
                          extra_data=b"grind-me".ljust(VANITY_BYTES, b"\x00") + b"\x00" * SEAL_BYTES)
    signer = p.keys[[address(k) for k in p.keys].index(y.signers[0])]
    header = header.copy(coinbase=address(signer))
    rejects(y, block_rlp(reseal(header, signer)), 1, "bad_vanity")

    w = make_swarm("pow", 2, seed="vanity-pow", engine_params={"difficulty": 16})
    z = w.chains[0]
    header = forge_header(z, z.head, timestamp=1, difficulty=16, coinbase=w.addresses[1], extra_data=b"nonce-space")
    sealed = PoWEngine(w.addresses[1], difficulty=16).seal(header, 10**6)
    rejects(z, block_rlp(sealed), 1, "bad_vanity")


def _tie_pair_poi():
    s = poi_swarm("forkchoice-tie")
    x = s.chains[N - 1]
    genesis = x.head
    ts = 3  # every robot's slot on genesis is <= 2: all may stamp 3, equal difficulty

    def build(i, **f):
        return poi_block(x, s, i, genesis, ts, **f)

    return s, x, genesis, build


def _tie_pair_poa():
    s = make_swarm("poa", 3, seed="forkchoice-tie-poa")
    x = make_swarm("poa", 3, seed="forkchoice-tie-poa").chains[0]
    genesis = x.head
    by = {address(k): k for k in s.keys}
    # signers[1] is in turn for block 1; the other two are out of turn (difficulty 1 each)

    def build(i, **f):
        key = by[x.signers[i]]
        header = forge_header(x, genesis, timestamp=3, difficulty=1, coinbase=address(key),
                              extra_data=POA_VANITY + b"\x00" * SEAL_BYTES, **f)
        return block_rlp(reseal(header, key))

    return s, x, genesis, build


@pytest.mark.parametrize("engine", ["poi", "poa"])
@pytest.mark.security(
    finding="3",
    attack="grinding a free header field (gas limit, 16 tries) to win an equal-difficulty tie",
    outcome="the ground block is stored, never head (tie-break by parent and author)",
)
def test_grinding_free_header_bytes_does_not_win_a_tie(engine):
    s, x, genesis, build = _tie_pair_poi() if engine == "poi" else _tie_pair_poa()
    candidates = list(range(N)) if engine == "poi" else [0, 2]
    blocks = {i: build(i) for i in candidates}
    # the honest robot is the one the unchoosable tie-break favours against the attacker
    ranked = sorted(candidates, key=lambda i: author_tie_break(header_of(blocks[i])))
    honest, attacker = ranked[0], ranked[-1]
    tip = blocks[honest]
    tip_hash = header_of(tip).hash
    # 16 tries: the gas limit is a free field (within 1/1024 of the parent's)
    ground = [build(attacker, gas_limit=genesis.gas_limit - k) for k in range(16)]
    lower = [r for r in ground if header_of(r).hash < tip_hash]
    assert lower, "grinding finds a block hash below the tip's (the old tie-break's winner)"
    params = {"n": N} if engine == "poi" else {}
    # each try on a robot holding the tip (one robot would also refuse a second block of
    # the attacker at this height as an equivocation), in both arrival orders
    for raw in lower:
        for order in ((tip, raw), (raw, tip)):
            z = RobotChain(s.genesis, make_engine(engine, **params))
            import_all(z, order, 3)
            assert z.head_hash == tip_hash
            assert z.has_block(header_of(raw).hash)


@pytest.mark.security(
    finding="3",
    attack="grinding a free header field (gas limit, 16 tries) to win an equal-difficulty tie",
    engine="pow",
    outcome="tie-break is the block hash: every try costs a PoW solution",
)
def test_tie_break_is_fixed_by_parent_and_author():
    s, x, genesis, build = _tie_pair_poi()
    a = header_of(build(0))
    b = header_of(build(0, gas_limit=genesis.gas_limit - 1))
    assert a.hash != b.hash
    assert x.engine.tie_break(a) == x.engine.tie_break(b) == author_tie_break(a)
    assert x.engine.tie_break(header_of(build(1))) != x.engine.tie_break(a)
    pow_engine = make_engine("pow")
    assert pow_engine.tie_break(a) == a.hash   # PoW: another hash costs another solution


@pytest.mark.security(
    finding="3",
    attack="invalid block published late (lateness as an exemption)",
    engine="poi",
    outcome="validated in full: rejected as in time, unknown parent deferred",
)
def test_unknown_parent_and_invalid_late_blocks_still_fail_as_before():
    """Lateness is no exemption: a late block is validated in full."""
    s = poi_swarm()
    x = s.chains[N - 1]
    early = poi_block(x, s, 0, x.head, 5, extra_data=b"\x02" * VANITY_BYTES
                      + s.certificates[s.addresses[0]] + b"\x00" * SEAL_BYTES)
    rejects(x, early, LATE, "bad_vanity")
    orphan_parent = x.head.copy(timestamp=9)   # a parent nobody has
    child = poi_block(x, s, 1, orphan_parent, 10)
    with pytest.raises(UnknownParent):
        x.import_block(child, LATE)
    with pytest.raises(BlockRejected):
        x.import_block(forge_poi_block(x, x.head, key=s.keys[0], certificate=s.certificates[s.addresses[0]],
                                       timestamp=10, difficulty=3), LATE)


def _mine_one(chain, t0):
    for t in range(t0, t0 + 400):
        raw = chain.mine(t)
        if raw is not None:
            return raw, t
    raise AssertionError("no block within 400 s")


def _give(chain, raws, now):
    from poi_chain.chain import block_hash_of

    for raw in raws:
        if not chain.has_block(block_hash_of(raw)):
            chain.import_block(raw, now)


@pytest.mark.security(
    finding="3",
    attack=("a longer side chain of less total difficulty (3 out-of-turn PoA blocks against 2 in-turn ones), then a "
            "block at the side chain's height"),
    engine="poa",
    outcome=("the side blocks are stored beside the head; the robot seals and imports at that height (py-evm's gap "
             "records stay consistent; before: HeaderNotFound killed the robot)"),
)
def test_a_side_block_above_the_head_does_not_break_the_next_block_at_its_height():
    """Three robots sign; chain A is three out-of-turn blocks (total difficulty 1+3), chain B
    two in-turn ones (1+4). A robot holding B that hears A keeps B and stores A's #3 above its
    head; its own next block is #3 too."""
    sa, sb, sc = (make_swarm("poa", 3, seed="side-above-head") for _ in range(3))
    eng, view = sa.chains[0].engine, sa.chains[0]._view
    turn = {n: sa.addresses.index(eng.in_turn_signer(n, view)) for n in (1, 2, 3)}
    chain_a, t, prev = [], 0, None
    for n in (1, 2, 3):
        who = next(i for i in range(3) if i != turn[n] and i != prev)
        _give(sa.chains[who], chain_a, t + 1)
        raw, t = _mine_one(sa.chains[who], t + 1)
        chain_a.append(raw)
        prev = who
    chain_b, tb = [], 0
    for n in (1, 2):
        _give(sb.chains[turn[n]], chain_b, tb)
        raw, tb = _mine_one(sb.chains[turn[n]], tb + 1)
        chain_b.append(raw)
    robot, now = sc.chains[turn[3]], max(t, tb) + 1
    _give(robot, chain_b, now)
    head_b = robot.head_hash
    _give(robot, chain_a, now)
    assert robot.head_hash == head_b and robot.height == 2  # A is longer but lighter
    raw, t = _mine_one(robot, now)
    assert robot.height == 3 and robot.get_header(robot.head_hash).parent_hash == head_b
    other = sb.chains[turn[2]]  # holds B only: takes the new #3 as well
    other.import_block(raw, t)
    assert other.head_hash == robot.head_hash

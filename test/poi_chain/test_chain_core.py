"""RobotChain: transport, transactions, execution checks, fork choice, re-orgs, determinism."""
import itertools

import pytest
import rlp
from eth.db.trie import make_trie_root_and_nodes
from eth.vm.forks.london.blocks import LondonBlock

from chain_assertions import rejects
from poi_chain import errors as E
from poi_chain.chain import RobotChain
from poi_chain.crypto import SEAL_BYTES
from poi_chain.engines import make_engine
from poi_chain.engines.poi import POI_VANITY, poi_difficulty
from poi_chain.genesis import (
    DECISION_CONTRACT_ADDRESS,
    GenesisConfig,
    build_genesis,
    decode_genesis_extra,
    run_constructor,
)
from poi_chain.testing import (
    COUNTER_RUNTIME,
    address,
    block_rlp,
    forge_header,
    import_all,
    key_from_seed,
    make_swarm,
    reseal,
    sign_tx,
)

CID = 1337


@pytest.fixture
def swarm():
    return make_swarm("poi", 4, seed="core", contract_code=COUNTER_RUNTIME)


def vote(key, nonce, value, gas=100_000, chain_id=CID):
    return sign_tx(key, nonce=nonce, to=DECISION_CONTRACT_ADDRESS, data=value.to_bytes(32, "big"),
                   gas=gas, chain_id=chain_id)


# ---------------------------------------------------------------------------- genesis
def test_genesis_is_deterministic_and_carries_controller_and_signers():
    k = [key_from_seed("g", i) for i in range(3)]
    cfg = dict(accounts=[address(x) for x in k], signers=[address(x) for x in reversed(k)],
               controller=address(k[0]), contract_code=COUNTER_RUNTIME)
    g1, g2 = build_genesis(GenesisConfig(**cfg)), build_genesis(**cfg)
    c1 = RobotChain(g1, make_engine("poa"))
    c2 = RobotChain(g2, make_engine("pow"))
    assert c1.genesis_hash == c2.genesis_hash and c1.head.timestamp == 0
    controller, signers = decode_genesis_extra(c1.head.extra_data)
    assert controller == address(k[0]) and list(signers) == sorted(address(x) for x in k)
    assert c1.code_of(DECISION_CONTRACT_ADDRESS) == COUNTER_RUNTIME
    assert c1.head.gas_limit >= 50 * 137_000
    other = RobotChain(build_genesis(chain_id=99, **cfg), make_engine("poa"))
    assert other.genesis_hash != c1.genesis_hash


def test_run_constructor_gives_runtime_code_and_storage():
    # init code: sstore(5, 42); return COUNTER_RUNTIME
    rt = COUNTER_RUNTIME
    n = len(rt)
    init = bytes.fromhex("602a600555") + bytes([0x60, n, 0x80, 0x60]) + b"\x00" + bytes.fromhex("6000396000f3")
    # PUSH1 42 PUSH1 5 SSTORE | PUSH1 n DUP1 PUSH1 off PUSH1 0 CODECOPY PUSH1 0 RETURN
    off = len(init)
    init = init[:9] + bytes([off]) + init[10:]
    code, storage = run_constructor(init + rt)
    assert code == rt and storage == {5: 42}
    g = build_genesis(contract_code=code, contract_storage=storage)
    c = RobotChain(g, make_engine("pow"))
    assert c.storage_of(DECISION_CONTRACT_ADDRESS, 5) == 42


# ---------------------------------------------------------------------------- transport
def test_blocks_move_between_independent_chains_as_plain_rlp(swarm):
    chains = swarm.chains
    t = 0
    nonces = [0] * 4
    for rnd in range(6):
        miner = chains[rnd % 3]
        for i in range(4):
            raw_tx = vote(swarm.keys[i], nonces[i], rnd * 10 + i)
            nonces[i] += 1
            for c in chains:
                c.add_transaction(raw_tx)
        raw = None
        while raw is None:
            t += 1
            raw = miner.mine(t)
        blk = rlp.decode(raw, sedes=LondonBlock)  # plain py-evm sedes
        assert len(blk.transactions) == 4
        for c in chains:
            if c is not miner:
                c.import_block(raw, t)
    heads = {c.head_hash for c in chains}
    assert len(heads) == 1 and chains[0].height == 6
    for c in chains:
        assert c.view_call(DECISION_CONTRACT_ADDRESS, b"")[-1] == 24
        assert c.nonce_of(swarm.addresses[2]) == 6
        assert c.status().mempool_size == 0
        assert c.get_block_rlp(c.head_hash) is not None
    # a chain that saw nothing rebuilds from raw blocks fetched from another
    fresh = make_swarm("poi", 4, seed="core", contract_code=COUNTER_RUNTIME).chains[3]
    src = chains[0]
    raws = [src.get_block_rlp(src.canonical_hash(i)) for i in range(1, 7)]
    assert import_all(fresh, reversed(raws), t) == 6
    assert fresh.head_hash == src.head_hash


def test_malformed_and_oversized_blocks(swarm):
    x = swarm.chains[3]
    for junk in (b"", b"\xc0", b"\x83abc", b"\xf8\x05garbage", rlp.encode([b"a", b"b", b"c"]),
                 rlp.encode([[b"\x01"] * 15, [], []])):
        rejects(x, junk, 1, "malformed_rlp")
    raw = swarm.chains[0].mine(10)
    rejects(x, raw + b"\x00", 10, "malformed_rlp")  # trailing bytes
    small = RobotChain(swarm.genesis, make_engine("poi"), max_block_bytes=300)
    rejects(small, raw, 10, "too_large")
    assert x.status().rejected_by_rule["malformed_rlp"] == 7


def test_unknown_parent(swarm):
    a, x = swarm.chains[0], swarm.chains[3]
    raw1 = a.mine(10)
    raw2 = None
    t = 10
    b = swarm.chains[1]
    b.import_block(raw1, 10)
    while raw2 is None:
        t += 1
        raw2 = b.mine(t)
    exc = rejects(x, raw2, t, "unknown_parent")
    assert exc.parent_hash == a.head_hash and exc.number == 2


# ---------------------------------------------------------------------------- transactions
def test_add_transaction_rules(swarm):
    x = swarm.chains[0]
    k = swarm.keys[1]
    h = x.add_transaction(vote(k, 0, 1))
    assert x.add_transaction(vote(k, 0, 1)) == h  # duplicate: same hash, no error
    with pytest.raises(E.BadChainIdTx):
        x.add_transaction(vote(k, 1, 1, chain_id=CID + 1))
    with pytest.raises(E.BadChainIdTx):  # legacy without EIP-155 replay protection
        from eth.vm.forks.london.transactions import LondonLegacyTransaction
        u = LondonLegacyTransaction.create_unsigned_transaction(
            nonce=1, gas_price=10**11, gas=21000, to=b"\x01" * 20, value=0, data=b"")
        x.add_transaction(u.as_signed_transaction(k).encode())
    x.add_transaction(sign_tx(k, nonce=1, to=b"\x01" * 20, legacy=True))  # EIP-155 legacy ok
    with pytest.raises(E.NonceGap):
        x.add_transaction(vote(k, 500, 1))
    with pytest.raises(E.MalformedTransaction):
        x.add_transaction(b"\x02\xc3\x01\x02\x03")
    with pytest.raises(E.TxGasTooHigh):
        x.add_transaction(vote(k, 2, 1, gas=10**9))
    x.mine(10)
    with pytest.raises(E.StaleNonce):
        x.add_transaction(vote(k, 0, 9))
    st = x.status()
    assert st.tx_rejected_by_rule["bad_chain_id_tx"] == 2 and st.tx_rejected_by_rule["stale_nonce"] == 1


def test_mempool_is_bounded_and_deterministic(swarm):
    g = swarm.genesis
    raws = [vote(swarm.keys[i % 4], i // 4, i) for i in range(12)]
    heads = []
    for order in (raws, list(reversed(raws)), raws[5:] + raws[:5]):
        me = make_engine("poi", key=swarm.keys[0], certificate=swarm.certificates[swarm.addresses[0]])
        c = RobotChain(g, me)
        for r in order:
            c.add_transaction(r)
        c.mine(10)
        heads.append(c.head_hash)
        assert len(c.get_block(c.head_hash).transactions) == 12
    assert len(set(heads)) == 1
    order = sorted(range(4), key=lambda i: swarm.addresses[i])  # senders ascending
    lo, mid, hi = order[0], order[1], order[3]
    c = RobotChain(g, make_engine("poi"), mempool_max=3)
    for nonce in range(3):
        c.add_transaction(vote(swarm.keys[mid], nonce, nonce))
    with pytest.raises(E.MempoolFull):
        c.add_transaction(vote(swarm.keys[hi], 0, 1))   # sorts after everything: refused
    c.add_transaction(vote(swarm.keys[lo], 0, 1))       # sorts first: evicts (mid, nonce 2)
    assert len(c.mempool) == 3
    assert [p.nonce for p in c.mempool] == [0, 0, 1]
    assert c.status().tx_rejected_by_rule == {"mempool_full": 1}


def test_block_with_wrong_chain_id_tx_rejected_before_execution(swarm):
    x = swarm.chains[3]
    from poi_chain.chain.decode import _TX_BUILDER
    tx = _TX_BUILDER.decode(vote(swarm.keys[1], 0, 5, chain_id=CID + 7))
    root, _ = make_trie_root_and_nodes([tx])
    hdr = forge_header(x, x.head, timestamp=10, difficulty=poi_difficulty(10, 0), coinbase=swarm.addresses[0],
                       extra_data=POI_VANITY + swarm.certificates[swarm.addresses[0]] + b"\x00" * SEAL_BYTES,
                       transaction_root=root)
    raw = block_rlp(reseal(hdr, swarm.keys[0]), [tx])
    exc = rejects(x, raw, 10, "bad_chain_id_tx")
    assert exc.field == "transactions[0].chain_id"
    # a high-s twin of a valid signature (EIP-2) is refused before execution
    good = _TX_BUILDER.decode(vote(swarm.keys[1], 0, 5))
    n = 0xFFFFFFFFFFFFFFFFFFFFFFFFFFFFFFFEBAAEDCE6AF48A03BBFD25E8CD0364141
    inner = good._inner.copy(s=n - good.s, y_parity=1 - good.y_parity)
    twin = type(good)(good.type_id, inner)
    root, _ = make_trie_root_and_nodes([twin])
    hdr = forge_header(x, x.head, timestamp=10, difficulty=poi_difficulty(10, 0), coinbase=swarm.addresses[0],
                       extra_data=POI_VANITY + swarm.certificates[swarm.addresses[0]] + b"\x00" * SEAL_BYTES,
                       transaction_root=root)
    exc = rejects(x, block_rlp(reseal(hdr, swarm.keys[0]), [twin]), 10, "bad_block_tx")
    assert exc.field == "transactions[0].signature"
    # body not matching the header's transaction root
    hdr2 = forge_header(x, x.head, timestamp=10, difficulty=poi_difficulty(10, 0), coinbase=swarm.addresses[0],
                        extra_data=POI_VANITY + swarm.certificates[swarm.addresses[0]] + b"\x00" * SEAL_BYTES)
    rejects(x, block_rlp(reseal(hdr2, swarm.keys[0]), [tx]), 10, "bad_tx_root")


def test_invalid_state_root_and_receipts(swarm):
    x = swarm.chains[3]
    cert = swarm.certificates[swarm.addresses[0]]
    base = dict(timestamp=10, difficulty=poi_difficulty(10, 0), coinbase=swarm.addresses[0],
                extra_data=POI_VANITY + cert + b"\x00" * SEAL_BYTES)
    hdr = forge_header(x, x.head, state_root=b"\x11" * 32, **base)
    exc = rejects(x, block_rlp(reseal(hdr, swarm.keys[0])), 10, "invalid_state_root")
    assert exc.field == "state_root"
    hdr = forge_header(x, x.head, **base).copy(gas_used=5)
    exc = rejects(x, block_rlp(reseal(hdr, swarm.keys[0])), 10, "invalid_receipts")
    assert exc.field == "gas_used"
    x.import_block(block_rlp(reseal(forge_header(x, x.head, **base), swarm.keys[0])), 10)


def test_block_with_unexecutable_tx_is_rejected(swarm):
    """A tx with a nonce the sender does not have: valid signature, fails in execution."""
    x = swarm.chains[3]
    from poi_chain.chain.decode import _TX_BUILDER
    tx = _TX_BUILDER.decode(vote(swarm.keys[1], 3, 5))
    root, _ = make_trie_root_and_nodes([tx])
    hdr = forge_header(x, x.head, timestamp=10, difficulty=poi_difficulty(10, 0), coinbase=swarm.addresses[0],
                       extra_data=POI_VANITY + swarm.certificates[swarm.addresses[0]] + b"\x00" * SEAL_BYTES,
                       transaction_root=root)
    rejects(x, block_rlp(reseal(hdr, swarm.keys[0]), [tx]), 10, "invalid_execution")


def test_view_call_is_deterministic_and_wall_clock_free(swarm):
    # runtime returning TIMESTAMP: the view runs at head.timestamp + 1
    code = bytes.fromhex("4260005260206000f3")
    g = build_genesis(accounts=swarm.addresses, contract_code=code)
    c = RobotChain(g, make_engine("pow", coinbase=swarm.addresses[0], difficulty=1))
    assert int.from_bytes(c.view_call(DECISION_CONTRACT_ADDRESS, b""), "big") == 1


# ---------------------------------------------------------------------------- forks
def _poi_fork_blocks():
    s = make_swarm("poi", 5, seed="fork")
    a, b, c, d, _ = s.chains
    a1 = a.mine(10)
    d1 = d.mine(10)          # same height, same timestamp as a1: tie-break keccak(parent | author)
    b1 = b.mine(12)          # later
    c.import_block(b1, 12)
    c2 = None
    t = 12
    while c2 is None:
        t += 1
        c2 = c.mine(t)       # on b1: longest chain
    best_short = min((a.head, d.head), key=a.engine.tie_break).hash
    return s, [a1, d1, b1, c2], c.head_hash, best_short, t


def test_poi_forks_converge_regardless_of_arrival_order():
    s, blocks, best, best_short, t = _poi_fork_blocks()
    for perm in itertools.permutations(blocks):
        x = RobotChain(s.genesis, make_engine("poi"))
        import_all(x, perm, t)
        assert x.head_hash == best
    for perm in itertools.permutations(blocks[:3]):
        x = RobotChain(s.genesis, make_engine("poi"))
        import_all(x, perm, t)
        assert x.head_hash == best_short
        st = x.status()
        assert st.forks_seen == 2


def test_pow_and_poa_forks_converge_regardless_of_arrival_order():
    # PoW: three miners on genesis, one extends its own block
    s = make_swarm("pow", 3, seed="powfork", engine_params={"difficulty": 32})
    blocks = []
    for c in s.chains:
        blocks.append(c.mine(1, budget=10**6))
    blocks.append(s.chains[1].mine(2, budget=10**6))
    heads = set()
    for perm in itertools.permutations(blocks):
        x = RobotChain(s.genesis, make_engine("pow", difficulty=32))
        import_all(x, perm, 2)
        heads.add(x.head_hash)
    assert heads == {s.chains[1].head_hash}
    # equal-length PoW forks: lower hash
    heads = set()
    for perm in itertools.permutations(blocks[:3]):
        x = RobotChain(s.genesis, make_engine("pow", difficulty=32))
        import_all(x, perm, 2)
        heads.add(x.head_hash)
    assert len(heads) == 1
    # PoA: every signer seals block 1 (in-turn one wins), then competing block 2s
    s = make_swarm("poa", 3, seed="poafork")
    blocks = [c.mine(10) for c in s.chains]
    assert all(blocks)
    heads = set()
    for perm in itertools.permutations(blocks):
        x = RobotChain(s.genesis, make_engine("poa"))
        import_all(x, perm, 10)
        heads.add(x.head_hash)
        assert x.head.difficulty == 2
    assert len(heads) == 1


def test_reorg_requeues_orphaned_transactions():
    s = make_swarm("poi", 4, seed="reorg")
    a, b, c, x = s.chains
    tx = sign_tx(s.keys[3], nonce=0, to=s.addresses[0], value=7)
    a.add_transaction(tx)
    x.add_transaction(tx)
    a1 = a.mine(10)                   # includes tx
    assert len(rlp.decode(a1, sedes=LondonBlock).transactions) == 1
    x.import_block(a1, 10)
    assert x.status().mempool_size == 0 and x.nonce_of(s.addresses[3]) == 1
    b1 = b.mine(11)                   # competing, empty, later timestamp
    c.import_block(b1, 11)
    c2 = None
    t = 11
    while c2 is None:
        t += 1
        c2 = c.mine(t)
    x.import_block(b1, t)
    assert x.head_hash == a.head_hash           # a1 still better than b1
    res = x.import_block(c2, t)
    assert res.reorg and res.old_canonical == (a.head_hash,)
    assert x.head_hash == c.head_hash
    st = x.status()
    assert st.reorgs == 1 and st.orphaned_blocks == 1 and st.mempool_size == 1
    assert x.nonce_of(s.addresses[3]) == 0
    assert x.has_transaction(rlp.decode(a1, sedes=LondonBlock).transactions[0].hash)
    # and it gets included again when x mines next
    raw = None
    while raw is None:
        t += 1
        raw = x.mine(t)
    assert len(rlp.decode(raw, sedes=LondonBlock).transactions) == 1
    assert x.nonce_of(s.addresses[3]) == 1 and x.status().mempool_size == 0


def test_reorg_back_drops_included_transactions():
    s = make_swarm("poi", 4, seed="reorg2")
    a, b, c, x = s.chains
    tx = sign_tx(s.keys[3], nonce=0, to=s.addresses[0], value=7)
    for ch in (b, x):
        ch.add_transaction(tx)
    b1 = b.mine(11)                      # b includes tx at t=11
    a1 = a.mine(10)                      # a's empty block at t=10 beats it
    x.import_block(b1, 11)
    assert x.status().mempool_size == 0
    x.import_block(a1, 11)               # reorg to a1: tx back
    assert x.status().mempool_size == 1
    b.import_block(a1, 11)
    # c builds on b1 -> longer chain containing the tx: tx leaves the mempool again
    c.import_block(b1, 11)
    t, c2 = 11, None
    while c2 is None:
        t += 1
        c2 = c.mine(t)
    x.import_block(c2, t)
    assert x.status().mempool_size == 0 and x.status().reorgs == 2


# ---------------------------------------------------------------------------- determinism
def _scenario(engine, seed="det"):
    params = {"difficulty": 16} if engine == "pow" else {}
    s = make_swarm(engine, 4, seed=seed, contract_code=COUNTER_RUNTIME, engine_params=params)
    heads = []
    nonce = [0] * 4
    for t in range(1, 22):
        if t % 3 == 0:
            i = t % 4
            raw_tx = vote(s.keys[i], nonce[i], t)
            nonce[i] += 1
            for c in s.chains:
                c.add_transaction(raw_tx)
        for c in s.chains:
            raw = c.mine(t, budget=64)
            if raw:
                for o in s.chains:
                    if o is not c:
                        o.import_block(raw, t)
        heads.append(tuple(c.head_hash for c in s.chains))
    return heads


@pytest.mark.parametrize("engine", ["poi", "poa", "pow"])
def test_same_inputs_same_head_hashes(engine):
    h1 = _scenario(engine)
    h2 = _scenario(engine)
    assert h1 == h2
    assert len(set(h1[-1])) == 1 and h1[-1] != h1[0]
    if engine == "poi":
        assert _scenario(engine, seed="other")[-1] != h1[-1]

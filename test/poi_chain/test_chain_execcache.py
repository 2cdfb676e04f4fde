"""Process-wide execution cache: same results as executing, fewer EVM runs, still checks."""
import pytest
import rlp
from eth.constants import BLANK_ROOT_HASH, EMPTY_SHA3
from eth.rlp.accounts import Account
from trie import HexaryTrie
from trie.iter import NodeIterator

from poi_chain import errors as E
from poi_chain.crypto import SEAL_BYTES
from poi_chain.engines.poi import POI_VANITY, poi_difficulty
from poi_chain.execcache import ExecOutcome, ExecutionCache
from poi_chain.genesis import DECISION_CONTRACT_ADDRESS
from poi_chain.testing import COUNTER_RUNTIME, block_rlp, forge_header, make_swarm, reseal, sign_tx


def walk_state(chain):
    """Touch every node of the state trie, every storage trie and every code blob."""
    db = chain._db
    accounts = 0
    for _k, v in NodeIterator(HexaryTrie(db, chain.head.state_root)).items():
        acct = rlp.decode(v, sedes=Account)
        accounts += 1
        if acct.storage_root != BLANK_ROOT_HASH:
            list(NodeIterator(HexaryTrie(db, acct.storage_root)).items())
        if acct.code_hash != EMPTY_SHA3:
            assert db[acct.code_hash]
    return accounts


def scenario(cache, seed="cache"):
    s = make_swarm("poi", 5, seed=seed, contract_code=COUNTER_RUNTIME, exec_cache=cache)
    nonce = [0] * 5
    t = 0
    for rnd in range(8):
        for i in range(5):
            raw_tx = sign_tx(s.keys[i], nonce=nonce[i], to=DECISION_CONTRACT_ADDRESS,
                             data=(rnd * 5 + i + 1).to_bytes(32, "big"), gas=100_000)
            nonce[i] += 1
            for c in s.chains:
                c.add_transaction(raw_tx)
        raw = None
        while raw is None:
            t += 1
            for c in s.chains:
                raw = c.mine(t)
                if raw:
                    for o in s.chains:
                        if o is not c:
                            o.import_block(raw, t)
                    break
    return s


def test_cache_gives_identical_chains_and_counts_hits():
    plain = scenario(None)
    cache = ExecutionCache()
    cached = scenario(cache)
    for a, b in zip(plain.chains, cached.chains):
        assert a.head_hash == b.head_hash and a.head.state_root == b.head.state_root
        assert a.view_call(DECISION_CONTRACT_ADDRESS, b"") == b.view_call(DECISION_CONTRACT_ADDRESS, b"")
        assert walk_state(b) == walk_state(a) >= 6
    hits = sum(c.status().exec_cache_hits for c in cached.chains)
    assert hits == cache.hits == 8 * 4  # every import was served by the sealer's own execution
    assert sum(c.status().exec_cache_hits for c in plain.chains) == 0
    exec_plain = sum(c.status().exec_cpu_s for c in plain.chains)
    exec_cached = sum(c.status().exec_cpu_s for c in cached.chains)
    assert exec_cached < exec_plain


def test_cache_still_rejects_bad_blocks_at_every_robot():
    cache = ExecutionCache()
    s = make_swarm("poi", 3, seed="badcache", exec_cache=cache)
    a, b, c = s.chains
    cert = s.certificates[s.addresses[0]]
    hdr = forge_header(a, a.head, timestamp=10, difficulty=poi_difficulty(10, 0), coinbase=s.addresses[0],
                       extra_data=POI_VANITY + cert + b"\x00" * SEAL_BYTES, state_root=b"\x22" * 32)
    raw = block_rlp(reseal(hdr, s.keys[0]))
    for chain in (b, c):
        with pytest.raises(E.InvalidStateRoot):
            chain.import_block(raw, 10)
    assert cache.hits == 1 and cache.inserts == 1   # c reused b's execution verdict
    # the seal is still checked by every robot even when the cache has the block
    good = a.mine(10)
    blk = rlp.decode(good, sedes=a.vm_class.get_block_class())
    forged = blk.copy(header=blk.header.copy(extra_data=blk.header.extra_data[:-SEAL_BYTES] + b"\x00" * SEAL_BYTES))
    with pytest.raises(E.BadSeal):
        b.import_block(rlp.encode(forged), 10)
    b.import_block(good, 10)
    assert b.status().exec_cache_hits == 1


def test_poisoned_cache_entry_is_detected():
    """A cache entry whose writes are not content-addressed is refused, not trusted."""
    cache = ExecutionCache()
    s = make_swarm("poi", 2, seed="poison", exec_cache=cache)
    a, b = s.chains
    raw = a.mine(10)
    key = (a.get_header(a.head.parent_hash).state_root, a.head_hash)
    real = cache._entries[key]
    cache._entries[key] = ExecOutcome(
        state_root=real.state_root, receipt_root=real.receipt_root, gas_used=real.gas_used,
        bloom=real.bloom, transaction_root=real.transaction_root,
        writes=real.writes + ((b"\x01" * 32, b"not the preimage"),),
    )
    with pytest.raises(E.InvalidExecution):
        b.import_block(raw, 10)
    cache.clear()
    b.import_block(raw, 10)


def test_shared_state_reads_follow_each_chains_head():
    """Nonces and view calls are memoised per (state root / header) across the chains that
    share a cache: a chain whose head moved reads the new state, one left behind the old."""
    cache = ExecutionCache()
    s = make_swarm("poi", 2, seed="reads", contract_code=COUNTER_RUNTIME, exec_cache=cache)
    a, b = s.chains
    sender = s.addresses[0]
    assert a.nonce_of(sender) == b.nonce_of(sender) == 0
    before = a.view_call(DECISION_CONTRACT_ADDRESS, b"")
    tx = sign_tx(s.keys[0], nonce=0, to=DECISION_CONTRACT_ADDRESS, data=(7).to_bytes(32, "big"), gas=100_000)
    a.add_transaction(tx)
    raw, t = None, 0
    while raw is None:
        t += 1
        raw = a.mine(t)
    assert a.nonce_of(sender) == 1 and b.nonce_of(sender) == 0  # b has not seen the block
    after = a.view_call(DECISION_CONTRACT_ADDRESS, b"")
    assert after != before and b.view_call(DECISION_CONTRACT_ADDRESS, b"") == before
    b.import_block(raw, t)
    assert b.nonce_of(sender) == 1 and b.view_call(DECISION_CONTRACT_ADDRESS, b"") == after
    plain = make_swarm("poi", 2, seed="reads", contract_code=COUNTER_RUNTIME).chains[1]
    plain.import_block(raw, t)
    assert plain.nonce_of(sender) == 1 and plain.view_call(DECISION_CONTRACT_ADDRESS, b"") == after


def test_chains_of_one_genesis_share_its_database_and_start_identical():
    # make_swarm gives every chain the same genesis: the first builds it, the others copy it
    cache = ExecutionCache()
    shared = make_swarm("poi", 4, seed="genesis", contract_code=COUNTER_RUNTIME, exec_cache=cache)
    plain = make_swarm("poi", 4, seed="genesis", contract_code=COUNTER_RUNTIME)
    assert cache.genesis_hits == 3
    for a, b in zip(plain.chains, shared.chains):
        assert a.genesis_hash == b.genesis_hash
        assert a._kv.kv_store == b._kv.kv_store  # byte for byte the database from_genesis writes
    assert walk_state(shared.chains[3]) == walk_state(plain.chains[3]) > 4
    # the copies are the chains' own: a block sealed on one leaves the others' databases alone
    before = dict(shared.chains[2]._kv.kv_store)
    raw = None
    t = 0
    while raw is None and t < 600:
        t += 1
        raw = shared.chains[0].mine(t)
    assert raw is not None and shared.chains[0].height == 1 and shared.chains[2]._kv.kv_store == before
    shared.chains[2].import_block(raw, t)
    assert shared.chains[2].head_hash == shared.chains[0].head_hash


def test_another_genesis_is_built_not_copied():
    cache = ExecutionCache()
    first = make_swarm("poi", 2, seed="genesis-a", contract_code=COUNTER_RUNTIME, exec_cache=cache)
    other = make_swarm("poi", 2, seed="genesis-b", contract_code=COUNTER_RUNTIME, exec_cache=cache)
    assert cache.genesis_hits == 2  # one per swarm: its second chain
    assert first.chains[0].genesis_hash != other.chains[0].genesis_hash
    assert other.chains[1].genesis_hash == other.chains[0].genesis_hash
